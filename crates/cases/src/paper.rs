//! The figures the paper reports (CASES.md: Table 5 errors, Table 6 volume loss and run time)
//! and the definitions of its steady-profile cases (CASES.md A), as data.

use crate::hydraulics::{Channel, Section};

/// One steady gradually-varied-flow case of CASES.md A.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GvfCase {
    /// `M1` or `M2`.
    pub profile: &'static str,
    pub dimensions: u8,
    pub length_m: f64,
    /// Channel width (m): 1 in 1D, 400 in 2D.
    pub width_m: f64,
    pub slope: f64,
    pub manning: f64,
    /// Discharge per metre of width (m²/s).
    pub q: f64,
    /// The table's normal and critical depths (m, two decimals).
    pub normal_depth_m: f64,
    pub critical_depth_m: f64,
    pub downstream_depth_m: f64,
}

impl GvfCase {
    pub fn channel(&self) -> Channel {
        Channel {
            slope: self.slope,
            manning: self.manning,
            q: self.q,
            section: if self.dimensions == 1 {
                Section::Rectangular {
                    width_m: self.width_m,
                }
            } else {
                Section::Wide
            },
        }
    }
}

pub const M1_1D: GvfCase = GvfCase {
    profile: "M1",
    dimensions: 1,
    length_m: 10_000.0,
    width_m: 1.0,
    slope: 0.001,
    manning: 0.01,
    q: 2.00,
    normal_depth_m: 1.26,
    critical_depth_m: 0.74,
    downstream_depth_m: 5.00,
};
pub const M2_1D: GvfCase = GvfCase {
    profile: "M2",
    dimensions: 1,
    length_m: 16_650.0,
    width_m: 1.0,
    slope: 0.001,
    manning: 0.02,
    q: 2.50,
    normal_depth_m: 2.80,
    critical_depth_m: 0.86,
    downstream_depth_m: 1.00,
};
pub const M1_2D: GvfCase = GvfCase {
    profile: "M1",
    dimensions: 2,
    length_m: 10_000.0,
    width_m: 400.0,
    slope: 0.001,
    manning: 0.02,
    q: 4.99,
    normal_depth_m: 2.00,
    critical_depth_m: 1.36,
    downstream_depth_m: 5.00,
};
pub const M2_2D: GvfCase = GvfCase {
    downstream_depth_m: 1.40,
    profile: "M2",
    ..M1_2D
};

/// Table 5: the paper's maximum errors (Error d, Error vx, Error vy; `None` where it gives none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table5Row {
    pub label: &'static str,
    pub depth: f64,
    pub vx: f64,
    pub vy: Option<f64>,
}

pub const TABLE5: [Table5Row; 6] = [
    Table5Row {
        label: "1D Δx 100 m M1",
        depth: 1.42e-2,
        vx: 4.36e-3,
        vy: None,
    },
    Table5Row {
        label: "1D Δx 100 m M2",
        depth: 5.80e-2,
        vx: 2.45e-2,
        vy: None,
    },
    Table5Row {
        label: "2D Δx 100 m M1",
        depth: 7.91e-2,
        vx: 4.21e-2,
        vy: Some(1.19e-2),
    },
    Table5Row {
        label: "2D Δx 100 m M2",
        depth: 6.1e-2,
        vx: 5.21e-2,
        vy: Some(4.15e-3),
    },
    Table5Row {
        label: "2D Δx 10 m M1",
        depth: 4.86e-2,
        vx: 9.99e-2,
        vy: Some(5.01e-2),
    },
    Table5Row {
        label: "2D Δx 10 m M2",
        depth: 2.43e-2,
        vx: 1.99e-2,
        vy: Some(3.16e-2),
    },
];

/// Table 6: the paper's inflow volume lost, particles at the end and run time (SWE-SPHysics, CPU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table6Row {
    /// Case number 1–9 (CASES.md C and D).
    pub case: u32,
    pub volume_lost_pct: f64,
    pub particles_final: usize,
    pub run_time_s: f64,
}

pub const TABLE6: [Table6Row; 9] = [
    Table6Row {
        case: 1,
        volume_lost_pct: 2.6,
        particles_final: 1986,
        run_time_s: 262.0,
    },
    Table6Row {
        case: 2,
        volume_lost_pct: 2.6,
        particles_final: 1983,
        run_time_s: 244.0,
    },
    Table6Row {
        case: 3,
        volume_lost_pct: 0.5,
        particles_final: 31735,
        run_time_s: 67956.0,
    },
    Table6Row {
        case: 4,
        volume_lost_pct: 6.0,
        particles_final: 2112,
        run_time_s: 2246.0,
    },
    Table6Row {
        case: 5,
        volume_lost_pct: 6.5,
        particles_final: 1181,
        run_time_s: 228.0,
    },
    Table6Row {
        case: 6,
        volume_lost_pct: 1.2,
        particles_final: 1000,
        run_time_s: 20570.0,
    },
    Table6Row {
        case: 7,
        volume_lost_pct: 13.7,
        particles_final: 2864,
        run_time_s: 30015.0,
    },
    Table6Row {
        case: 8,
        volume_lost_pct: 0.3,
        particles_final: 314,
        run_time_s: 23287.0,
    },
    Table6Row {
        case: 9,
        volume_lost_pct: 0.16,
        particles_final: 4350,
        run_time_s: 54728.0,
    },
];

/// The Table 6 row of a case.
pub fn table6(case: u32) -> Option<&'static Table6Row> {
    TABLE6.iter().find(|r| r.case == case)
}
