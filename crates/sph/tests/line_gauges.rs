//! Line gauges: the time integral of the discharge through a cross-section equals the volume
//! that moved to the downstream side (from the particles), the sign follows the segment's
//! direction, and a lake at rest gives no discharge and its level.

mod common;
use common::*;
use floodsph_scenario::Gauge;
use floodsph_sph::{Simulation, WATER_DENSITY};

fn line(name: &str, a: [f64; 2], b: [f64; 2]) -> Gauge {
    Gauge {
        name: name.into(),
        x: None,
        y: None,
        segment: Some([a, b]),
    }
}

/// The 2D cubic spline kernel at r for h = 1 (σ = 10 / (7π)).
fn kernel_2d(r: f64) -> f64 {
    let sigma = 10.0 / (7.0 * std::f64::consts::PI);
    if r <= 1.0 {
        sigma * (1.0 - 1.5 * r * r + 0.75 * r * r * r)
    } else if r <= 2.0 {
        sigma * 0.25 * (2.0 - r).powi(3)
    } else {
        0.0
    }
}

/// C(u): the fraction of a particle's kernel (h = 1) on the far side of a straight line at
/// signed distance u from the particle's centre... that is, beyond the line x = -u seen from the
/// particle: C(u) = ∫_{-∞}^{u} F(s) ds with F(s) = ∫ W(√(s² + t²)) dt, the kernel's marginal.
/// Tabulated by the midpoint rule (fine enough that its error is far below the test's bound).
struct KernelFraction {
    table: Vec<f64>,
    du: f64,
}

impl KernelFraction {
    fn new() -> Self {
        let n = 4000;
        let du = 4.0 / n as f64;
        let marginal = |s: f64| {
            let m = 2000;
            let dt = 4.0 / m as f64;
            (0..m)
                .map(|k| {
                    let t = -2.0 + (k as f64 + 0.5) * dt;
                    kernel_2d((s * s + t * t).sqrt()) * dt
                })
                .sum::<f64>()
        };
        let mut table = vec![0.0; n + 1];
        for k in 0..n {
            let s = -2.0 + (k as f64 + 0.5) * du;
            table[k + 1] = table[k] + marginal(s) * du;
        }
        let total = table[n];
        assert!((total - 1.0).abs() < 1e-5, "kernel integral {total}");
        KernelFraction { table, du }
    }
    fn at(&self, u: f64) -> f64 {
        if u <= -2.0 {
            return 0.0;
        }
        if u >= 2.0 {
            return 1.0;
        }
        let f = (u + 2.0) / self.du;
        let k = (f.floor() as usize).min(self.table.len() - 2);
        let w = f - k as f64;
        self.table[k] * (1.0 - w) + self.table[k + 1] * w
    }
}

/// Volume east of x = x_line, each particle counted by the fraction of its kernel east of the
/// line (the same smoothing the gauge's discharge sees), and by a sharp cut at its centre.
fn volume_east_of(sim: &Simulation, x_line: f64, c: &KernelFraction) -> (f64, f64) {
    let (mut smooth, mut sharp) = (0.0, 0.0);
    for p in sim.snapshot() {
        let v = p.mass / WATER_DENSITY;
        smooth += v * c.at((p.x - x_line) / p.smoothing_length);
        if p.x > x_line {
            sharp += v;
        }
    }
    (smooth, sharp)
}

fn channel(h_up: f64, h_down: f64, dam_x: f64, dx: f64) -> String {
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
        "terrain": {{ "plane": {{ "extent": [0, 0, 20, 2], "z0": 0 }} }},
        "manning": 0,
        "initial_water": [ {{ "box": [0, 0, {dam_x}, 2], "depth": {h_up} }},
                           {{ "box": [{dam_x}, 0, 20, 2], "depth": {h_down} }} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#
    )
}

