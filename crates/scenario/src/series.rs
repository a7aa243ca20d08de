//! Evaluating time series: piecewise linear between points, constant before the first point and
//! after the last (SCENARIO.md says "constant after its last point"; before the first point the
//! first value holds, so a series starting at t > 0 needs no point at t = 0).

use crate::types::ValueOrSeries;

/// The value of a validated series at time `t` (0 for an empty series).
pub fn series_at(series: &[[f64; 2]], t: f64) -> f64 {
    let (Some(first), Some(last)) = (series.first(), series.last()) else {
        return 0.0;
    };
    if t <= first[0] {
        return first[1];
    }
    if t >= last[0] {
        return last[1];
    }
    // The first point with time > t; it exists and is not the first point.
    let i = series.partition_point(|p| p[0] <= t);
    let ([t0, v0], [t1, v1]) = (series[i - 1], series[i]);
    v0 + (v1 - v0) * (t - t0) / (t1 - t0)
}

/// The integral of a validated series from `t0` to `t1` (e.g. the volume of a hydrograph over a
/// run). Negative if `t1 < t0`.
pub fn series_integral(series: &[[f64; 2]], t0: f64, t1: f64) -> f64 {
    if t1 < t0 {
        return -series_integral(series, t1, t0);
    }
    if series.is_empty() || t1 == t0 {
        return 0.0;
    }
    // Trapezoids between the breakpoints inside (t0, t1); the series is linear between them.
    let mut total = 0.0;
    let mut t_prev = t0;
    let mut v_prev = series_at(series, t0);
    for &[t, v] in series.iter().filter(|p| p[0] > t0 && p[0] < t1) {
        total += 0.5 * (v_prev + v) * (t - t_prev);
        t_prev = t;
        v_prev = v;
    }
    total + 0.5 * (v_prev + series_at(series, t1)) * (t1 - t_prev)
}

impl ValueOrSeries {
    /// The value at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        match self {
            ValueOrSeries::Constant(v) => *v,
            ValueOrSeries::Series(s) => series_at(s, t),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const HYDROGRAPH: [[f64; 2]; 6] = [
        [0.0, 0.0],
        [5.0, 0.0],
        [15.0, 65.5],
        [25.0, 65.5],
        [35.0, 0.0],
        [900.0, 0.0],
    ];

    #[test]
    fn values_interpolate_and_hold_at_the_ends() {
        assert_eq!(series_at(&HYDROGRAPH, -1.0), 0.0);
        assert_eq!(series_at(&HYDROGRAPH, 10.0), 32.75);
        assert_eq!(series_at(&HYDROGRAPH, 15.0), 65.5);
        assert_eq!(series_at(&HYDROGRAPH, 30.0), 32.75);
        assert_eq!(series_at(&[[10.0, 3.0]], 0.0), 3.0);
        assert_eq!(series_at(&[[0.0, 1.0], [10.0, 2.0]], 1e9), 2.0);
        assert_eq!(series_at(&[], 1.0), 0.0);
    }

    #[test]
    fn integral_of_the_ea_test3_hydrograph_is_1310_m3() {
        assert!((series_integral(&HYDROGRAPH, 0.0, 900.0) - 1310.0).abs() < 1e-9);
        // Part of a ramp: from 10 to 15 s, mean 49.125 over 5 s.
        assert!((series_integral(&HYDROGRAPH, 10.0, 15.0) - 245.625).abs() < 1e-9);
        // Past the end, the last value holds.
        assert_eq!(series_integral(&[[0.0, 2.0]], 0.0, 10.0), 20.0);
        assert_eq!(
            series_integral(&HYDROGRAPH, 20.0, 10.0),
            -series_integral(&HYDROGRAPH, 10.0, 20.0)
        );
    }

    #[test]
    fn constant_or_series() {
        assert_eq!(ValueOrSeries::Constant(2.5).at(100.0), 2.5);
        assert_eq!(
            ValueOrSeries::Series(vec![[0.0, 0.0], [2.0, 4.0]]).at(1.0),
            2.0
        );
    }
}
