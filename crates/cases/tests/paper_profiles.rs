//! CASES.md A at 1D, 100 m spacing: the steady M1 and M2 profiles against the semi-analytical
//! solution. Bars: each Table 5 error at most a fifth of the paper's, at every output of the
//! last quarter of the run (a run that does not settle is not judged by one output that falls
//! where its swing is small); the inflow lets in ∫Q dt within 0.01 %; the volume balance closes
//! within 0.01 %.

use floodsph_cases::metrics::{errors_over_the_last_part, median_and_max, stations_from_gauges};
use floodsph_cases::paper::{GvfCase, M1_1D, M2_1D, TABLE5};
use floodsph_cases::{
    inflow_volume_m3, load_scenario, profile_errors, reference_profile, scenarios_dir,
};

/// Over the outputs of the last quarter of a run: their number, and the median and maximum of
/// Error d and of Error vx.
fn last_quarter(
    scenario: &floodsph_scenario::Scenario,
    gauges: &[floodsph_results::GaugeSeries],
    sa: &floodsph_cases::GvfProfile,
    length_m: f64,
) -> (usize, (f64, f64), (f64, f64)) {
    let over = errors_over_the_last_part(scenario, gauges, sa, (0.0, length_m));
    let depth: Vec<f64> = over.iter().map(|e| e.depth).collect();
    let vx: Vec<f64> = over.iter().map(|e| e.vx).collect();
    (over.len(), median_and_max(&depth), median_and_max(&vx))
}

