use crate::ea::{series_volume, TEST2_INFLOW, TEST3_INFLOW};
use crate::paper::{M1_1D, M1_2D, M2_1D, M2_2D};
use crate::waves::{loop_width_m, ATTENUATION, TRANSLATION};
use crate::GRAVITY;

#[test]
fn normal_and_critical_depths_of_cases_md_a() {
    for case in [M1_1D, M2_1D, M1_2D, M2_2D] {
        let ch = case.channel();
        let dn = ch.normal_depth().unwrap();
        let dc = ch.critical_depth();
        // Two decimals, except the 2D figure 2.00: q = 4.99 gives 1.9929 with R = d (2.00 would
        // need q = 5.02), so within 0.01.
        assert!(
            (dn - case.normal_depth_m).abs() < 0.01,
            "{} {}D: normal depth {dn}",
            case.profile,
            case.dimensions
        );
        // The table's 2D critical depth 1.36 is (4.99²/g)^(1/3) = 1.3655 rounded down.
        assert!(
            (dc - case.critical_depth_m).abs() < 0.0075,
            "{} {}D: critical depth {dc}",
            case.profile,
            case.dimensions
        );
        assert!((ch.friction_slope(dn) / case.slope - 1.0).abs() < 1e-10);
    }
}

/// Direct step method: x between two depths from the energy equation
/// ΔE = (S0 − mean Sf) Δx, an independent way to the same profile.
fn direct_step_length(case: &crate::paper::GvfCase, d_down: f64, d_up: f64, steps: usize) -> f64 {
    let ch = case.channel();
    let energy = |d: f64| d + ch.q * ch.q / (2.0 * GRAVITY * d * d);
    let mut length = 0.0;
    for k in 0..steps {
        let d0 = d_down + (d_up - d_down) * k as f64 / steps as f64;
        let d1 = d_down + (d_up - d_down) * (k + 1) as f64 / steps as f64;
        let sf = 0.5 * (ch.friction_slope(d0) + ch.friction_slope(d1));
        length += (energy(d0) - energy(d1)) / (case.slope - sf);
    }
    length
}

#[test]
fn gvf_profile_agrees_with_the_direct_step_method_and_tends_to_normal_depth() {
    for case in [M1_1D, M2_1D, M1_2D, M2_2D] {
        let ch = case.channel();
        let p = ch
            .gvf_profile(0.0, case.length_m, case.downstream_depth_m, 1.0)
            .unwrap();
        let dn = ch.normal_depth().unwrap();
        // Monotone towards normal depth upstream (M1 falls upstream, M2 rises).
        for w in p.depth.windows(2) {
            if case.profile == "M1" {
                assert!(w[0] <= w[1] + 1e-12);
            } else {
                assert!(w[0] >= w[1] - 1e-12);
            }
        }
        // Halfway between the downstream and normal depth: where does the direct step put it?
        let d_mid = 0.5 * (case.downstream_depth_m + dn);
        let length = direct_step_length(&case, case.downstream_depth_m, d_mid, 200_000);
        let x_mid = case.length_m - length;
        if x_mid > 0.0 {
            let d = p.depth_at(x_mid);
            assert!(
                (d - d_mid).abs() < 1e-6 * d_mid,
                "{} {}D: {d} vs {d_mid} at x = {x_mid}",
                case.profile,
                case.dimensions
            );
        }
        // Step-halving changes nothing that matters.
        let fine = ch
            .gvf_profile(0.0, case.length_m, case.downstream_depth_m, 0.5)
            .unwrap();
        for k in 1..=50 {
            // Integration and linear interpolation between its points: 1e-7.
            let x = case.length_m - (k * k) as f64 * 4.0;
            let (a, b) = (fine.depth_at(x), p.depth_at(x));
            assert!(
                (a - b).abs() < 1e-7 * a,
                "{} {}D at {x}: {a} vs {b}",
                case.profile,
                case.dimensions
            );
        }
    }
}

#[test]
fn gvf_refuses_a_profile_through_critical_depth() {
    let ch = M2_1D.channel();
    assert!(ch
        .gvf_profile(0.0, 1000.0, ch.critical_depth(), 1.0)
        .is_err());
    // A supercritical downstream depth on a mild slope cannot be integrated upstream (M3 goes
    // the other way).
    assert!(ch.gvf_profile(0.0, 20_000.0, 0.5, 1.0).is_err());
}

#[test]
fn hydrograph_volumes() {
    assert!((series_volume(&TEST3_INFLOW) - 1310.0).abs() < 1e-9);
    assert!((series_volume(&TEST2_INFLOW) - 97_200.0).abs() < 1e-9);
    assert_eq!(ATTENUATION.discharge_at(1000.0), 500.0);
    assert_eq!(ATTENUATION.discharge_at(500.0), 290.0);
    assert_eq!(TRANSLATION.discharge_at(1500.0), 150.0);
    assert!(
        (series_volume(&ATTENUATION.series()) - 80.0 * 2000.0 - ATTENUATION.flood_volume_m3())
            .abs()
            < 1e-9
    );
}

