//! Flood waves in a straight channel (CASES.md B): the inflow hydrographs, and what is judged of
//! a run: peaks along the channel and the rating curve (discharge against level) at a station.

use crate::channel_fv::WaveChannel;
use floodsph_results::GaugeSeries;

/// A triangular flood hydrograph on a base flow: from `base` at `start_s`, a linear rise to
/// `peak` at half the time base and a linear fall back to `base` at `start_s + time_base_s`
/// (the paper gives its hydrographs only as figures; this is our reading of them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hydrograph {
    pub base_m3_s: f64,
    pub peak_m3_s: f64,
    pub start_s: f64,
    pub time_base_s: f64,
}

/// Attenuation (diffusive wave): 80 → 500 → 80 m³/s over 2000 s.
pub const ATTENUATION: Hydrograph = Hydrograph {
    base_m3_s: 80.0,
    peak_m3_s: 500.0,
    start_s: 0.0,
    time_base_s: 2000.0,
};
/// Translation (kinematic wave): 150 → 800 → 150 m³/s over 1500 s.
pub const TRANSLATION: Hydrograph = Hydrograph {
    base_m3_s: 150.0,
    peak_m3_s: 800.0,
    start_s: 0.0,
    time_base_s: 1500.0,
};

/// The channels of the two wave cases (CASES.md B): 15 km x 60 m, minimum friction depth 0.05 m.
pub const TRANSLATION_CHANNEL: WaveChannel = WaveChannel {
    length_m: 15000.0,
    width_m: 60.0,
    slope: 0.01,
    manning: 0.02,
    min_friction_depth_m: 0.05,
};
pub const ATTENUATION_CHANNEL: WaveChannel = WaveChannel {
    length_m: 15000.0,
    width_m: 60.0,
    slope: 0.001,
    manning: 0.03,
    min_friction_depth_m: 0.05,
};

impl Hydrograph {
    /// Discharge at time `t_s`.
    pub fn discharge_at(&self, t_s: f64) -> f64 {
        let s = (t_s - self.start_s) / self.time_base_s;
        let rise = self.peak_m3_s - self.base_m3_s;
        if (0.0..=0.5).contains(&s) {
            self.base_m3_s + rise * 2.0 * s
        } else if s > 0.5 && s <= 1.0 {
            self.base_m3_s + rise * 2.0 * (1.0 - s)
        } else {
            self.base_m3_s
        }
    }

    /// The breakpoints `[[t, Q], ...]` as a scenario series from t = 0.
    pub fn series(&self) -> Vec<[f64; 2]> {
        let mut s = vec![];
        if self.start_s > 0.0 {
            s.push([0.0, self.base_m3_s]);
        }
        s.push([self.start_s, self.base_m3_s]);
        s.push([self.start_s + 0.5 * self.time_base_s, self.peak_m3_s]);
        s.push([self.start_s + self.time_base_s, self.base_m3_s]);
        s
    }

    /// Volume above the base flow (m³): (peak − base) × time base / 2.
    pub fn flood_volume_m3(&self) -> f64 {
        0.5 * (self.peak_m3_s - self.base_m3_s) * self.time_base_s
    }
}

/// The peak of one quantity of a gauge's series: (time, value).
pub fn peak(
    series: &GaugeSeries,
    value: impl Fn(&floodsph_results::GaugeSample) -> Option<f64>,
) -> Option<(f64, f64)> {
    series
        .samples
        .iter()
        .filter_map(|s| value(s).map(|v| (s.t, v)))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// The rating curve of a station: (level, discharge) pairs in time order. `discharge` is the
/// gauge's discharge (1D point gauges, 2D line gauges) or, for a 2D point gauge, `width ×
/// depth × vx` (the caller passes the width; `None` uses the recorded discharge only).
pub fn rating_curve(series: &GaugeSeries, width_m: Option<f64>) -> Vec<(f64, f64)> {
    series
        .samples
        .iter()
        .filter_map(|s| {
            let q = match (s.discharge, width_m) {
                (Some(q), _) => q,
                (None, Some(w)) => w * s.depth? * s.vx?,
                (None, None) => return None,
            };
            Some((s.level?, q))
        })
        .collect()
}

/// Loop width of a rating curve: the largest difference in level between the rising and the
/// falling limb at the same discharge (m), sampled at 20 discharges between the limbs' common
/// range. 0 for a single-valued curve.
pub fn loop_width_m(curve: &[(f64, f64)]) -> f64 {
    let Some(k_peak) = (0..curve.len()).max_by(|&a, &b| curve[a].1.total_cmp(&curve[b].1)) else {
        return 0.0;
    };
    let (rising, falling) = curve.split_at(k_peak + 1);
    if rising.len() < 2 || falling.is_empty() {
        return 0.0;
    }
    let level_at = |limb: &[(f64, f64)], q: f64| -> Option<f64> {
        limb.windows(2).find_map(|w| {
            let ((z0, q0), (z1, q1)) = (w[0], w[1]);
            let (lo, hi) = (q0.min(q1), q0.max(q1));
            (q >= lo && q <= hi && hi > lo).then(|| z0 + (q - q0) / (q1 - q0) * (z1 - z0))
        })
    };
    let q_max = curve[k_peak].1;
    let q_min = rising[0].1.max(falling[falling.len() - 1].1);
    let mut falling_full = vec![curve[k_peak]];
    falling_full.extend_from_slice(falling);
    (1..20)
        .filter_map(|k| {
            let q = q_min + (q_max - q_min) * k as f64 / 20.0;
            Some((level_at(rising, q)? - level_at(&falling_full, q)?).abs())
        })
        .fold(0.0, f64::max)
}
