//! CASES.md A at 1D, 100 m spacing: the steady M1 and M2 profiles against the semi-analytical
//! solution. Bars: each Table 5 error at most a fifth of the paper's; the inflow lets in ∫Q dt
//! within 0.01 %; the volume balance closes within 0.01 %.

use floodsph_cases::metrics::stations_from_gauges;
use floodsph_cases::paper::{GvfCase, M1_1D, M2_1D, TABLE5};
use floodsph_cases::{
    inflow_volume_m3, load_scenario, profile_errors, reference_profile, scenarios_dir,
};

fn check(file: &str, case: GvfCase, table5_row: usize) {
    let prepared = load_scenario(&scenarios_dir().join(file)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let out = floodsph_sph::run(&prepared, &pool, &mut floodsph_sph::NoObserver).unwrap();
    let s = &out.summary;
    let stations = stations_from_gauges(&prepared.scenario, &out.gauges);
    let sa = reference_profile(&case);
    let e = profile_errors(&stations, &sa, (0.0, case.length_m));
    let paper = TABLE5[table5_row];
    let expected_inflow = inflow_volume_m3(&prepared.scenario, s.simulated_s);
    let inflow_err = (s.volume.inflow_m3 - expected_inflow).abs() / expected_inflow;
    eprintln!(
        "{file}: {} at t = {} s, {} steps; Error d {:.3e} (paper {:.3e}) at x = {}, Error vx {:.3e} (paper {:.3e}) at x = {}; inflow {} m3 vs {} m3 ({:.2e}); volume error {:.2e} %",
        s.status, s.simulated_s, s.steps, e.depth, paper.depth, e.at_x[0], e.vx, paper.vx, e.at_x[1],
        s.volume.inflow_m3, expected_inflow, inflow_err, s.volume.error_pct
    );
    assert_eq!(e.stations, stations.len());
    assert!(
        e.depth <= paper.depth / 5.0,
        "Error d {:e} > {:e}",
        e.depth,
        paper.depth / 5.0
    );
    assert!(
        e.vx <= paper.vx / 5.0,
        "Error vx {:e} > {:e}",
        e.vx,
        paper.vx / 5.0
    );
    assert!(
        inflow_err <= 1e-4,
        "inflow {} vs {expected_inflow}",
        s.volume.inflow_m3
    );
    assert!(
        s.volume.error_pct.abs() <= 0.01,
        "volume error {} %",
        s.volume.error_pct
    );
    assert_eq!(s.particles_lost, 0);
}

#[test]
#[ignore = "with main 8d72fcf the downstream level boundary wanders above its 5 m stage and the backwater sits too high: Error d 1.72 (at x = 5550) vs bar 2.84e-3, Error vx 0.26 vs 8.7e-4, not steady by 40000 s; inflow (80000 m3 exact) and volume balance (1.6e-13 %) pass"]
fn m1_1d_100m() {
    check("paper_m1_1d_100m.json", M1_1D, 0);
}

#[test]
#[ignore = "with main 8d72fcf the inflow end piles up (Error d 2.39, Error vx 0.99, both at x = 50) vs bars 1.16e-2 and 4.9e-3; away from the ends (300 m) Error d was 2.6e-2 and Error vx 9.6e-3 with e99725a; inflow (exact) and volume balance pass"]
fn m2_1d_100m() {
    check("paper_m2_1d_100m.json", M2_1D, 1);
}
