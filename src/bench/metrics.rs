//! The suite's error metrics, the convergence-order fit and the comparison of two speed–error
//! fronts. Everything works from what a run writes (gauges.csv), so the same code judges the
//! current binary and a baseline binary run as a subprocess.

use floodsph_results::{GaugeKind, GaugeSample, GaugeSeries};

/// Read a `gauges.csv` (SCENARIO.md: header `gauge,t,depth,level,vx,vy,discharge`, empty fields
/// where a value does not apply) into one series per gauge, in the order they first appear.
pub fn read_gauges_csv(text: &str) -> Result<Vec<GaugeSeries>, String> {
    let mut lines = text.lines();
    let header = lines.next().ok_or("gauges.csv is empty")?;
    if header.trim() != "gauge,t,depth,level,vx,vy,discharge" {
        return Err(format!("gauges.csv: unexpected header {header:?}"));
    }
    let mut series: Vec<GaugeSeries> = Vec::new();
    for (k, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != 7 {
            return Err(format!(
                "gauges.csv line {}: {} fields",
                k + 2,
                fields.len()
            ));
        }
        let number = |s: &str| -> Result<Option<f64>, String> {
            if s.is_empty() {
                Ok(None)
            } else {
                s.parse::<f64>()
                    .map(Some)
                    .map_err(|e| format!("gauges.csv line {}: {s:?}: {e}", k + 2))
            }
        };
        let sample = GaugeSample {
            t: number(fields[1])?.ok_or(format!("gauges.csv line {}: no time", k + 2))?,
            depth: number(fields[2])?,
            level: number(fields[3])?,
            vx: number(fields[4])?,
            vy: number(fields[5])?,
            discharge: number(fields[6])?,
        };
        let name = fields[0];
        match series.iter_mut().find(|s| s.name == name) {
            Some(s) => s.samples.push(sample),
            None => series.push(GaugeSeries {
                name: name.to_string(),
                kind: GaugeKind::Point,
                samples: vec![sample],
            }),
        }
    }
    Ok(series)
}

/// Depth of a sample, 0 where the gauge is dry (or records no depth).
fn depth(s: &GaugeSample) -> f64 {
    s.depth.unwrap_or(0.0)
}

/// The last sample of each gauge.
pub fn final_samples(gauges: &[GaugeSeries]) -> Vec<GaugeSample> {
    gauges
        .iter()
        .filter_map(|g| g.samples.last().copied())
        .collect()
}

/// Mean of |depth − exact(x)| over the points `xs` (one gauge each, same order) at the last
/// output time: the midpoint rule of the L1 norm when the points are the midpoints of equal
/// intervals. A dry gauge reads depth 0.
pub fn l1_depth_error(xs: &[f64], gauges: &[GaugeSeries], exact: impl Fn(f64) -> f64) -> f64 {
    let last = final_samples(gauges);
    if last.len() != xs.len() || xs.is_empty() {
        return f64::NAN;
    }
    xs.iter()
        .zip(&last)
        .map(|(&x, s)| (depth(s) - exact(x)).abs())
        .sum::<f64>()
        / xs.len() as f64
}

/// The largest speed |v| any gauge recorded at any output time (m/s); dry gauges count 0.
pub fn max_speed(gauges: &[GaugeSeries]) -> f64 {
    gauges
        .iter()
        .flat_map(|g| &g.samples)
        .map(|s| {
            let (u, v) = (s.vx.unwrap_or(0.0), s.vy.unwrap_or(0.0));
            (u * u + v * v).sqrt()
        })
        .fold(
            0.0,
            |m: f64, v| if v.is_nan() { f64::INFINITY } else { m.max(v) },
        )
}

/// The largest |depth difference| between two runs' gauges at their last output time, gauges
/// matched by name (a gauge missing from either counts as infinite error).
pub fn max_final_depth_difference(a: &[GaugeSeries], b: &[GaugeSeries]) -> f64 {
    if a.is_empty() {
        return f64::NAN;
    }
    a.iter()
        .map(|ga| {
            let other = b.iter().find(|gb| gb.name == ga.name);
            match (ga.samples.last(), other.and_then(|g| g.samples.last())) {
                (Some(x), Some(y)) => (depth(x) - depth(y)).abs(),
                _ => f64::INFINITY,
            }
        })
        .fold(0.0, f64::max)
}

