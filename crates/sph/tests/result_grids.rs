//! The arrival-time and maximum-velocity grids against Ritter's dam break on a dry bed.
//!
//! With c0 = √(g h0) and ξ = (x − x0)/t, Ritter's depth (2c0 − ξ)²/(9g) exceeds the wet depth
//! δ where ξ < 2c0 − 3√(g δ): the water arrives at x at t = (x − x0)/(2c0 − 3√(g δ)), and the
//! speed there, u = 2(ξ + c0)/3, is largest at that moment: 2(c0 − √(g δ)), the same at every x
//! downstream of the dam.

mod common;
use common::*;
use floodsph_sph::{run, NoObserver};

#[test]
fn arrival_time_and_max_velocity_follow_ritter() {
    let (h0, x0, wet, t_end) = (1.0f64, 100.0, 0.01f64, 8.0);
    let json = format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": {t_end},
        "terrain": {{ "plane": {{ "extent": [0, 200], "z0": 0 }} }}, "manning": 0,
        "initial_water": [ {{ "box": [0, {x0}], "depth": {h0} }} ],
        "output": {{ "interval_s": 1, "wet_depth_m": {wet}, "extent_cell_size_m": 1 }},
        "numerics": {{ "particle_spacing_m": 0.05 }} }}"#
    );
    let p = prepared(&json);
    let out = run(&p, &pool(2), &mut NoObserver).unwrap();
    let (arrival, speed, depth) = (&out.arrival_time, &out.max_velocity, &out.max_depth);
    assert_eq!((arrival.ncols, arrival.nrows), (200, 1));
    let c0 = (G * h0).sqrt();
    let front_speed = 2.0 * c0 - 3.0 * (G * wet).sqrt();
    let u_max = 2.0 * (c0 - (G * wet).sqrt());
    let centre = |c: usize| arrival.x0 + (c as f64 + 0.5) * arrival.cell_size;
    let (mut worst_arrival, mut worst_speed, mut checked) = (0.0f64, 0.0f64, 0);
    for c in 0..arrival.ncols {
        let x = centre(c);
        let (t, v, d) = (arrival.at(c, 0), speed.at(c, 0), depth.at(c, 0));
        if x < x0 - 2.0 {
            // In the initial water: wet from the start.
            assert_eq!(t, 0.0, "x = {x}");
            // (An overshoot of 1 % next to the dam as it opens: measured 1.0104 m at 97.5 m.)
            assert!(d >= 0.99 * h0 && d <= 1.02 * h0, "x = {x}: max depth {d}");
            continue;
        }
        let t_exact = (x - x0) / front_speed;
        if t_exact > t_end {
            // Never reached in theory; the SPH front lags, so it is dry too.
            assert!(t.is_nan() && v.is_nan(), "x = {x}: arrival {t}, speed {v}");
            assert!(d <= wet, "x = {x}: max depth {d}");
            continue;
        }
        // Judge downstream of the dam's smoothing and where the front has had time to form
        // (x - x0 >= 5 m), up to where Ritter's front arrives before the end.
        if x - x0 < 5.0 || t_exact > t_end - 0.5 {
            continue;
        }
        assert!(!t.is_nan(), "x = {x}: never wet");
        worst_arrival = worst_arrival.max((t - t_exact).abs() / t_exact);
        // The speed at the front's wet edge approaches Ritter's as the front develops: 11 %
        // low at 5.5 m from the dam, 5 % at 15 m, 3 % at 35 m (measured). Judged from 20 m.
        if x - x0 >= 20.0 {
            worst_speed = worst_speed.max((v - u_max).abs() / u_max);
        }
        checked += 1;
    }
    println!(
        "Ritter arrival: worst |t - t_exact| / t_exact = {worst_arrival:.3e}; max speed: worst \
         |v - u_max| / u_max = {worst_speed:.3e} over {checked} cells (u_max = {u_max:.3} m/s)"
    );
    assert!(checked >= 30, "{checked}");
    assert!(worst_arrival <= 0.05, "arrival {worst_arrival}");
    assert!(worst_speed <= 0.05, "speed {worst_speed}");
    // Arrival times increase downstream.
    let wet_cells: Vec<f64> = (0..arrival.ncols)
        .map(|c| arrival.at(c, 0))
        .filter(|t| !t.is_nan())
        .collect();
    assert!(wet_cells.windows(2).all(|w| w[0] <= w[1]));
}
