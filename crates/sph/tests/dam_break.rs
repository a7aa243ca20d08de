//! Dam breaks against their analytical solutions (Ritter: dry bed; Stoker: wet bed), 1D and 2D.

mod common;
use common::*;

fn dam_break_1d(h_l: f64, h_r: f64, dx: f64, length: f64, stabilization: &str) -> String {
    let x0 = length / 2.0;
    let downstream = if h_r > 0.0 {
        format!(r#", {{ "box": [{x0}, {length}], "depth": {h_r} }}"#)
    } else {
        String::new()
    };
    format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": 1,
        "terrain": {{ "plane": {{ "extent": [0, {length}], "z0": 0 }} }},
        "manning": 0,
        "initial_water": [ {{ "box": [0, {x0}], "depth": {h_l} }}{downstream} ],
        "numerics": {{ "particle_spacing_m": {dx}, "stabilization": "{stabilization}" }} }}"#
    )
}

#[test]
fn ritter_dry_bed_1d() {
    let (h0, dx, length, t) = (1.0, 0.1, 400.0, 20.0);
    let sim = simulate(
        &dam_break_1d(h0, 0.0, dx, length, "lax_friedrichs_muscl"),
        t,
        2,
    );
    let x0 = length / 2.0;
    let c0 = (G * h0).sqrt();
    let (a, b) = (x0 - c0 * t, x0 + 2.0 * c0 * t);
    let err = l1(
        a,
        b,
        4000,
        |x| depth_at(&sim, x, 0.0),
        |x| ritter_depth(x, t, x0, h0),
    ) / h0;
    let front = sim.snapshot().iter().map(|p| p.x).fold(0.0, f64::max);
    println!("Ritter 1D: L1/h0 = {err:.4e}, front at {front:.2} (exact {b:.2})");
    assert!(err <= 0.01, "L1 error {err}");
}

fn stoker_1d(ratio: f64) -> (f64, f64, f64) {
    let (h_l, dx, length, t) = (1.0, 0.1, 200.0, 10.0);
    let h_r = ratio * h_l;
    let sim = simulate(
        &dam_break_1d(h_l, h_r, dx, length, "lax_friedrichs_muscl"),
        t,
        2,
    );
    let x0 = length / 2.0;
    let (a, b) = (
        x0 - (G * h_l).sqrt() * t,
        stoker_bore(t, x0, h_l, h_r) + 0.1 * length / 2.0,
    );
    let err = l1(
        a,
        b,
        4000,
        |x| depth_at(&sim, x, 0.0),
        |x| stoker(x, t, x0, h_l, h_r).0,
    ) / h_l;
    // The bore: where the depth crosses the middle of the jump, scanning from downstream.
    let exact = stoker_bore(t, x0, h_l, h_r);
    let hm = stoker(exact - 1e-6, t, x0, h_l, h_r).0;
    let mid = 0.5 * (hm + h_r);
    let mut x = length - 1.0;
    while depth_at(&sim, x, 0.0) < mid && x > x0 {
        x -= 0.01;
    }
    println!("Stoker 1D ratio {ratio}: L1/h_l = {err:.4e}, bore at {x:.3} (exact {exact:.3}, {:.2} spacings)", (x - exact).abs() / dx);
    (err, x, exact)
}

#[test]
fn stoker_wet_bed_1d_ratio_0_1() {
    let (err, bore, exact) = stoker_1d(0.1);
    assert!(err <= 0.01, "L1 error {err}");
    assert!(
        (bore - exact).abs() <= 2.0 * 0.1,
        "bore at {bore}, exact {exact}"
    );
}

#[test]
fn stoker_wet_bed_1d_ratio_0_5() {
    let (err, bore, exact) = stoker_1d(0.5);
    assert!(err <= 0.01, "L1 error {err}");
    assert!(
        (bore - exact).abs() <= 2.0 * 0.1,
        "bore at {bore}, exact {exact}"
    );
}

/// The artificial-viscosity alternative on the same wet dam break. (Reached 1.95e-3. Before the
/// time step took the viscosity's own bound the bore's head ran away at 0.15 s and the step
/// collapsed: see `Simulation::stable_dt`.)
#[test]
fn stoker_wet_bed_1d_artificial_viscosity() {
    let (h_l, h_r, dx, length, t) = (1.0, 0.5, 0.1, 200.0, 10.0);
    let sim = simulate(
        &dam_break_1d(h_l, h_r, dx, length, "artificial_viscosity"),
        t,
        2,
    );
    let x0 = length / 2.0;
    let (a, b) = (
        x0 - (G * h_l).sqrt() * t,
        stoker_bore(t, x0, h_l, h_r) + 10.0,
    );
    let err = l1(
        a,
        b,
        4000,
        |x| depth_at(&sim, x, 0.0),
        |x| stoker(x, t, x0, h_l, h_r).0,
    ) / h_l;
    println!("Stoker 1D ratio 0.5, artificial viscosity: L1/h_l = {err:.4e}");
    assert!(err <= 0.01, "L1 error {err}");
}
