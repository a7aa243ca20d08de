//! `numerics.stop_when_steady`: is the flow steady to a tolerance over a time window?

use floodsph_results::GaugeSample;
use floodsph_scenario::SteadyStop;

/// The monitored quantities at each output time.
pub(crate) struct SteadyMonitor {
    tolerance: f64,
    window_s: f64,
    wet_depth_m: f64,
    history: Vec<(f64, Vec<f64>)>,
}

impl SteadyMonitor {
    pub(crate) fn new(stop: &SteadyStop, output_interval_s: f64, wet_depth_m: f64) -> Self {
        SteadyMonitor {
            tolerance: stop.tolerance,
            window_s: stop.window_s.unwrap_or(10.0 * output_interval_s),
            wet_depth_m,
            history: Vec::new(),
        }
    }

    /// Record the state at output time `t`; true once it has been steady over the whole window.
    ///
    /// Scales: the volume and depths their own value (depths no less than `wet_depth_m`); a
    /// gauge's speed the wave speed √(g d) there, and the kinetic energy that of all the water
    /// moving at the wave speed of a sheet `wet_depth_m` deep. Water at rest is then steady
    /// though its tiny speeds change by large fractions.
    pub(crate) fn record(
        &mut self,
        t: f64,
        volume_m3: f64,
        kinetic_energy_j: f64,
        gauges: &[GaugeSample],
    ) -> bool {
        let g = crate::GRAVITY;
        let energy_floor = 0.5 * crate::WATER_DENSITY * volume_m3 * g * self.wet_depth_m;
        let mut values = vec![volume_m3, kinetic_energy_j];
        let mut scales = vec![
            volume_m3.abs().max(1e-300),
            kinetic_energy_j.abs().max(energy_floor).max(1e-300),
        ];
        for s in gauges {
            let depth = s.depth.unwrap_or(0.0);
            values.push(depth);
            scales.push(depth.max(self.wet_depth_m));
            values.push(s.vx.unwrap_or(0.0).hypot(s.vy.unwrap_or(0.0)));
            scales.push((g * depth.max(self.wet_depth_m)).sqrt());
        }
        self.history.push((t, values));
        let (_, now) = self.history.last().expect("just pushed");
        let start = t - self.window_s;
        if self.history[0].0 > start + 1e-9 * self.window_s.max(1.0) {
            return false; // not a whole window yet
        }
        self.history
            .iter()
            .filter(|(s, _)| *s >= start - 1e-9 * self.window_s.max(1.0))
            .all(|(_, past)| {
                past.iter()
                    .zip(now)
                    .zip(&scales)
                    .all(|((p, c), s)| (p - c).abs() <= self.tolerance * s)
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steady_only_after_a_whole_quiet_window() {
        let stop = SteadyStop {
            tolerance: 1e-3,
            window_s: Some(30.0),
        };
        let mut m = SteadyMonitor::new(&stop, 10.0, 0.01);
        // Changing, then quiet from t = 40.
        let energy = |t: f64| if t < 40.0 { 100.0 + t } else { 140.0 };
        let mut steady_at = None;
        for k in 0..12 {
            let t = 10.0 * k as f64;
            if m.record(t, 5.0, energy(t), &[]) && steady_at.is_none() {
                steady_at = Some(t);
            }
        }
        assert_eq!(steady_at, Some(70.0));
    }
}
