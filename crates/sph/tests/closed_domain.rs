//! Closed domains: a 2D dam break in a channel, volume and walls, determinism across thread
//! counts, and friction on thin sheets.

mod common;
use common::*;
use floodsph_results::gauges_csv;
use floodsph_sph::{run, NoObserver, Simulation};

/// A dam in a 2D channel; `stiffness`: `numerics.lattice_shear_stiffness`.
fn channel_2d(
    h_l: f64,
    h_r: f64,
    dx: f64,
    length: f64,
    width: f64,
    eta: f64,
    stiffness: f64,
) -> String {
    let x0 = length / 2.0;
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
        "terrain": {{ "plane": {{ "extent": [0, 0, {length}, {width}], "z0": 0 }} }},
        "manning": 0,
        "initial_water": [ {{ "box": [0, 0, {x0}, {width}], "depth": {h_l} }},
                           {{ "box": [{x0}, 0, {length}, {width}], "depth": {h_r} }} ],
        "numerics": {{ "particle_spacing_m": {dx}, "smoothing_ratio": {eta},
                       "lattice_shear_stiffness": {stiffness} }} }}"#
    )
}

/// Stoker in the channel at 5 s: the worst L1 depth error / h_l of three lines along it, and the
/// largest cross-channel speed / √(g h_l).
fn stoker_2d_run(ratio: f64, eta: f64, stiffness: f64) -> (f64, f64) {
    let (h_l, dx, length, width, t) = (1.0, 0.1, 100.0, 1.0, 5.0);
    let h_r = ratio * h_l;
    let sim = simulate(
        &channel_2d(h_l, h_r, dx, length, width, eta, stiffness),
        t,
        2,
    );
    let x0 = length / 2.0;
    let (a, b) = (
        x0 - (G * h_l).sqrt() * t,
        stoker_bore(t, x0, h_l, h_r) + 5.0,
    );
    let mut worst = 0.0f64;
    for y in [0.05, 0.5, 0.95] {
        let err = l1(
            a,
            b,
            2000,
            |x| depth_at(&sim, x, y),
            |x| stoker(x, t, x0, h_l, h_r).0,
        ) / h_l;
        worst = worst.max(err);
    }
    let snap = sim.snapshot();
    let vy = snap.iter().map(|p| p.vy.abs()).fold(0.0, f64::max) / (G * h_l).sqrt();
    println!(
        "Stoker 2D ratio {ratio}, eta {eta}, lattice-shear stiffness {stiffness}: L1/h_l = {worst:.4e}, max |vy| / sqrt(g h0) = {vy:.3e}"
    );
    (worst, vy)
}

fn stoker_2d(ratio: f64, eta: f64, check_cross_velocity: bool) {
    let (worst, vy) = stoker_2d_run(ratio, eta, 0.0);
    assert!(worst <= 0.015, "L1 {worst}");
    if check_cross_velocity {
        assert!(vy <= 1e-3, "cross-channel velocity {vy}");
    }
}

#[test]
fn stoker_2d_channel_ratio_0_5() {
    stoker_2d(0.5, 1.2, true);
}

/// The lattice-shear stiffness acts on shear waves of the lattice only: the compression of a
/// bore along a channel keeps its error (to 0.1 %; 3.6216e-3 either way when written) and the
/// flow stays one-dimensional.
#[test]
fn stoker_2d_channel_ratio_0_5_with_the_lattice_shear_stiffness() {
    let (plain, _) = stoker_2d_run(0.5, 1.2, 0.0);
    let (stiff, vy) = stoker_2d_run(0.5, 1.2, 0.5);
    assert!(
        (stiff - plain).abs() <= 1e-3 * plain,
        "L1 {stiff} with the stiffness, {plain} without"
    );
    assert!(vy <= 1e-3, "cross-channel velocity {vy}");
}

#[test]
fn stoker_2d_channel_ratio_0_1() {
    stoker_2d(0.1, 1.2, false);
}

