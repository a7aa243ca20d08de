//! A lake at rest must stay at rest: over a smooth bump (1D profile, 2D grid DEM) and next to a
//! step in the bed (settled before t = 0: `numerics.initial_settling_s`).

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

/// LeVeque's steep bump, 0.8 exp(−5(x−0.9)² − 50(y−0.5)²), as a grid DEM.
fn steep_bump_terrain() -> String {
    grid_terrain(|x, y| 0.8 * (-5.0 * (x - 0.9f64).powi(2) - 50.0 * (y - 0.5f64).powi(2)).exp())
}

/// The steep bump of LeVeque's test, 0.8 exp(−5(x−0.9)² − 50(y−0.5)²): its 0.1 m cross-width
/// is only 5 particle spacings at 2 cm, and the SPH depth's O(h²) smoothing error shows.
/// Figures in BENCHMARKS.md (the closed-domain solver's accuracy table, and sessions 35 and 36).
#[test]
#[ignore = "reported figure: max |v| about 2e-2 m/s at 2 cm spacing, 5e-3 at 1 cm; the 1e-3 bound needs about 0.5 cm. \
            Settled first (session 35, numerics.initial_settling_s 5) it is not a fix: at 2 cm 1.3e-5 m/s at 2 s, then \
            a mode grows 30-fold every 2 s from 8 s to 5.9e-2 m/s at 24 s; at 1 cm the same from 28 s. Lakes hold where \
            the bed rises across a kernel by less than about 0.6 of the depth. The mode is the lattice's Nyquist shear across the \
            ridge; numerics.lattice_shear_stiffness 0.5 holds the settled lake (the test below; BENCHMARKS.md, sessions 35 and 36)"]
fn lake_at_rest_over_the_steep_bump_2d_grid() {
    let terrain = steep_bump_terrain();
    let (vmax, eta) = lake_2d(&terrain, 0.01, 2.0);
    println!("lake over steep bump 2D: max |v| = {vmax:.3e} m/s, max |eta - eta0| = {eta:.3e} m");
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

/// The same bump under the same lake at 2 cm, settled for 5 s and watched for 40 s (62
/// crossings), with `numerics.lattice_shear_stiffness` 0.5. Without the stiffness the lattice's
/// shortest shear wave across the ridge grows from about 9 s (4e-2 m/s by 16 s); at 0.3 it
/// grows from about 42 s (BENCHMARKS.md, session 36).
#[test]
fn lake_at_rest_over_the_steep_bump_2d_grid_settled_with_the_lattice_shear_stiffness() {
    let terrain = steep_bump_terrain();
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1, "terrain": {terrain}, "manning": 0,
        "initial_water": [ {{ "box": [0, 0, 2, 1], "level": 1.0 }} ],
        "numerics": {{ "particle_spacing_m": 0.02, "initial_settling_s": 5,
                       "lattice_shear_stiffness": 0.5 }} }}"#
    );
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&prepared(&json), &pool).unwrap();
    let energy_start = sim.energy_j();
    let (mut vmax, mut eta) = (0.0f64, 0.0f64);
    for k in 1..=20 {
        sim.advance_to(2.0 * k as f64, &pool).unwrap();
        for s in sim.snapshot() {
            vmax = vmax.max(s.vx.hypot(s.vy));
            eta = eta.max((s.depth + sim.bed_z(s.x, s.y) - 1.0).abs());
        }
    }
    let energy_change = sim.energy_j() - energy_start;
    println!(
        "lake over steep bump 2D, settled, lattice-shear stiffness 0.5: max |v| = {vmax:.3e} m/s, max |eta - eta0| = {eta:.3e} m, energy change {energy_change:.3e} J"
    );
    assert!(vmax <= 1e-3, "max |v| {vmax}");
    // The kinetic energy of the lake (1,840 kg) moving at 1e-3 m/s: 9e-4 J.
    assert!(energy_change <= 1e-3, "energy rose by {energy_change} J");
}

