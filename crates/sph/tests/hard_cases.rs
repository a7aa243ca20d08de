//! Hard cases (issue 5): each run is watched step by step (tests/common/invariants.rs).

mod common;
use common::invariants::Watched;
use floodsph_scenario::series_integral;

fn front(w: &Watched) -> f64 {
    w.sim
        .snapshot()
        .iter()
        .map(|p| p.x)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A hydrograph from 0 to its peak in one second onto a dry slope: the invariants every step
/// and the volume that entered is ∫Q dt to round-off.
#[test]
fn hydrograph_jumping_to_its_peak_in_one_second() {
    let json = r#"{"version":1,"dimensions":2,"duration_s":20,
        "terrain":{"plane":{"extent":[0,0,30,10],"z0":1.0,"slope_x":-0.01,"slope_y":0}},
        "manning":0.02,
        "boundaries":[{"type":"inflow","segment":[[0,3],[0,7]],"discharge":[[0,0],[1,4.0]]}],
        "numerics":{"particle_spacing_m":0.5}}"#;
    let mut w = Watched::new(json, 1);
    w.advance_to(20.0);
    let expected = series_integral(&[[0.0, 0.0], [1.0, 4.0]], 0.0, 20.0);
    let rel = (w.sim.inflow_m3() - expected).abs() / expected;
    println!(
        "hydrograph 0 -> 4 m³/s in 1 s: inflow {:.6} m³ (∫Q dt {expected:.6}, rel {rel:.1e}), front {:.1} m; {}",
        w.sim.inflow_m3(),
        front(&w),
        w.summary()
    );
    assert!(rel <= 1e-9, "inflow {} vs {expected}", w.sim.inflow_m3());
    // The rise is stepped through, not over: the first step is a fraction of the rise's
    // second, and no particle runs faster than a dam break of the inflow's depth could
    // (normal depth about 0.4 m, 2.6 m/s: 2.6 + 2 √(g 0.4) < 7 m/s; bound 10 m/s).
    assert!(w.stats.dt_first < 0.1, "first step {} s", w.stats.dt_first);
    assert!(w.stats.speed_max < 10.0, "max |v| {}", w.stats.speed_max);
}