#[test]
fn loop_width_of_a_loop_and_of_a_line() {
    let line: Vec<(f64, f64)> = (0..=20)
        .chain((0..20).rev())
        .map(|k| (k as f64 * 0.1, k as f64 * 10.0))
        .collect();
    assert!(loop_width_m(&line) < 1e-12);
    // The falling limb 0.2 m higher at the same discharge.
    let mut looped: Vec<(f64, f64)> = (0..=20)
        .map(|k| (k as f64 * 0.1, k as f64 * 10.0))
        .collect();
    looped.extend(
        (0..20)
            .rev()
            .map(|k| (k as f64 * 0.1 + 0.2, k as f64 * 10.0)),
    );
    let w = loop_width_m(&looped);
    assert!((w - 0.2).abs() < 0.011, "{w}");
}

/// The finite-volume reference of the wave channel holds uniform flow at normal depth, and
/// converges: the translation case's peak at 14.5 km agrees within 1.5 % between 10 m and 5 m
/// cells (and within 0.8 % of 2.5 m cells: 866.1 against 872.4 m³/s, not run here). Its physics: at Froude numbers 1.5-1.8 (translation) the peak grows behind the
/// steepened front (above 3/2, uniform flow with Manning friction is unstable), while the
/// subcritical attenuation case's peak falls.
#[test]
fn wave_channel_reference_holds_uniform_flow_and_converges() {
    use crate::channel_fv::discharge_series;
    use crate::waves::{Hydrograph, ATTENUATION_CHANNEL, TRANSLATION_CHANNEL};
    let steady = Hydrograph {
        peak_m3_s: TRANSLATION.base_m3_s,
        ..TRANSLATION
    };
    let uniform = discharge_series(
        &TRANSLATION_CHANNEL,
        &steady,
        600.0,
        10.0,
        &[500.0, 14500.0],
        100.0,
    );
    for series in &uniform {
        for &(t, q) in series {
            assert!((q - 150.0).abs() < 1e-9 * 150.0, "uniform flow: {q} at {t}");
        }
    }
    let stations = [500.0, 7500.0, 14500.0];
    let peak = |s: &[(f64, f64)]| s.iter().map(|p| p.1).fold(0.0, f64::max);
    let coarse = discharge_series(
        &TRANSLATION_CHANNEL,
        &TRANSLATION,
        2500.0,
        10.0,
        &stations,
        20.0,
    );
    let fine = discharge_series(
        &TRANSLATION_CHANNEL,
        &TRANSLATION,
        2500.0,
        5.0,
        &stations,
        20.0,
    );
    let (first, last, last_coarse) = (peak(&fine[0]), peak(&fine[2]), peak(&coarse[2]));
    println!(
        "translation reference: peak {first:.1} at 500 m, {last:.1} at 14.5 km (5 m cells), {last_coarse:.1} (10 m)"
    );
    assert!(
        (last - last_coarse).abs() <= 0.015 * last,
        "{last} vs {last_coarse}"
    );
    assert!(last > 1.05 * first, "translation peak {first} -> {last}");
    let att = discharge_series(
        &ATTENUATION_CHANNEL,
        &ATTENUATION,
        7000.0,
        10.0,
        &stations,
        20.0,
    );
    let (a0, a1) = (peak(&att[0]), peak(&att[2]));
    println!("attenuation reference: peak {a0:.1} at 500 m, {a1:.1} at 14.5 km (10 m cells)");
    assert!(a1 < 0.6 * a0, "attenuation peak {a0} -> {a1}");
}

#[test]
fn errors_over_the_last_quarter_of_a_run() {
    use crate::metrics::{errors_over_the_last_part, median_and_max};
    use floodsph_results::{GaugeKind, GaugeSample, GaugeSeries};
    assert_eq!(median_and_max(&[3.0, 1.0, 2.0]), (2.0, 3.0));
    assert_eq!(median_and_max(&[4.0, 1.0, 2.0, 3.0]), (2.5, 4.0));
    assert!(median_and_max(&[]).0.is_nan());
    // Two point gauges on the M1 1D channel, outputs every 100 s to 1000 s; the depth reads the
    // profile times (1 + t / 1e5): the last quarter is t = 800, 900 and 1000 s.
    let case = crate::paper::M1_1D;
    let sa = crate::reference_profile(&case);
    let json = r#"{"version":1,"dimensions":1,"duration_s":1000,
        "terrain":{"plane":{"extent":[0,10000],"z0":10,"slope_x":-0.001}},"manning":0.02,
        "gauges":[{"name":"a","x":2000},{"name":"b","x":8000}]}"#;
    let scenario = floodsph_scenario::parse(json).unwrap();
    let gauges: Vec<GaugeSeries> = [2000.0, 8000.0]
        .iter()
        .zip(["a", "b"])
        .map(|(&x, name)| GaugeSeries {
            name: name.into(),
            kind: GaugeKind::Point,
            samples: (0..=10)
                .map(|k| {
                    let t = 100.0 * k as f64;
                    let depth = sa.depth_at(x) * (1.0 + t / 1e5);
                    GaugeSample {
                        t,
                        depth: Some(depth),
                        level: None,
                        vx: Some(case.q / depth),
                        vy: None,
                        discharge: None,
                    }
                })
                .collect(),
        })
        .collect();
    let over = errors_over_the_last_part(&scenario, &gauges, &sa, (0.0, case.length_m));
    let depth: Vec<f64> = over.iter().map(|e| e.depth).collect();
    assert_eq!(depth.len(), 3);
    for (e, t) in depth.iter().zip([800.0, 900.0, 1000.0]) {
        assert!((e - t / 1e5).abs() < 1e-12, "{e} at {t}");
    }
}