/// A 0.5 m step at x = 0.5 under a 1 m surface (the profile needs increasing x: a 1 mm ramp),
/// 10 s: 40 crossings of the basin. `settling_s`: `numerics.initial_settling_s`.
fn lake_next_to_a_step(dx: f64, settling_s: Option<f64>) -> (f64, f64) {
    let xs = [0.0, 0.4995, 0.5005, 1.0];
    let zs = [0.0, 0.0, 0.5, 0.5];
    let mut json = profile_json(&xs, &zs, 1.0, dx);
    if let Some(s) = settling_s {
        json = json.replace(
            r#""particle_spacing_m": "#,
            &format!(r#""initial_settling_s": {s}, "particle_spacing_m": "#),
        );
    }
    let start = Simulation::from_scenario(&prepared(&json), &pool(2)).unwrap();
    // Settling happens before t = 0 and in a closed basin: the clock and the step count start
    // at zero, and the volume is the initial water's, to round-off (the masses are fixed).
    assert_eq!((start.time_s(), start.steps()), (0.0, 0));
    let laid = Simulation::from_scenario(&prepared(&profile_json(&xs, &zs, 1.0, dx)), &pool(2))
        .unwrap()
        .volume_m3();
    assert!(
        (start.volume_m3() - laid).abs() <= 1e-12 * laid,
        "settled volume {} against {laid} m³",
        start.volume_m3()
    );
    let energy_start = start.energy_j();
    let (vmax, eta, sim) = watch(&json, 10.0, 20, 1.0);
    println!(
        "lake next to a step 1D, {dx} m, settling {settling_s:?} s: max |v| = {vmax:.3e} m/s, max |eta - eta0| = {eta:.3e} m, energy change {:.3e} J",
        sim.energy_j() - energy_start
    );
    (vmax, sim.energy_j() - energy_start)
}

/// The SPH depth is smooth at the kernel's scale and cannot follow a step, so the forces
/// balance it against the bed smoothed at that scale (b̃). The lattice the water is laid on is
/// not in balance with b̃ (d + b̃ off by about 2 cm at the two particles beside the step), and
/// that imbalance rings through the basin without decaying: 3.2e-2 m/s at 5 mm, 5.4e-2 at
/// 1 cm. Settled for 8 s first, the lake stays at rest: 7e-7 m/s at 5 mm (1.2e-6 at 1 cm).
#[test]
fn lake_at_rest_next_to_a_step_1d() {
    let (vmax, energy_change) = lake_next_to_a_step(0.005, Some(8.0));
    assert!(vmax <= 1e-3, "max |v| {vmax}");
    assert!(energy_change <= 1e-3, "energy rose by {energy_change} J");
}

/// At 2.5 mm the 1 mm ramp is less than a spacing wide. Settled for 8 s the lake holds:
/// max |v| 1.9e-5 m/s and its energy falling by 0.14 J over 10 s (measured at cf19bea and
/// since; when the test was written it reached 2.4e-2 m/s and rose by 7.1 J, and it stayed
/// ignored after it had come within its bounds).
#[test]
fn lake_at_rest_next_to_a_step_1d_at_2_5_mm() {
    let (vmax, energy_change) = lake_next_to_a_step(0.0025, Some(8.0));
    assert!(vmax <= 1e-3, "max |v| {vmax}");
    assert!(energy_change <= 1e-3, "energy rose by {energy_change} J");
}

/// Unsettled, the same lake must at least not feed on itself (at 5 mm): before the smoothed
/// bed its energy grew by 356 J in 10 s and its speed reached 0.89 m/s, 28 % of √(g h).
/// Bounds: the energy not rising by more than 0.1 J (the kinetic energy of all its 750 kg
/// moving at 0.016 m/s; reached: it falls by 2.8 J), the speed within 0.1 m/s (3 % of √(g h);
/// reached 3.2e-2).
#[test]
fn lake_at_rest_next_to_a_step_1d_does_not_gain_energy() {
    let (vmax, energy_change) = lake_next_to_a_step(0.005, None);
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

/// The initial settling can be cancelled, as the run can (a job's cancel lands during it): the
/// observer sees progress at t = 0 while the water settles, and a `Break` then ends the run at
/// once, `cancelled` at t = 0 with the t = 0 gauges only. (Settling 200 s at 1 cm spacing takes
/// seconds; had the settling ignored the observer, the run would have broken off after t = 0.)
#[test]
fn initial_settling_can_be_cancelled() {
    struct CancelAtFirstProgress {
        seen: Vec<f64>,
    }
    impl floodsph_sph::Observer for CancelAtFirstProgress {
        fn on_progress(&mut self, p: &floodsph_sph::Progress) -> std::ops::ControlFlow<()> {
            self.seen.push(p.simulated_s);
            std::ops::ControlFlow::Break(())
        }
    }
    let xs = [0.0, 0.4995, 0.5005, 1.0];
    let zs = [0.0, 0.0, 0.5, 0.5];
    let json = profile_json(&xs, &zs, 1.0, 0.01).replace(
        r#""particle_spacing_m": "#,
        r#""initial_settling_s": 200, "particle_spacing_m": "#,
    );
    let mut observer = CancelAtFirstProgress { seen: Vec::new() };
    let out = floodsph_sph::run(&prepared(&json), &pool(1), &mut observer).unwrap();
    assert_eq!(observer.seen, vec![0.0], "progress seen");
    assert_eq!(out.summary.status, "cancelled");
    assert_eq!(out.summary.simulated_s, 0.0);
    assert!(out.gauges.iter().all(|g| g.samples.len() == 1));
}

/// A 20 x 20 m flat basin of 1 m cells with NODATA where `outside(col, row from the south)`, a
/// lake at 1 m everywhere else: the fastest particle over 60 s.
fn lake_round_nodata(outside: impl Fn(usize, usize) -> bool) -> f64 {
    let n = 20usize;
    let z: Vec<&str> = (0..n * n)
        .map(|k| {
            if outside(k % n, n - 1 - k / n) {
                "null"
            } else {
                "0.0"
            }
        })
        .collect();
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 60,
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": 1, "ncols": {n}, "nrows": {n}, "z": [{}] }} }},
        "manning": 0.0,
        "initial_water": [ {{ "box": [0, 0, 20, 20], "level": 1.0 }} ],
        "numerics": {{ "particle_spacing_m": 0.5 }} }}"#,
        z.join(",")
    );
    let (vmax, _, sim) = watch(&json, 60.0, 12, 1.0);
    assert_eq!(sim.particles_outside(), 0);
    vmax
}

/// Where two walls meet at a reflex corner of the domain (a NODATA block's corner), a particle
/// in front of both walls sees both walls' mirror images over the block's corner. Counted
/// twice, they pushed the water off every corner: 0.22 m/s within 10 s round an island or in
/// an L-shaped basin (0.11 m/s once each image was seen only from its wall's side). Filled by
/// the nearer wall's images, the lake is at rest to round-off (measured 8.9e-13 and 3.8e-13
/// m/s).
#[test]
fn lake_at_rest_round_a_nodata_island_and_in_an_l_shaped_basin() {
    let island = lake_round_nodata(|col, row| (8..12).contains(&col) && (8..12).contains(&row));
    assert!(island < 1e-9, "round the island: {island} m/s");
    let ell = lake_round_nodata(|col, row| col < 10 && row < 10);
    assert!(ell < 1e-9, "in the L: {ell} m/s");
}