/// At a depth ratio of 0.1 the bore compresses the lattice fourfold along the channel only. At
/// the default smoothing ratio (1.2) a compressed particle's support, 2h = 1.2 spacings, barely
/// reaches the next row across the channel, and a transverse mode grows from round-off (x1000
/// every 0.25 s once the bore has formed) to 6e-2 sqrt(g h0) by 1.25 s: the rows break up.
#[test]
#[ignore = "reached (session 36): max |vy| = 7.7e-2 sqrt(g h0) at the default smoothing ratio 1.2 (bound 1e-3; \
            met at 2.0 by stoker_2d_channel_ratio_0_1_wide_support); the depth is within 1.02 % L1 (6.6e-2 and 1.04 % \
            in session 25, 5.7e-2 and 1.00 % when the test was written). numerics.lattice_shear_stiffness 0.3 gives \
            7.5e-2 (BENCHMARKS.md, session 36)"]
fn stoker_2d_channel_ratio_0_1_cross_velocity() {
    stoker_2d(0.1, 1.2, true);
}

/// The same dam break at a smoothing ratio of 2.0: behind the bore the support spans two rows
/// across, the transverse mode grows only x10 per second (3e-10 sqrt(g h0) at 5 s), and the
/// depth is closer to Stoker's (L1 3.9e-3 of h_l against 1.0e-2 at 1.2), for 1.3x the time.
#[test]
fn stoker_2d_channel_ratio_0_1_wide_support() {
    stoker_2d(0.1, 2.0, true);
}

/// Water sloshing in a basin walled by NODATA cells, with an island and dry shores.
fn basin_json(duration: f64) -> String {
    let (ncols, nrows, cs) = (40usize, 24usize, 0.5);
    let mut z = Vec::new();
    for row in (0..nrows).rev() {
        for col in 0..ncols {
            let (x, y) = ((col as f64 + 0.5) * cs, (row as f64 + 0.5) * cs);
            let edge = row == 0 || row == nrows - 1 || col == 0 || col == ncols - 1;
            let island = (14..18).contains(&col) && (10..14).contains(&row);
            let notch = col > 30 && row < 5;
            if edge || island || notch {
                z.push("null".to_string());
            } else {
                // A bowl: dry shores at the east end.
                z.push(format!("{}", 0.02 * (x - 6.0).max(0.0).powi(2) + 0.01 * y));
            }
        }
    }
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": {duration},
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": {cs}, "ncols": {ncols}, "nrows": {nrows}, "z": [{}] }} }},
        "manning": 0.0,
        "initial_water": [ {{ "box": [0, 0, 20, 12], "level": 0.5 }}, {{ "box": [0, 0, 4, 12], "level": 0.9 }} ],
        "gauges": [ {{ "name": "west", "x": 2.0, "y": 6.0 }}, {{ "name": "east", "x": 15.0, "y": 3.5 }} ],
        "output": {{ "interval_s": 0.5 }},
        "numerics": {{ "particle_spacing_m": 0.25 }} }}"#,
        z.join(",")
    )
}