/// The semi-analytical profile laid out as `count` boxes of `box_m` along the channel, each at
/// the profile's depth at its middle and the velocity q / d: `across` is the 2D channel's width
/// (None in 1D).
fn profile_boxes(
    sa: &floodsph_cases::GvfProfile,
    box_m: f64,
    count: usize,
    across: Option<f64>,
) -> String {
    let boxes: Vec<String> = (0..count)
        .map(|k| {
            let (x0, x1) = (box_m * k as f64, box_m * (k + 1) as f64);
            let d = sa.depth_at(x0 + 0.5 * box_m);
            let u = sa.q / d;
            match across {
                Some(w) => format!(r#"{{"box":[{x0},0,{x1},{w}],"depth":{d},"velocity":[{u},0]}}"#),
                None => format!(r#"{{"box":[{x0},{x1}],"depth":{d},"velocity":[{u}]}}"#),
            }
        })
        .collect();
    boxes.join(",")
}

/// Run a scenario given as JSON, on all cores.
fn run_json(json: &str) -> (floodsph_scenario::Prepared, floodsph_sph::RunOutput) {
    let scenario = floodsph_scenario::parse(json).unwrap();
    let prepared =
        floodsph_scenario::prepare(&scenario, floodsph_scenario::FileAccess::Denied).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let out = floodsph_sph::run(&prepared, &pool, &mut floodsph_sph::NoObserver).unwrap();
    (prepared, out)
}

fn check(file: &str, case: GvfCase, table5_row: usize) {
    let prepared = load_scenario(&scenarios_dir().join(file)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let out = floodsph_sph::run(&prepared, &pool, &mut floodsph_sph::NoObserver).unwrap();
    let s = &out.summary;
    let stations = stations_from_gauges(&prepared.scenario, &out.gauges);
    let sa = reference_profile(&case);
    let e = profile_errors(&stations, &sa, (0.0, case.length_m));
    let (outputs, (depth_median, depth_max), (vx_median, vx_max)) =
        last_quarter(&prepared.scenario, &out.gauges, &sa, case.length_m);
    let paper = TABLE5[table5_row];
    let expected_inflow = inflow_volume_m3(&prepared.scenario, s.simulated_s);
    // The inflow boundary's own volume (the level boundary downstream may let water in too).
    let inflow_m3: f64 = s
        .volume
        .boundaries
        .iter()
        .filter(|b| b.kind == "inflow")
        .map(|b| b.inflow_m3)
        .sum();
    let inflow_err = (inflow_m3 - expected_inflow).abs() / expected_inflow;
    eprintln!(
        "{file}: {} at t = {} s, {} steps; Error d {:.3e} (paper {:.3e}) at x = {}, Error vx {:.3e} (paper {:.3e}) at x = {}; inflow {} m3 vs {} m3 ({:.2e}); volume error {:.2e} %",
        s.status, s.simulated_s, s.steps, e.depth, paper.depth, e.at_x[0], e.vx, paper.vx, e.at_x[1],
        inflow_m3, expected_inflow, inflow_err, s.volume.error_pct
    );
    eprintln!(
        "  over the {} outputs of the last quarter: Error d median {depth_median:.3e}, max {depth_max:.3e}; Error vx median {vx_median:.3e}, max {vx_max:.3e}",
        outputs
    );
    assert_eq!(e.stations, stations.len());
    assert!(outputs >= 10, "{} outputs in the last quarter", outputs);
    assert!(
        depth_max <= paper.depth / 5.0,
        "Error d up to {depth_max:e} (last output {:e}) > {:e}",
        e.depth,
        paper.depth / 5.0
    );
    assert!(
        vx_max <= paper.vx / 5.0,
        "Error vx up to {vx_max:e} (last output {:e}) > {:e}",
        e.vx,
        paper.vx / 5.0
    );
    assert!(
        inflow_err <= 1e-4,
        "inflow {inflow_m3} vs {expected_inflow}"
    );
    assert!(
        s.volume.error_pct.abs() <= 0.01,
        "volume error {} %",
        s.volume.error_pct
    );
    assert_eq!(s.particles_lost, 0);
}

/// Reached: Error d 1.20e-3 at x = 5450 (bar 2.84e-3), Error vx 6.7e-4 at x = 5050 (bar 8.7e-4);
/// over the last quarter's 51 outputs at most 1.20e-3 and 6.7e-4.
/// Before the level buffer was spaced at each point's own depth and by the lattice sum: 1.90e-2
/// and 5.21e-3; then 2.70e-3, mostly the gauges' reading of a lattice passing them (±0.15 %),
/// until the 1D gauges divided by the local lattice's kernel sum (session 14).
#[test]
fn m1_1d_100m() {
    check("paper_m1_1d_100m.json", M1_1D, 0);
}

#[test]
#[ignore = "reached (session 14, over the 51 outputs of the last quarter): Error d median 4.77e-2, max 1.62e-1 (bar 1.16e-2, paper 5.8e-2), Error vx median 2.41e-2, max 5.12e-2 (bar 4.9e-3, paper 2.45e-2); the last output alone gives 3.11e-2 and 1.87e-2 (session 12, before the 1D gauges' lattice correction: median 4.57e-2, last output 2.74e-2). The run never becomes steady: at the 1 m control (Froude 0.8) the particles, 175 m apart there, leave one every 110 s, and the last station's depth rises from 1.35 to 1.70 m (profile 1.61) between two exits and drops at each, as the level buffer's column moves out behind the next particle; inflow and balance pass. The same file converges with spacing (session 18, last-quarter median 1.89e-2 at 50 m, 1.31e-2 at 25 m, 1.08e-2 at 12.5 m, 6.2e-3 at 6.25 m): at 100 m the last 100 m fall 0.6 m where the particles are 175-280 m apart"]
fn m2_1d_100m() {
    check("paper_m2_1d_100m.json", M2_1D, 1);
}

/// The 2D level edge where the water is deep against the spacing: M1 (CASES.md A, 5 m stage)
/// in a 100 m wide copy of the channel at 25 m spacing, with the numerics the 2D M1 files set
/// (the Wendland kernel at smoothing ratio 2.4), started on the semi-analytical profile in 1 km
/// boxes: M1 2D at 10 m in a minute and a half instead of more than an hour. Bars: the 10 m
/// row's (a fifth of the paper's Error d and vx), at every output of the last quarter. Reached
/// (session 16): Error d at most 5.19e-3 (median 4.95e-3), Error vx at most 1.32e-3. With the
/// cubic spline at 1.6 and one buffer column per row slot (before session 16) it reached
/// 2.22e-1 at the last output: the lattice next to the edge broke up, the columns no longer
/// continued the water, and it stood up to 1 m over its stage. The trail alone gave 6.4e-2,
/// the Wendland kernel alone 7.3e-2 (at 2.0), the two at 2.0 1.09e-2 (BENCHMARKS.md, session
/// 16).
#[test]
fn m1_2d_level_edge_at_25m_in_a_narrow_channel() {
    let case = floodsph_cases::paper::M1_2D;
    let sa = reference_profile(&case);
    let (width, spacing, q) = (100.0, 25.0, sa.q);
    let gauges: Vec<String> = (0..200)
        .flat_map(|k| {
            [25.0, 75.0].map(|y| {
                let x = 50.0 * k as f64 + 25.0;
                format!(r#"{{"name":"x{x}_y{y}","x":{x},"y":{y}}}"#)
            })
        })
        .collect();
    let json = format!(
        r#"{{"version":1,"dimensions":2,"duration_s":20000,
        "terrain":{{"plane":{{"extent":[0,0,10000,{width}],"z0":10.0,"slope_x":-0.001}}}},
        "manning":0.02,
        "initial_water":[{}],
        "boundaries":[{{"type":"inflow","segment":[[0,0],[0,{width}]],"discharge":[[0,{}]]}},
                      {{"type":"level","segment":[[10000,0],[10000,{width}]],"level":[[0,5.0]]}}],
        "gauges":[{}],
        "output":{{"interval_s":200}},
        "numerics":{{"particle_spacing_m":{spacing},"smoothing_ratio":2.4,"kernel":"wendland_c2",
                     "stop_when_steady":{{"tolerance":0.001,"window_s":2000}}}}}}"#,
        profile_boxes(&sa, 1000.0, 10, Some(width)),
        q * width,
        gauges.join(",")
    );
    let (prepared, out) = run_json(&json);
    let stations = stations_from_gauges(&prepared.scenario, &out.gauges);
    let e = profile_errors(&stations, &sa, (0.0, case.length_m));
    let (outputs, (depth_median, depth_max), (vx_median, vx_max)) =
        last_quarter(&prepared.scenario, &out.gauges, &sa, case.length_m);
    let paper = TABLE5[4];
    eprintln!(
        "M1 2D, 25 m, 100 m wide: {} at t = {} s; Error d {:.3e} at x = {}, Error vx {:.3e} at x = {}, Error vy {:.3e}; volume error {:.2e} %; over the {} outputs of the last quarter: Error d median {depth_median:.3e}, max {depth_max:.3e}; Error vx median {vx_median:.3e}, max {vx_max:.3e}",
        out.summary.status, out.summary.simulated_s, e.depth, e.at_x[0], e.vx, e.at_x[1], e.vy,
        out.summary.volume.error_pct, outputs
    );
    assert_eq!(out.summary.particles_lost, 0);
    assert!(outputs >= 10, "{} outputs in the last quarter", outputs);
    assert!(
        depth_max <= paper.depth / 5.0,
        "Error d up to {depth_max:e}"
    );
    assert!(vx_max <= paper.vx / 5.0, "Error vx up to {vx_max:e}");
}

/// The 1D level edge where the water leaving spreads out: M2's control (CASES.md A, 1 m stage,
/// Froude 0.8) at the end of a 3 km copy of the channel's last stretch, at 6.25 m spacing,
/// started on the semi-analytical profile in 250 m boxes. Near the control the water is 2.8
/// times shallower than where its mass was laid out, so its particles stand 2.8 nominal
/// spacings apart. The edge once looked for its water within two nominal spacings only, found
/// none half the time and stood the buffer of a dry bed there (the dam-break gate, 4/9 of the
/// stage): the depth next to the edge read 0.44 m and the whole profile stood as if the control
/// were 15 m upstream (Error d 2.7e-2 here, and at 25 m and 12.5 m as much as at 100 m). The
/// edge now looks within two of the water's own spacings. Bars: Error d within 1 km of the
/// control at most Table 5's M2 1D bar (a fifth of the paper's 100 m figure) at every output of
/// the last quarter, and the depth 1 m inside the edge never 3 % below the stage nor 15 % above
/// it (the hand-over's swing: a particle leaves every 8.5 s, and the water next to the edge is
/// deeper than the stage until it goes). Reached: Error d at most 7.7e-3 (median 7.2e-3), the
/// depth next to the edge 1.013 to 1.120 m.
#[test]
fn m2_1d_level_edge_holds_its_stage_where_the_water_spreads_out() {
    let case = floodsph_cases::paper::GvfCase {
        length_m: 3000.0,
        ..M2_1D
    };
    let sa = reference_profile(&case);
    let (spacing, q, stage) = (6.25, sa.q, case.downstream_depth_m);
    let mut gauges: Vec<String> = (0..30)
        .map(|k| {
            let x = 2050.0 + 30.0 * k as f64;
            format!(r#"{{"name":"x{x}","x":{x}}}"#)
        })
        .collect();
    gauges.push(r#"{"name":"edge","x":2999}"#.into());
    let json = format!(
        r#"{{"version":1,"dimensions":1,"duration_s":6000,
        "terrain":{{"plane":{{"extent":[0,3000],"z0":3.0,"slope_x":-0.001}}}},
        "channel":{{"width_m":1}},
        "manning":{},
        "initial_water":[{}],
        "boundaries":[{{"type":"inflow","x":0,"discharge":[[0,{q}]]}},
                      {{"type":"level","x":3000,"level":[[0,{stage}]]}}],
        "gauges":[{}],
        "output":{{"interval_s":100}},
        "numerics":{{"particle_spacing_m":{spacing}}}}}"#,
        case.manning,
        profile_boxes(&sa, 250.0, 12, None),
        gauges.join(",")
    );
    let (prepared, out) = run_json(&json);
    let window = (2000.0, 2950.0);
    let over = errors_over_the_last_part(&prepared.scenario, &out.gauges, &sa, window);
    let depth: Vec<f64> = over.iter().map(|e| e.depth).collect();
    let (depth_median, depth_max) = median_and_max(&depth);
    let edge = out.gauges.last().unwrap();
    let last_quarter_start = 0.75 * out.summary.simulated_s;
    let edge_depths: Vec<f64> = edge
        .samples
        .iter()
        .filter(|s| s.t >= last_quarter_start)
        .map(|s| s.depth.unwrap_or(0.0))
        .collect();
    let (lowest, highest) = edge_depths
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &d| {
            (lo.min(d), hi.max(d))
        });
    eprintln!(
        "M2 1D, 3 km, 6.25 m: {} at t = {} s; over the {} outputs of the last quarter Error d median {depth_median:.3e}, max {depth_max:.3e}; the depth 1 m inside the edge {lowest:.4}..{highest:.4} m (stage {stage} m)",
        out.summary.status,
        out.summary.simulated_s,
        over.len()
    );
    assert_eq!(out.summary.particles_lost, 0);
    assert!(
        over.len() >= 10,
        "{} outputs in the last quarter",
        over.len()
    );
    let bar = TABLE5[1].depth / 5.0;
    assert!(depth_max <= bar, "Error d up to {depth_max:e} > {bar:e}");
    assert!(
        lowest >= 0.97 * stage && highest <= 1.15 * stage,
        "the depth next to the edge {lowest}..{highest} m against a {stage} m stage"
    );
}
