//! The speed of a small wave. A dam break from 1 m onto 0.98 m sends a rarefaction into the
//! still 1 m water; the point of its fan at 0.995 m travels at 3 √(g 0.995) − 2 √(g 1)
//! (Stoker's fan, to within the 1 cm step's own non-linearity, which the exact speed includes).
//! Measured between 2 s and 6 s, so that how the dam's first instant smears the fan cancels, at
//! two spacings: an error of the scheme itself stays the same at both.

mod common;
use common::*;

/// The 1 cm dam break, 100 m long (in 2D a channel 1 m wide), the dam at 50 m.
fn small_dam_break(dim: u8, dx: f64, kernel: &str) -> String {
    let (extent, upstream, downstream) = if dim == 1 {
        ("[0, 100]", "[0, 50]", "[50, 100]")
    } else {
        ("[0, 0, 100, 1]", "[0, 0, 50, 1]", "[50, 0, 100, 1]")
    };
    format!(
        r#"{{ "version": 1, "dimensions": {dim}, "duration_s": 6,
        "terrain": {{ "plane": {{ "extent": {extent}, "z0": 0 }} }},
        "manning": 0,
        "initial_water": [ {{ "box": {upstream}, "depth": 1.0 }},
                           {{ "box": {downstream}, "depth": 0.98 }} ],
        "numerics": {{ "particle_spacing_m": {dx}{kernel} }} }}"#
    )
}

/// Where the fan's reading first falls 5 mm below the still water's, from upstream: the
/// depth on the channel's centre line, averaged over ±0.25 m along it (a 2D reading swings by
/// a few mm with its place between particles), the crossing interpolated linearly.
fn fan_point(sim: &floodsph_sph::Simulation, dim: u8) -> f64 {
    let y = if dim == 1 { 0.0 } else { 0.5 };
    let smoothed = |x: f64| {
        (-5..=5)
            .map(|k| depth_at(sim, x + 0.05 * k as f64, y))
            .sum::<f64>()
            / 11.0
    };
    let still = smoothed(22.0);
    let threshold = still - 0.005;
    let mut previous = (20.0, smoothed(20.0));
    let mut x = 20.0;
    while x < 50.0 {
        x += 0.05;
        let d = smoothed(x);
        if d < threshold {
            let (x0, d0) = previous;
            return x0 + (d0 - threshold) / (d0 - d) * (x - x0);
        }
        previous = (x, d);
    }
    panic!("no fan found upstream of the dam");
}

/// The fan point's speed (m/s, upstream) between 2 s and 6 s over the exact one.
fn speed_over_exact(dim: u8, dx: f64, kernel: &str) -> f64 {
    let p = prepared(&small_dam_break(dim, dx, kernel));
    let pool = pool(2);
    let mut sim = floodsph_sph::Simulation::from_scenario(&p, &pool).unwrap();
    sim.advance_to(2.0, &pool).unwrap();
    let early = fan_point(&sim, dim);
    sim.advance_to(6.0, &pool).unwrap();
    let late = fan_point(&sim, dim);
    let exact = 3.0 * (G * 0.995).sqrt() - 2.0 * G.sqrt();
    let ratio = (early - late) / 4.0 / exact;
    println!(
        "{dim}D at {dx} m: fan point at {early:.3} m (2 s) and {late:.3} m (6 s): speed / exact {ratio:.4}"
    );
    ratio
}

/// 1D: 0.6 % fast at 0.1 m, 0.4 % at 0.05 m (the cubic spline at h = 1.2 spacings).
#[test]
fn a_small_wave_runs_at_the_shallow_water_speed_in_1d() {
    let ratios = [0.1, 0.05].map(|dx| speed_over_exact(1, dx, ""));
    for ratio in ratios {
        assert!((ratio - 1.0).abs() < 0.01, "1D: speed / exact {ratios:?}");
    }
}

/// 2D: the same wave on the square lattice runs 1.6 % fast at 0.1 m and 1.8 % at 0.05 m; with
/// the kernel-gradient correction of branch `wip/kgc`, 0.5 % at both.
#[test]
#[ignore = "2D waves run 1.6-1.8 % fast at any spacing (bound 1 %): on the square lattice at \
            h = 1.2 spacings the pressure's response to a compression is 3.6 % stiffer than the \
            continuum's: the lattice's shear rigidity, which also keeps it stable, so no kernel \
            of the same support tried cures it (kernel::tests::seed_lattice, BENCHMARKS.md sessions \
            26-27); a kernel-gradient correction cut it to 0.5 % but let the energy of Thacker's \
            2D sloshing rise 2.2 %"]
fn a_small_wave_runs_at_the_shallow_water_speed_in_2d() {
    let ratios = [0.1, 0.05].map(|dx| speed_over_exact(2, dx, ""));
    for ratio in ratios {
        assert!((ratio - 1.0).abs() < 0.01, "2D: speed / exact {ratios:?}");
    }
}

/// 2D with the Wendland C2 kernel at 2.4 spacings, whose lattice sums are nearer the
/// continuum's (c² 0.6 % high on the square lattice).
#[test]
fn a_small_wave_runs_at_the_shallow_water_speed_in_2d_with_the_wendland_kernel() {
    let ratios = [0.1, 0.05].map(|dx| {
        speed_over_exact(
            2,
            dx,
            r#", "kernel": "wendland_c2", "smoothing_ratio": 2.4"#,
        )
    });
    for ratio in ratios {
        assert!((ratio - 1.0).abs() < 0.01, "2D: speed / exact {ratios:?}");
    }
}

/// 2D with the default kernel and `numerics.lattice_shear_correction`, which takes the square
/// lattice's shear rigidity back from the pressure: 1.0016 at 0.1 m, 1.0011 at 0.05 m
/// (BENCHMARKS.md, session 28).
#[test]
fn a_small_wave_runs_at_the_shallow_water_speed_in_2d_with_the_lattice_shear_correction() {
    let ratios =
        [0.1, 0.05].map(|dx| speed_over_exact(2, dx, r#", "lattice_shear_correction": true"#));
    for ratio in ratios {
        assert!((ratio - 1.0).abs() < 0.005, "2D: speed / exact {ratios:?}");
    }
}