/// Least-squares slope of ln(error) against ln(spacing): the observed convergence order.
/// Points with a non-positive or non-finite error or spacing are left out; `None` below two
/// points (or when every spacing is the same).
pub fn convergence_order(points: &[(f64, f64)]) -> Option<f64> {
    let logs: Vec<(f64, f64)> = points
        .iter()
        .filter(|(dx, e)| *dx > 0.0 && *e > 0.0 && dx.is_finite() && e.is_finite())
        .map(|(dx, e)| (dx.ln(), e.ln()))
        .collect();
    if logs.len() < 2 {
        return None;
    }
    let n = logs.len() as f64;
    let (mx, my) = logs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = logs.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    let sxy: f64 = logs.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// For every point (error, wall) of `after` whose error lies within the range of the `before`
/// front: the wall time `before` needs for that error (log–log interpolation between its points
/// sorted by error) divided by `after`'s wall time. Returns (error, ratio) pairs; a ratio of 2
/// means `after` is twice as fast at equal error.
pub fn speedup_at_equal_error(before: &[(f64, f64)], after: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut front: Vec<(f64, f64)> = before
        .iter()
        .filter(|(e, w)| *e > 0.0 && *w > 0.0 && e.is_finite() && w.is_finite())
        .map(|(e, w)| (e.ln(), w.ln()))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    if front.len() < 2 {
        return Vec::new();
    }
    after
        .iter()
        .filter(|(e, w)| *e > 0.0 && *w > 0.0 && e.is_finite() && w.is_finite())
        .filter_map(|&(e, w)| {
            let le = e.ln();
            let seg = front.windows(2).find(|s| le >= s[0].0 && le <= s[1].0)?;
            let (a, b) = (seg[0], seg[1]);
            let lw = if b.0 > a.0 {
                a.1 + (le - a.0) / (b.0 - a.0) * (b.1 - a.1)
            } else {
                a.1.min(b.1)
            };
            Some((e, lw.exp() / w))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(name: &str, samples: &[(f64, Option<f64>, Option<f64>)]) -> GaugeSeries {
        GaugeSeries {
            name: name.into(),
            kind: GaugeKind::Point,
            samples: samples
                .iter()
                .map(|&(t, d, vx)| GaugeSample {
                    t,
                    depth: d,
                    level: d,
                    vx,
                    vy: vx.map(|_| 0.0),
                    discharge: None,
                })
                .collect(),
        }
    }

    #[test]
    fn convergence_order_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = [0.4, 0.2, 0.1, 0.05]
            .iter()
            .map(|&dx: &f64| (dx, 3.0 * dx.powf(1.5)))
            .collect();
        let p = convergence_order(&pts).unwrap();
        assert!((p - 1.5).abs() < 1e-12, "{p}");
        // Noise around a line: the least-squares slope, not the end points' slope.
        let noisy = [(1.0, 1.0), (0.5, 0.3), (0.25, 0.0625)];
        let p = convergence_order(&noisy).unwrap();
        let (x, y): (Vec<f64>, Vec<f64>) = noisy.iter().map(|(a, b)| (a.ln(), b.ln())).unzip();
        let (mx, my) = (x.iter().sum::<f64>() / 3.0, y.iter().sum::<f64>() / 3.0);
        let slope = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - mx) * (b - my))
            .sum::<f64>()
            / x.iter().map(|a| (a - mx).powi(2)).sum::<f64>();
        assert!((p - slope).abs() < 1e-12);
        // Zero errors (the reference run itself) and single points give no order.
        assert!(convergence_order(&[(0.1, 0.0), (0.2, 1e-3)]).is_none());
        assert!(convergence_order(&[(0.1, 1e-3), (0.1, 2e-3)]).is_none());
    }

    #[test]
    fn gauges_csv_reads_back_what_results_writes() {
        let gauges = vec![
            series("A", &[(0.0, Some(0.5), Some(0.1)), (1.0, Some(0.0), None)]),
            series("B", &[(0.0, None, None), (1.0, Some(2.0), Some(-3.0))]),
        ];
        let text = floodsph_results::gauges_csv(&gauges);
        let back = read_gauges_csv(&text).unwrap();
        assert_eq!(back, gauges);
        assert!(read_gauges_csv("gauge,t\n").is_err());
    }

    #[test]
    fn l1_depth_error_is_the_mean_absolute_difference_at_the_last_time() {
        let xs = [0.5, 1.5];
        let gauges = vec![
            series("a", &[(0.0, Some(9.0), None), (1.0, Some(1.0), None)]),
            series("b", &[(0.0, Some(9.0), None), (1.0, None, None)]),
        ];
        // exact depth 2 at x=0.5 (|1-2| = 1), 0.5 at x = 1.5, dry gauge reads 0 (0.5).
        let e = l1_depth_error(&xs, &gauges, |x| if x < 1.0 { 2.0 } else { 0.5 });
        assert!((e - 0.75).abs() < 1e-15, "{e}");
        assert!(l1_depth_error(&[0.5], &gauges, |_| 0.0).is_nan());
    }

    #[test]
    fn max_speed_and_final_differences() {
        let a = vec![
            series(
                "p",
                &[(0.0, Some(1.0), Some(0.0)), (1.0, Some(1.2), Some(-0.3))],
            ),
            series("q", &[(0.0, Some(1.0), Some(0.2)), (1.0, None, None)]),
        ];
        assert!((max_speed(&a) - 0.3).abs() < 1e-15);
        let b = vec![
            series("q", &[(1.0, Some(0.1), None)]),
            series("p", &[(1.0, Some(1.0), None)]),
        ];
        assert!((max_final_depth_difference(&a, &b) - 0.2).abs() < 1e-12);
        let c = vec![series("p", &[(1.0, Some(1.0), None)])];
        assert_eq!(max_final_depth_difference(&a, &c), f64::INFINITY);
    }

    #[test]
    fn speedup_interpolates_the_before_front_in_log_log() {
        // Before: wall = 1 / error (error 1e-1 at 10 s, 1e-3 at 1000 s).
        let before = [(1e-1, 10.0), (1e-2, 100.0), (1e-3, 1000.0)];
        let after = [(3e-2, 10.0), (1e-4, 1.0), (1e-2, 25.0)];
        let r = speedup_at_equal_error(&before, &after);
        assert_eq!(
            r.len(),
            2,
            "the point outside the front's range is left out"
        );
        assert!((r[0].1 - (1.0 / 3e-2) / 10.0).abs() < 1e-9, "{r:?}");
        assert!((r[1].1 - 4.0).abs() < 1e-9, "{r:?}");
    }
}
