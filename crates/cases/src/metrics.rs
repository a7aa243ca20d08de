//! The paper's error metrics for the steady profiles (CASES.md A, equations 10–12), and the
//! helpers that read a run's gauges or particles into stations along the channel.

use crate::hydraulics::GvfProfile;
use crate::GRAVITY;
use floodsph_results::GaugeSeries;
use floodsph_scenario::Scenario;
use floodsph_sph::ParticleState;

/// One reading along the channel: position, depth and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Station {
    pub x: f64,
    pub y: f64,
    pub depth: f64,
    pub vx: f64,
    pub vy: f64,
}

/// The three maximum errors of Table 5.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProfileErrors {
    /// max |d − d_sa| / d_sa
    pub depth: f64,
    /// max |vx − vx_sa| / √(g d_sa)
    pub vx: f64,
    /// max |vy| / √(g d_sa) (0 in 1D)
    pub vy: f64,
    /// Stations compared.
    pub stations: usize,
    /// Where each maximum was reached (x, m): depth, vx, vy.
    pub at_x: [f64; 3],
}

/// Errors of `stations` against the semi-analytical profile, over the stations whose x lies in
/// `window` (the open ends of the channel, where the kernel is truncated, are left out by the
/// caller's choice of window; stations without water count as an error of 1 in depth).
pub fn profile_errors(stations: &[Station], sa: &GvfProfile, window: (f64, f64)) -> ProfileErrors {
    let mut e = ProfileErrors::default();
    for s in stations
        .iter()
        .filter(|s| s.x >= window.0 && s.x <= window.1)
    {
        let d_sa = sa.depth_at(s.x);
        let v_sa = sa.velocity_at(s.x);
        let c = (GRAVITY * d_sa).sqrt();
        let ed = (s.depth - d_sa).abs() / d_sa;
        let evx = (s.vx - v_sa).abs() / c;
        let evy = s.vy.abs() / c;
        for (k, (err, max)) in [(ed, &mut e.depth), (evx, &mut e.vx), (evy, &mut e.vy)]
            .into_iter()
            .enumerate()
        {
            if err.is_nan() || err > *max {
                *max = if err.is_nan() { f64::INFINITY } else { err };
                e.at_x[k] = s.x;
            }
        }
        e.stations += 1;
    }
    e
}

/// The stations of a run's point gauges at its last output time (x, y from the scenario; a dry
/// gauge reads depth 0 and velocity 0).
pub fn stations_from_gauges(scenario: &Scenario, gauges: &[GaugeSeries]) -> Vec<Station> {
    stations_from_gauges_at(scenario, gauges, usize::MAX)
}

/// As [`stations_from_gauges`], at output number `k` (clamped to the last).
pub fn stations_from_gauges_at(
    scenario: &Scenario,
    gauges: &[GaugeSeries],
    k: usize,
) -> Vec<Station> {
    scenario
        .gauges
        .iter()
        .zip(gauges)
        .filter(|(g, _)| g.segment.is_none())
        .filter_map(|(g, series)| {
            let s = series
                .samples
                .get(k.min(series.samples.len().checked_sub(1)?))?;
            Some(Station {
                x: g.x?,
                y: g.y.unwrap_or(0.0),
                depth: s.depth.unwrap_or(0.0),
                vx: s.vx.unwrap_or(0.0),
                vy: s.vy.unwrap_or(0.0),
            })
        })
        .collect()
}

/// The fraction of a run's simulated time, at its end, over which [`errors_over_the_last_part`]
/// looks: a run that does not settle to a steady state (M2 at a near-critical control, where
/// the particles' passage out of the domain makes the last stations' depth swing) is judged
/// by the spread of its errors there, not by one output that may fall anywhere in a swing.
pub const LAST_PART: f64 = 0.25;

/// Where the last [`LAST_PART`] of a run whose last output is at `last_t` begins.
pub fn last_part_from(last_t: f64) -> f64 {
    (1.0 - LAST_PART) * last_t
}

/// The errors of [`profile_errors`] at every output in the last [`LAST_PART`] of the run
/// (outputs at t >= [`last_part_from`] the last output's t; at least the last output).
pub fn errors_over_the_last_part(
    scenario: &Scenario,
    gauges: &[GaugeSeries],
    sa: &GvfProfile,
    window: (f64, f64),
) -> Vec<ProfileErrors> {
    let Some(times) = gauges
        .iter()
        .zip(&scenario.gauges)
        .find(|(_, g)| g.segment.is_none())
        .map(|(s, _)| s.samples.iter().map(|x| x.t).collect::<Vec<f64>>())
    else {
        return Vec::new();
    };
    let Some(&last) = times.last() else {
        return Vec::new();
    };
    let from = last_part_from(last);
    times
        .iter()
        .enumerate()
        .filter(|(_, &t)| t >= from)
        .map(|(k, _)| profile_errors(&stations_from_gauges_at(scenario, gauges, k), sa, window))
        .collect()
}

/// The median of a list (NaN-free; NaN if empty).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let k = v.len();
    if k == 0 {
        f64::NAN
    } else if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// Median and maximum of a list (NaN-free; (NaN, NaN) if empty).
pub fn median_and_max(values: &[f64]) -> (f64, f64) {
    let max = values.iter().copied().fold(f64::NAN, f64::max);
    (median(values), max)
}

/// Every fluid particle as a station (the paper's errors are over the particles).
pub fn stations_from_particles(particles: &[ParticleState]) -> Vec<Station> {
    particles
        .iter()
        .map(|p| Station {
            x: p.x,
            y: p.y,
            depth: p.depth,
            vx: p.vx,
            vy: p.vy,
        })
        .collect()
}
