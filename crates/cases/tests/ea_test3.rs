//! EA test 3 as a user gives it (the discharge hydrograph only, 2 m spacing): the inflow lets in
//! the hydrograph's 1,310 m³, nothing is lost, and the flow's momentum carries water over the
//! crest into trough 2 (trough 1 holds 1,308 m³ below the crest: without momentum trough 2 would
//! stay all but dry).

use floodsph_cases::ea::{series_volume, TEST3_CREST_M, TEST3_INFLOW, TEST3_TROUGH_BED_M};
use floodsph_cases::{inflow_volume_m3, load_scenario, scenarios_dir};

#[test]
fn ea3_hydrograph_only_fills_both_troughs_and_conserves_volume() {
    let prepared = load_scenario(&scenarios_dir().join("ea3_hydrograph.json")).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let out = floodsph_sph::run(&prepared, &pool, &mut floodsph_sph::NoObserver).unwrap();
    let s = &out.summary;
    let expected = inflow_volume_m3(&prepared.scenario, s.simulated_s);
    assert!((expected - series_volume(&TEST3_INFLOW)).abs() < 1e-9);
    let level_at_end = |name: &str| {
        out.gauges
            .iter()
            .find(|g| g.name == name)
            .and_then(|g| g.samples.last())
            .and_then(|x| x.level)
    };
    let (p1, p2) = (level_at_end("P1"), level_at_end("P2"));
    eprintln!(
        "inflow {} m3 (hydrograph {expected} m3), final {} m3, volume error {:e} %, lost {}; at 900 s P1 {p1:?}, P2 {p2:?}",
        s.volume.inflow_m3, s.volume.final_m3, s.volume.error_pct, s.particles_lost
    );
    assert!((s.volume.inflow_m3 - expected).abs() <= 1e-4 * expected);
    assert!((s.volume.final_m3 - expected).abs() <= 1e-4 * expected);
    assert!(s.volume.error_pct.abs() <= 0.01);
    assert_eq!(s.particles_lost, 0);
    // Trough 2 holds water at the end: at least 5 cm at its centre.
    let p2 = p2.expect("trough 2 is wet at 900 s");
    assert!(p2 - TEST3_TROUGH_BED_M >= 0.05, "P2 level {p2}");
    // Trough 1 stands below the crest (it gave water to trough 2; it cannot hold more than the
    // crest level at rest).
    let p1 = p1.expect("trough 1 is wet at 900 s");
    assert!(p1 < TEST3_CREST_M, "P1 level {p1}");
}
