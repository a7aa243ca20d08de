//! What a floodsph run produces, and the file formats of SCENARIO.md ("Results of a run").
//! Pure formatting: the CLI writes these strings to files, the server stores and serves them,
//! so both give byte-identical results.

mod extent;

pub use extent::extent_geojson;
pub use floodsph_scenario::Grid;

use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// NODATA value of the grids we write.
pub const NODATA: f64 = -9999.0;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GaugeKind {
    Point,
    Line,
}

/// One gauge reading at one output time; `None` where a value does not apply (or a point gauge
/// is dry: then depth is `Some(0.0)` and level, vx, vy are `None`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaugeSample {
    pub t: f64,
    pub depth: Option<f64>,
    pub level: Option<f64>,
    pub vx: Option<f64>,
    pub vy: Option<f64>,
    pub discharge: Option<f64>,
}

/// The time series of one gauge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GaugeSeries {
    pub name: String,
    pub kind: GaugeKind,
    pub samples: Vec<GaugeSample>,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// `completed` (ran to `duration_s`), `steady` (stopped early once steady), `cancelled`.
    pub status: String,
    pub simulated_s: f64,
    pub wall_s: f64,
    pub steps: u64,
    pub particles_max: usize,
    pub particles_final: usize,
    /// Particles that left through a closed wall: must be 0.
    pub particles_lost: usize,
    pub particle_steps_per_s: f64,
    /// The initial particle spacing used (chosen by the engine when the scenario gives none).
    pub particle_spacing_m: f64,
    pub threads: usize,
    pub volume: VolumeBalance,
    /// *Extension.* Where `wall_s` went, pass by pass (absent in records from before it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_by_pass: Option<PassWall>,
}

/// Wall time (s) of a run spent in each pass of the solver's steps and in its outputs; what is
/// left of `wall_s` is setup and bookkeeping between them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PassWall {
    /// The half kicks (with friction), the drift (with the walls) and the velocity prediction.
    pub kick_drift_s: f64,
    /// Inflows, outflows, level and free edges: particles in and out, their buffers' state.
    pub open_boundaries_s: f64,
    /// Reordering along the cells, bed under each particle, ghosts, point index, neighbour lists.
    pub neighbours_s: f64,
    /// Density (Newton–Raphson on h) and the bed the forces balance against.
    pub density_s: f64,
    pub velocity_gradients_s: f64,
    pub forces_s: f64,
    /// The maximum-depth, arrival-time and maximum-velocity grids, after every step.
    pub extent_grids_s: f64,
    /// Gauges and the steady-state test at output times.
    pub outputs_s: f64,
}

