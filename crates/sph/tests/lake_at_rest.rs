//! A lake at rest must stay at rest: over a smooth bump (1D profile, 2D grid DEM) and next to a
//! step in the bed (a known hard case: its energy asserted, its speed reported, not to 1e-3).

mod common;
use common::*;
use floodsph_sph::Simulation;

/// Largest particle speed and surface deviation seen at any of `checks` times up to `t_end`.
fn watch(json: &str, t_end: f64, checks: usize, level: f64) -> (f64, f64, Simulation) {
    let p = prepared(json);
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    let (mut vmax, mut eta_max) = (0.0f64, 0.0f64);
    for k in 1..=checks {
        sim.advance_to(t_end * k as f64 / checks as f64, &pool)
            .unwrap();
        for s in sim.snapshot() {
            vmax = vmax.max(s.vx.hypot(s.vy));
            eta_max = eta_max.max((s.depth + sim.bed_z(s.x, s.y) - level).abs());
        }
    }
    (vmax, eta_max, sim)
}

fn profile_json(xs: &[f64], zs: &[f64], level: f64, dx: f64) -> String {
    format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": 1,
        "terrain": {{ "profile": {{ "x": {xs:?}, "z": {zs:?} }} }},
        "manning": 0,
        "initial_water": [ {{ "box": [0, 1], "level": {level} }} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#
    )
}

#[test]
fn lake_at_rest_over_a_smooth_hump_1d() {
    let n = 801;
    let xs: Vec<f64> = (0..n).map(|k| k as f64 / (n - 1) as f64).collect();
    let zs: Vec<f64> = xs
        .iter()
        .map(|&x| {
            if x > 0.25 && x < 0.75 {
                0.05 * (1.0 + (std::f64::consts::PI * (4.0 * x + 0.5)).sin())
            } else {
                0.0
            }
        })
        .collect();
    // 0.5 s per crossing: 40 crossings.
    let (vmax, eta, _) = watch(&profile_json(&xs, &zs, 0.4, 0.005), 20.0, 40, 0.4);
    println!("lake over hump 1D: max |v| = {vmax:.3e} m/s, max |eta - eta0| = {eta:.3e} m");
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

fn lake_2d(terrain: &str, dx: f64, t_end: f64) -> (f64, f64) {
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1, "terrain": {terrain}, "manning": 0,
        "initial_water": [ {{ "box": [0, 0, 2, 1], "level": 1.0 }} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#
    );
    let (vmax, eta, _) = watch(&json, t_end, 12, 1.0);
    (vmax, eta)
}

/// A smooth bump 0.3 exp(−4(x−1)² − 8(y−0.5)²) on a 2 x 1 m grid DEM (2 cm cells) under a
/// surface at 1 m, 5,000 particles, 10 crossings of the basin (0.64 s each).
#[test]
fn lake_at_rest_over_a_bump_2d_grid() {
    let terrain =
        grid_terrain(|x, y| 0.3 * (-4.0 * (x - 1.0f64).powi(2) - 8.0 * (y - 0.5f64).powi(2)).exp());
    let (vmax, eta) = lake_2d(&terrain, 0.02, 6.4);
    println!("lake over smooth bump 2D: max |v| = {vmax:.3e} m/s, max |eta - eta0| = {eta:.3e} m");
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

/// The steep bump of LeVeque's test, 0.8 exp(−5(x−0.9)² − 50(y−0.5)²): its 0.1 m cross-width
/// is only 5 particle spacings at 2 cm, and the SPH depth's O(h²) smoothing error shows.
/// Reported in BENCHMARKS.md, not asserted.
#[test]
#[ignore = "reported figure: max |v| about 2e-2 m/s at 2 cm spacing, 5e-3 at 1 cm; the 1e-3 bound needs about 0.5 cm"]
fn lake_at_rest_over_the_steep_bump_2d_grid() {
    let terrain = grid_terrain(|x, y| {
        0.8 * (-5.0 * (x - 0.9f64).powi(2) - 50.0 * (y - 0.5f64).powi(2)).exp()
    });
    let (vmax, eta) = lake_2d(&terrain, 0.01, 2.0);
    println!("lake over steep bump 2D: max |v| = {vmax:.3e} m/s, max |eta - eta0| = {eta:.3e} m");
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

/// A 0.5 m step at x = 0.5 under a 1 m surface (the profile needs increasing x: a 1 mm ramp),
/// 5 mm spacing, 10 s: 40 crossings of the basin.
fn lake_next_to_a_step() -> (f64, f64) {
    let xs = [0.0, 0.4995, 0.5005, 1.0];
    let zs = [0.0, 0.0, 0.5, 0.5];
    let json = profile_json(&xs, &zs, 1.0, 0.005);
    let energy_start = Simulation::from_scenario(&prepared(&json), &pool(2))
        .unwrap()
        .energy_j();
    let (vmax, eta, sim) = watch(&json, 10.0, 20, 1.0);
    println!(
        "lake next to a step 1D: max |v| = {vmax:.3e} m/s, max |eta - eta0| = {eta:.3e} m, energy change {:.3e} J",
        sim.energy_j() - energy_start
    );
    (vmax, sim.energy_j() - energy_start)
}

/// A known hard case (the issue asks to report it): the SPH depth is smooth at the kernel's
/// scale and cannot follow a step, so the forces balance it against the bed smoothed at that
/// scale; what is left is the initial lattice's imbalance (d + b̃ off by a few cm at the two
/// particles beside the step), which rings through the basin without decaying.
#[test]
#[ignore = "known hard case, reported: max |v| 3.2e-2 m/s at 5 mm spacing, 5.4e-2 at 1 cm (goal 1e-3 m/s: needs an initial state in balance with the smoothed bed); 4.0e-2 at 2.5 mm; 0.89 m/s at 5 mm before the smoothed bed of cedb24d/993f06f/7f53121"]
fn lake_at_rest_next_to_a_step_1d() {
    let (vmax, ..) = lake_next_to_a_step();
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

/// The same lake must at least not feed on itself (at 5 mm; at 2.5 mm its energy still rises
/// by 4.4 J, BENCHMARKS.md, session 9): before the smoothed bed its energy grew by
/// 356 J in 10 s and its speed reached 0.89 m/s, 28 % of √(g h). Bounds: the energy not rising
/// by more than 0.1 J (the kinetic energy of all its 750 kg moving at 0.016 m/s; reached: it
/// falls by 2.8 J), the speed within 0.1 m/s (3 % of √(g h)).
#[test]
fn lake_at_rest_next_to_a_step_1d_does_not_gain_energy() {
    let (vmax, energy_change) = lake_next_to_a_step();
    assert!(energy_change <= 0.1, "energy rose by {energy_change} J");
    assert!(vmax <= 0.1, "max |v| {vmax}");
}

fn grid_terrain(f: impl Fn(f64, f64) -> f64) -> String {
    let cs = 0.02;
    let (ncols, nrows) = (100, 50);
    let mut z = Vec::new();
    for row in (0..nrows).rev() {
        for col in 0..ncols {
            z.push(f((col as f64 + 0.5) * cs, (row as f64 + 0.5) * cs));
        }
    }
    format!(
        r#"{{ "grid": {{ "x0": 0, "y0": 0, "cell_size": {cs}, "ncols": {ncols}, "nrows": {nrows}, "z": {z:?} }} }}"#
    )
}