/// A dam break in a closed 20 x 2 m channel (1 m of water upstream of x = 8, 0.25 m
/// downstream), a line gauge across the channel at x = 11 in both directions. The bore passes
/// it at about 1 s; the run stops at 2.4 s, before the wave reflected from the far wall (x = 20)
/// comes back.
#[test]
fn discharge_integral_equals_the_volume_moved_downstream() {
    let (x_line, dt_out, t_end): (f64, f64, f64) = (11.0, 0.005, 2.4);
    let p = prepared(&channel(1.0, 0.25, 8.0, 0.1));
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    let gauges = [
        // Pointing south: the left is east, so water flowing east counts positive.
        line("south", [x_line, 2.0], [x_line, 0.0]),
        line("north", [x_line, 0.0], [x_line, 2.0]),
    ];
    let wet = 0.01;
    let c = KernelFraction::new();
    let (start_smooth, start_sharp) = volume_east_of(&sim, x_line, &c);
    let first = pool.install(|| sim.sample_gauges(&gauges, wet));
    // At rest, 0.25 m deep at the line.
    let level0 = first[0].level.unwrap();
    assert!((level0 - 0.25).abs() <= 0.0025, "level {level0}");
    assert_eq!(first[0].depth, first[0].level);
    assert!(first[0].discharge.unwrap().abs() <= 1e-12);

    // Stoker's plateau behind the bore, at the line at 1.5 s.
    let plateau_t = 1.5;
    let (h_m, u_m) = stoker(x_line, plateau_t, 8.0, 1.0, 0.25);
    let q_exact = 2.0 * h_m * u_m;
    let plateau_k = (plateau_t / dt_out).round() as usize;
    let (mut plateau, mut probed) = ((0.0, 0.0), (0.0, 0.0));
    let mut q_prev = first[0].discharge.unwrap();
    let (mut integral, mut q_max) = (0.0, 0.0f64);
    let steps = (t_end / dt_out).round() as usize;
    for k in 1..=steps {
        sim.advance_to(k as f64 * dt_out, &pool).unwrap();
        let s = pool.install(|| sim.sample_gauges(&gauges, wet));
        let (q, q_north) = (s[0].discharge.unwrap(), s[1].discharge.unwrap());
        assert!(
            (q + q_north).abs() <= 1e-9 * q.abs().max(1e-6),
            "t = {}: reversed segment {q_north} vs {q}",
            sim.time_s()
        );
        // Still water, then a ripple just ahead of the bore (-2.2e-3 m³/s at 0.9 s), then the
        // flow east behind it.
        assert!(
            q >= -0.01 * q_exact,
            "t = {}: water flowed back west ({q})",
            sim.time_s()
        );
        if k == plateau_k {
            plateau = (q, s[0].level.unwrap());
            // The same from point probes along the line (Shepard velocity times depth).
            let n = 200;
            let (mut q_probe, mut d_probe) = (0.0, 0.0);
            for i in 0..n {
                let y = 2.0 * (i as f64 + 0.5) / n as f64;
                let (d, vx, _) = sim.probe(x_line, y).unwrap();
                q_probe += d * vx * 2.0 / n as f64;
                d_probe += d / n as f64;
            }
            probed = (q_probe, d_probe);
        }
        integral += 0.5 * (q + q_prev) * dt_out;
        q_prev = q;
        q_max = q_max.max(q);
    }
    let (end_smooth, end_sharp) = volume_east_of(&sim, x_line, &c);
    let moved = end_smooth - start_smooth;
    let error = (integral - moved).abs() / moved;
    println!(
        "line gauge: ∫Q dt = {integral:.5} m³, volume moved east (kernel-weighted) = {moved:.5} m³ \
         (sharp cut: {:.5}), relative difference {error:.3e}; peak Q {q_max:.4} m³/s",
        end_sharp - start_sharp
    );
    // The bore carried a fair share of the upstream water past the line.
    assert!(moved > 2.0, "moved {moved}");
    // Measured 1.8e-6 (2 threads); the bound leaves room for other step sequences.
    assert!(error <= 1e-4, "relative difference {error}");
    // On the plateau the line sees Stoker's discharge and level (the bore's ripple aside).
    let (q, level) = plateau;
    println!(
        "at {plateau_t} s: Q = {q:.4} m³/s (Stoker {q_exact:.4}), level {level:.4} m (Stoker {h_m:.4})"
    );
    println!(
        "  from 200 point probes: Q = {:.4}, level {:.4}",
        probed.0, probed.1
    );
    // The gauge agrees with point probes along the line (measured: to 4 digits) ...
    assert!(
        (q - probed.0).abs() <= 5e-3 * q,
        "gauge {q} vs probes {}",
        probed.0
    );
    assert!(
        (level - probed.1).abs() <= 5e-3 * level,
        "{level} vs {}",
        probed.1
    );
    // ... and the solver's plateau at 0.1 m spacing is near Stoker's: measured 3.7 % low in
    // discharge, 2.9 % in depth (the solver's accuracy at this resolution, not the gauge's).
    assert!(
        (q - q_exact).abs() <= 0.05 * q_exact,
        "plateau discharge {q}"
    );
    assert!((level - h_m).abs() <= 0.05 * h_m, "plateau level {level}");
}

/// A lake at rest over a smooth bump on a 2 x 1 m grid DEM, surface at 1 m: the lines across
/// and along it see no discharge and the lake's level.
#[test]
fn lake_at_rest_gives_no_discharge_and_its_level() {
    let (cs, ncols, nrows) = (0.02, 100, 50);
    let mut z = Vec::new();
    for row in (0..nrows).rev() {
        for col in 0..ncols {
            let (x, y) = ((col as f64 + 0.5) * cs, (row as f64 + 0.5) * cs);
            z.push(0.3 * (-4.0 * (x - 1.0f64).powi(2) - 8.0 * (y - 0.5f64).powi(2)).exp());
        }
    }
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": {cs}, "ncols": {ncols}, "nrows": {nrows}, "z": {z:?} }} }},
        "manning": 0,
        "initial_water": [ {{ "box": [0, 0, 2, 1], "level": 1.0 }} ],
        "numerics": {{ "particle_spacing_m": 0.02 }} }}"#
    );
    let p = prepared(&json);
    let pool = pool(2);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    let gauges = [
        line("across the bump", [1.0, 0.0], [1.0, 1.0]),
        line("along", [0.0, 0.5], [2.0, 0.5]),
        line("oblique", [0.2, 0.1], [1.7, 0.9]),
    ];
    let (mut q_max, mut level_err) = (0.0f64, 0.0f64);
    for k in 0..=8 {
        sim.advance_to(0.25 * k as f64, &pool).unwrap();
        for s in pool.install(|| sim.sample_gauges(&gauges, 0.01)) {
            q_max = q_max.max(s.discharge.unwrap().abs());
            level_err = level_err.max((s.level.unwrap() - 1.0).abs());
            assert!(s.depth.unwrap() > 0.69 && s.depth.unwrap() < 1.0);
        }
    }
    println!("lake at rest: max |Q| = {q_max:.3e} m³/s, max |mean level - 1| = {level_err:.3e} m");
    // |v| <= 1e-3 m/s over a 1 m deep section at most 2.1 m long: 2.1e-3 m³/s.
    assert!(q_max <= 2.1e-3, "discharge {q_max}");
    assert!(level_err <= 2e-3, "level {level_err}");
}