impl PassWall {
    /// Every part, each with its field's name: the step's passes, then the run's outputs. (The
    /// pattern names every field, so a new one cannot be left out.)
    pub fn parts(&self) -> [(&'static str, f64); 8] {
        let PassWall {
            kick_drift_s,
            open_boundaries_s,
            neighbours_s,
            density_s,
            velocity_gradients_s,
            forces_s,
            extent_grids_s,
            outputs_s,
        } = *self;
        [
            ("kick_drift_s", kick_drift_s),
            ("open_boundaries_s", open_boundaries_s),
            ("neighbours_s", neighbours_s),
            ("density_s", density_s),
            ("velocity_gradients_s", velocity_gradients_s),
            ("forces_s", forces_s),
            ("extent_grids_s", extent_grids_s),
            ("outputs_s", outputs_s),
        ]
    }

    /// The passes of a step, the solver's own timing (the first six of [`Self::parts`]).
    pub fn step_passes(&self) -> [(&'static str, f64); 6] {
        let [a, b, c, d, e, f, _, _] = self.parts();
        [a, b, c, d, e, f]
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VolumeBalance {
    pub initial_m3: f64,
    pub inflow_m3: f64,
    pub outflow_m3: f64,
    pub final_m3: f64,
    /// 100 x (final - initial - inflow + outflow) / max(initial + inflow, tiny).
    pub error_pct: f64,
    /// Per open boundary, in the scenario's order: what entered and left through it (absent
    /// when there are none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub boundaries: Vec<BoundaryVolume>,
}

/// The volumes one open boundary passed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundaryVolume {
    /// Its index in the scenario's `boundaries`.
    pub index: usize,
    /// Its `type`: `inflow`, `outflow`, `level` or `free`.
    #[serde(rename = "type")]
    pub kind: String,
    pub inflow_m3: f64,
    pub outflow_m3: f64,
}

impl VolumeBalance {
    pub fn new(initial_m3: f64, inflow_m3: f64, outflow_m3: f64, final_m3: f64) -> Self {
        let error_pct = 100.0 * (final_m3 - initial_m3 - inflow_m3 + outflow_m3)
            / (initial_m3 + inflow_m3).max(1e-300);
        VolumeBalance {
            initial_m3,
            inflow_m3,
            outflow_m3,
            final_m3,
            error_pct,
            boundaries: Vec::new(),
        }
    }
}

/// The header line of `gauges.csv` (with its newline).
pub const GAUGES_CSV_HEADER: &str = "gauge,t,depth,level,vx,vy,discharge\n";

/// Shortest representation that reads back exactly.
pub fn number(v: f64) -> String {
    if v == v.trunc() && v.abs() < 1e15 {
        // `ryu` writes integral values as "3.0"; "3" reads back the same and is what people expect.
        format!("{}", v as i64)
    } else {
        ryu::Buffer::new().format(v).to_string()
    }
}

fn field(out: &mut String, v: Option<f64>) {
    out.push(',');
    if let Some(v) = v {
        out.push_str(&number(v));
    }
}

/// One CSV row (with its newline) for `gauge` at one output time.
pub fn gauges_csv_row(out: &mut String, gauge: &str, s: &GaugeSample) {
    out.push_str(gauge);
    out.push(',');
    out.push_str(&number(s.t));
    for v in [s.depth, s.level, s.vx, s.vy, s.discharge] {
        field(out, v);
    }
    out.push('\n');
}

/// The whole `gauges.csv`: one row per gauge per output time, gauges in the given order within
/// each time. All series must have the same output times.
pub fn gauges_csv(series: &[GaugeSeries]) -> String {
    let mut out = String::from(GAUGES_CSV_HEADER);
    let times = series.first().map_or(0, |s| s.samples.len());
    for k in 0..times {
        for g in series {
            gauges_csv_row(&mut out, &g.name, &g.samples[k]);
        }
    }
    out
}

/// An ESRI ASCII grid; NaN cells are written as NODATA.
pub fn ascii_grid(grid: &Grid) -> String {
    let mut out = String::with_capacity(grid.values.len() * 8 + 200);
    let _ = write!(
        out,
        "ncols {}\nnrows {}\nxllcorner {}\nyllcorner {}\ncellsize {}\nNODATA_value {}\n",
        grid.ncols,
        grid.nrows,
        number(grid.x0),
        number(grid.y0),
        number(grid.cell_size),
        number(NODATA)
    );
    for row in grid.values.chunks(grid.ncols.max(1)) {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                out.push(' ');
            }
            out.push_str(&number(if v.is_nan() { NODATA } else { *v }));
        }
        out.push('\n');
    }
    out
}

/// RFC 3339 (UTC, milliseconds) of a Unix time in ms.
pub fn rfc3339(ms: i64) -> String {
    let secs = ms.div_euclid(1000);
    let millis = ms.rem_euclid(1000);
    let days = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{millis:03}Z",
        sod / 3600,
        sod % 3600 / 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_from_before_the_pass_split_still_reads() {
        let old = r#"{"status":"completed","simulated_s":10,"wall_s":1.5,"steps":40,
            "particles_max":100,"particles_final":100,"particles_lost":0,
            "particle_steps_per_s":2666.7,"particle_spacing_m":0.5,"threads":2,
            "volume":{"initial_m3":1,"inflow_m3":0,"outflow_m3":0,"final_m3":1,"error_pct":0}}"#;
        let summary: Summary = serde_json::from_str(old).expect("an older summary");
        assert_eq!(summary.wall_by_pass, None);
        // And a summary without it writes none.
        let written = serde_json::to_string(&summary).unwrap();
        assert!(!written.contains("wall_by_pass"), "{written}");
    }

    #[test]
    fn numbers_read_back_exactly() {
        for v in [
            0.0,
            1.0,
            -2.0,
            0.1,
            1e-7,
            123.456,
            1.0 / 3.0,
            6.02e23,
            -9999.0,
        ] {
            assert_eq!(number(v).parse::<f64>().unwrap(), v, "{v}");
        }
        assert_eq!(number(3.0), "3");
        assert_eq!(number(0.25), "0.25");
    }

    #[test]
    fn csv_rows_by_time_then_gauge() {
        let s = |t, d: Option<f64>| GaugeSample {
            t,
            depth: d,
            level: d.map(|d| d + 1.0),
            vx: None,
            vy: None,
            discharge: None,
        };
        let series = vec![
            GaugeSeries {
                name: "A".into(),
                kind: GaugeKind::Point,
                samples: vec![s(0.0, Some(0.5)), s(1.0, Some(0.0))],
            },
            GaugeSeries {
                name: "B".into(),
                kind: GaugeKind::Point,
                samples: vec![s(0.0, None), s(1.0, Some(2.0))],
            },
        ];
        assert_eq!(
            gauges_csv(&series),
            "gauge,t,depth,level,vx,vy,discharge\nA,0,0.5,1.5,,,\nB,0,,,,,\nA,1,0,1,,,\nB,1,2,3,,,\n"
        );
    }

    #[test]
    fn rfc3339_dates() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00.000Z");
        assert_eq!(rfc3339(951_782_400_123), "2000-02-29T00:00:00.123Z");
        assert_eq!(rfc3339(1_797_202_800_000), "2026-12-13T23:00:00.000Z");
    }
}