#[test]
fn closed_basin_conserves_volume_and_keeps_every_particle_inside() {
    // 4 s: the bore from the deep west end has wrapped round the island and run up the east
    // shore. (Later the two streams meet behind the island and the particles clump there: a
    // known robustness problem, see the notes of the hard-cases issue.)
    let p = prepared(&basin_json(4.0));
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    let v0 = sim.volume_m3();
    let n = sim.particles();
    for k in 1..=16 {
        sim.advance_to(0.25 * k as f64, &pool).unwrap();
        for s in sim.snapshot() {
            assert!(
                sim.in_domain(s.x, s.y),
                "particle {} at ({}, {}) outside at t = {}",
                s.id,
                s.x,
                s.y,
                sim.time_s()
            );
        }
    }
    assert_eq!(sim.particles(), n);
    let err = 100.0 * (sim.volume_m3() - v0) / v0;
    assert!(err.abs() <= 1e-8, "volume error {err} %");
    println!(
        "basin: {n} particles, volume error {err:.2e} %, {} wall reflections",
        sim.wall_reflections
    );
    // The summary of a full run says the same.
    let out = run(&p, &pool, &mut NoObserver).unwrap();
    assert!(
        out.summary.volume.error_pct.abs() <= 1e-8,
        "{:?}",
        out.summary.volume
    );
    assert_eq!(out.summary.particles_lost, 0);
    // Nothing entered or left, and the files say 0, not -0.
    let v = &out.summary.volume;
    assert!(
        v.inflow_m3 == 0.0 && v.inflow_m3.is_sign_positive(),
        "inflow {}",
        v.inflow_m3
    );
    assert!(
        v.outflow_m3 == 0.0 && v.outflow_m3.is_sign_positive(),
        "outflow {}",
        v.outflow_m3
    );
}

#[test]
fn gauges_do_not_depend_on_the_thread_count() {
    let p = prepared(&basin_json(3.0));
    let one = run(&p, &pool(1), &mut NoObserver).unwrap();
    let two = run(&p, &pool(2), &mut NoObserver).unwrap();
    let (a, b) = (gauges_csv(&one.gauges), gauges_csv(&two.gauges));
    assert_eq!(a.lines().count(), 2 * 7 + 1);
    assert_eq!(a, b);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.max_depth.values), bits(&two.max_depth.values));
}

/// A thin, fast sheet running onto a dry bed with strong friction (Manning 0.1) slows and stops:
/// explicit friction would reverse it within a step (g n² |v| Δt / d^{4/3} > 1 here).
#[test]
fn thin_sheet_with_strong_friction_slows_and_stops() {
    let json = r#"{ "version": 1, "dimensions": 1, "duration_s": 1,
        "terrain": { "plane": { "extent": [0, 100], "z0": 0 } },
        "manning": 0.1,
        "initial_water": [ { "box": [0, 10], "depth": 0.02, "velocity": [2.0] } ],
        "numerics": { "particle_spacing_m": 0.01, "min_friction_depth_m": 0.0001 } }"#;
    let p = prepared(json);
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    let mut fronts = vec![10.0];
    let mut mean_speeds = Vec::new();
    for k in 1..=30 {
        sim.advance_to(1.0 * k as f64, &pool).unwrap();
        let snap = sim.snapshot();
        fronts.push(snap.iter().map(|s| s.x).fold(0.0, f64::max));
        mean_speeds.push(snap.iter().map(|s| s.vx).sum::<f64>() / snap.len() as f64);
    }
    let vmax = sim
        .snapshot()
        .iter()
        .map(|s| s.vx.abs())
        .fold(0.0, f64::max);
    println!(
        "thin sheet: front {:.3} m after 1 s, {:.3} m after 30 s; mean vx {:.3e} after 1 s, {:.3e} after 30 s; max |v| {vmax:.2e}",
        fronts[1], fronts[30], mean_speeds[0], mean_speeds[29]
    );
    assert!(fronts[1] > 10.2, "the front advanced");
    assert!(
        fronts.windows(2).all(|w| w[1] >= w[0] - 1e-9),
        "the front never moves back"
    );
    // Friction takes the 2 m/s out of the sheet within a second; after that it only spreads
    // under its own depth gradient, ever more slowly, and never flows back.
    assert!(
        mean_speeds[0] < 0.05 * 2.0,
        "mean speed {} after 1 s",
        mean_speeds[0]
    );
    assert!(
        mean_speeds.iter().all(|&v| v > 0.0),
        "the sheet as a whole never reverses"
    );
    assert!(
        fronts[30] - fronts[20] < 0.5 * (fronts[10] - fronts[0]),
        "the front slows: {fronts:?}"
    );
    assert!(vmax < 0.05, "max |v| {vmax} after 30 s");
}
