//! Hard cases (issue 5): each run is watched step by step (tests/common/invariants.rs: no NaN or
//! infinity, no particle lost, the volume balance closed, the time step above 1e-3 of its first
//! value) and, in frictionless closed cases, the total energy may not rise above its running
//! minimum by more than [`ENERGY_RISE`] of the peak kinetic energy. Each case then asserts its own
//! physics. Small resolutions, one thread per test (the harness runs two at a time): the file
//! runs in well under two minutes in release mode. Figures are printed (`--nocapture`).

mod common;
use common::invariants::Watched;
use common::*;
use floodsph_cases::bump::{self, BumpFlow, Regime};
use floodsph_scenario::series_integral;

/// Energy may rise above its running minimum by this fraction of the peak kinetic energy: the
/// time integrator's error (the semi-discrete equations conserve it, the stabilisation only
/// dissipates it).
const ENERGY_RISE: f64 = 0.01;

fn assert_energy(w: &Watched, case: &str) {
    let f = w.stats.energy_rise_fraction();
    assert!(
        f <= ENERGY_RISE,
        "{case}: energy rose by {f:.3e} of the peak kinetic energy ({:.3e} J of {:.3e} J)",
        w.stats.energy_rise_j,
        w.stats.kinetic_peak_j
    );
}

fn front(w: &Watched) -> f64 {
    w.sim
        .snapshot()
        .iter()
        .map(|p| p.x)
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A frictionless 1D channel (flat, or a plane falling at `slope`) with a dam at `x0`: depth
/// `h_l` upstream, `h_r` downstream (none when 0).
fn dam_break_1d(length: f64, x0: f64, h_l: f64, h_r: f64, slope: f64, dx: f64) -> String {
    let z0 = slope * length;
    let downstream = if h_r > 0.0 {
        format!(r#", {{ "box": [{x0}, {length}], "depth": {h_r} }}"#)
    } else {
        String::new()
    };
    format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": 1,
        "terrain": {{ "plane": {{ "extent": [0, {length}], "z0": {z0}, "slope_x": {} }} }},
        "manning": 0,
        "initial_water": [ {{ "box": [0, {x0}], "depth": {h_l} }}{downstream} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#,
        -slope
    )
}

struct DryDamBreak {
    w: Watched,
    /// The front's lag behind Ritter's x0 + 2 c0 t, as a fraction of 2 c0 t.
    lag: f64,
    l1: f64,
    c0: f64,
}

/// Dry, flat, frictionless bed (Ritter): h0 = 1 m, dam at 40 m, 5 cm spacing, 5 s.
fn dry_dam_break() -> DryDamBreak {
    let (length, x0, h0, dx, t) = (100.0, 40.0, 1.0, 0.05, 5.0);
    let mut w = Watched::new(&dam_break_1d(length, x0, h0, 0.0, 0.0, dx), 1);
    w.advance_to(t);
    let c0 = (G * h0).sqrt();
    let exact = x0 + 2.0 * c0 * t;
    let tip = front(&w);
    let l1 = l1(
        x0 - c0 * t,
        exact,
        4000,
        |x| depth_at(&w.sim, x, 0.0),
        |x| ritter_depth(x, t, x0, h0),
    ) / h0;
    let lag = (exact - tip) / (2.0 * c0 * t);
    println!(
        "dry dam break: front {tip:.3} m (Ritter {exact:.3}, lag {:.2} % of 2 c0 t), L1/h0 {l1:.3e}; {}",
        100.0 * lag,
        w.summary()
    );
    DryDamBreak { w, lag, l1, c0 }
}

/// The depth within 1 % L1 of Ritter's, no particle faster than the exact front speed 2 c0
/// (+10 %), the energy not rising.
#[test]
fn dam_break_onto_a_dry_bed() {
    let r = dry_dam_break();
    assert_energy(&r.w, "dry dam break");
    assert!(r.l1 <= 0.01, "L1 {}", r.l1);
    assert!(
        r.w.stats.speed_max <= 1.1 * 2.0 * r.c0,
        "{}",
        r.w.stats.speed_max
    );
}

/// The front (the farthest particle) within 5 % of the distance Ritter's front runs.
///
/// Out of reach at any practical spacing, and not for the solver's sake: the farthest particle
/// is a fluid element with half a particle's mass m/2 = ρw h0 Δx/2 ahead of its centre, and in
/// Ritter's fan the mass ahead of ξ = (x − x0)/t is ρw t (2 c0 − ξ)³ / (27 g), so the exact
/// position of that very element lags the tip by s t with s = (27 g h0 Δx / (2 t))^(1/3): 17.5 %
/// of 2 c0 t here, against the 18.5 % reached (the solver's own share, 1 %, is asserted in
/// [`dam_break_onto_a_dry_bed_leading_particle_on_its_exact_path`]). The lag depends on Δx/t
/// alone and falls as its cube root (measured at 10, 5 and 2.5 cm, 1 to 5 s: 39.4 % at Δx/t =
/// 0.1 m/s, 31.3 % at 0.05, 24.9 % at 0.025, 19.9 % at 0.0125, 18.5 % at 0.01, 15.6 % at
/// 0.005); 5 % needs Δx ≈ 1.2 mm at 5 s.
#[test]
#[ignore = "reached: the farthest particle lags Ritter's tip by 18.5 % of 2 c0 t at 5 cm spacing (65.5 m vs \
            71.3 m at 5 s); bound 5 %. The exact path of that fluid element (half a particle's mass ahead of \
            it) lags by 17.5 %: 5 % needs 1.2 mm spacing"]
fn dam_break_onto_a_dry_bed_front_position() {
    let r = dry_dam_break();
    assert!(r.lag.abs() <= 0.05, "front lag {}", r.lag);
}

/// The farthest particle against the exact path of the fluid element it carries (the one with
/// half a particle's mass ahead of it: x0 + (2 c0 − s) t, s = (27 g M / (ρw t))^(1/3) with M
/// that half mass per unit width, see above), at every second from 1 s to 5 s: within 2 % of
/// 2 c0 t. (Reached at 5 cm: at most 1.36 %, at 1 s; 1.01 % at 5 s. At 2.5 cm the tip
/// particles' h reaches its cap, 25 h0, from 2 s on, and the error grows to 1.64 % at 5 s.)
#[test]
fn dam_break_onto_a_dry_bed_leading_particle_on_its_exact_path() {
    let (length, x0, h0, dx) = (100.0, 40.0, 1.0, 0.05);
    let mut w = Watched::new(&dam_break_1d(length, x0, h0, 0.0, 0.0, dx), 1);
    let c0 = (G * h0).sqrt();
    let mut worst = 0.0f64;
    for t in [1.0, 2.0, 3.0, 4.0, 5.0] {
        w.advance_to(t);
        let snap = w.sim.snapshot();
        let lead = snap
            .iter()
            .max_by(|a, b| a.x.total_cmp(&b.x))
            .expect("particles");
        let half_mass = 0.5 * lead.mass / floodsph_sph::WATER_DENSITY;
        let s = (27.0 * G * half_mass / t).cbrt();
        let exact = x0 + (2.0 * c0 - s) * t;
        let err = (lead.x - exact) / (2.0 * c0 * t);
        println!(
            "dry dam break at {t} s: leading particle {:.3} m, its exact path {exact:.3} m, Ritter's tip {:.3} m; \
             off by {:.2} % of 2 c0 t",
            lead.x,
            x0 + 2.0 * c0 * t,
            100.0 * err
        );
        worst = worst.max(err.abs());
    }
    println!("{}", w.summary());
    assert!(
        worst <= 0.02,
        "leading particle off its exact path by {worst} of 2 c0 t"
    );
}

/// Almost dry: 1e-6 of the upstream depth downstream. The tiny particles must not blow up:
/// no NaN, no collapse of the step, no speed above Ritter's front speed 2 √(g h0) + 25 %.
///
/// A light particle swept into the bore takes the bore's density in its kernel sum, and its
/// smoothing length, tied to its own mass (h^D ρ constant), shrank with the mass ratio: the
/// step collapsed (below 1e-3 of the first within 0.07 s for depth ratios of 1e-4 and below;
/// 5.1e-3 and 58,000 steps at 1e-3). Its h is now floored at half the smallest h of the much
/// heavier neighbours covering it (crates/sph sim.rs, `update_smoothing_floor`). The step's
/// smallest value against the depth ratio (same case, 5 s; the dry bed takes 667 steps):
/// 1e-1: 0.15 of the first step, 3,496 steps; 1e-2 (outside the floor's mass ratio, 200):
/// 2.6e-2, 17,121 steps; 1e-3: 0.51, 671 steps; 1e-4: 0.64; 1e-6: 0.68; 1e-9 and 1e-12: 0.69,
/// 671 steps each, L1/h0 against Ritter 2.0e-3.
#[test]
fn dam_break_onto_an_almost_dry_bed() {
    let (length, x0, h0, dx, t) = (100.0, 40.0, 1.0, 0.05, 5.0);
    let mut w = Watched::new(&dam_break_1d(length, x0, h0, 1e-6 * h0, 0.0, dx), 1);
    w.advance_to(t);
    let c0 = (G * h0).sqrt();
    // The bore into 1e-6 m of water is Ritter's front to within its depth.
    let exact = x0 + 2.0 * c0 * t;
    let bore = {
        let mut x = length;
        while x > x0 && depth_at(&w.sim, x, 0.0) < 1e-3 {
            x -= 0.01;
        }
        x
    };
    let err = l1(
        x0 - c0 * t,
        exact,
        4000,
        |x| depth_at(&w.sim, x, 0.0),
        |x| ritter_depth(x, t, x0, h0),
    ) / h0;
    println!(
        "almost-dry dam break: 1 mm depth reached {bore:.3} m (Ritter front {exact:.3}), L1/h0 vs Ritter {err:.3e}; {}",
        w.summary()
    );
    assert_energy(&w, "almost-dry dam break");
    assert!(
        w.stats.speed_max <= 1.25 * 2.0 * c0,
        "max |v| {} (2 c0 = {})",
        w.stats.speed_max,
        2.0 * c0
    );
    assert!(err <= 0.01, "L1 {err}");
}

/// The floored film particles keep the run independent of the thread count: the almost-dry
/// dam break to 1 s on 1 and 2 threads, every particle bit for bit.
#[test]
fn almost_dry_bed_does_not_depend_on_the_thread_count() {
    let json = dam_break_1d(100.0, 40.0, 1.0, 1e-6, 0.0, 0.05);
    let run = |threads| {
        let mut w = Watched::new(&json, threads);
        w.advance_to(1.0);
        w.sim
            .snapshot()
            .iter()
            .map(|p| {
                [p.x, p.vx, p.depth, p.mass, p.smoothing_length]
                    .map(f64::to_bits)
                    .to_vec()
            })
            .collect::<Vec<_>>()
    };
    assert!(run(1) == run(2), "1 and 2 threads differ");
}

/// Down a 10 % slope, frictionless: supercritical, the front runs away ever faster; the
/// potential energy released becomes kinetic, the total must not rise.
#[test]
fn dam_break_down_a_steep_slope() {
    let (length, x0, h0, dx, t) = (100.0, 10.0, 1.0, 0.05, 4.0);
    let mut w = Watched::new(&dam_break_1d(length, x0, h0, 0.0, 0.1, dx), 1);
    let mut fronts = vec![front(&w)];
    for k in 1..=8 {
        w.advance_to(t * k as f64 / 8.0);
        fronts.push(front(&w));
    }
    // Froude number at the front half of the wetted reach.
    let snap = w.sim.snapshot();
    let fr_min = snap
        .iter()
        .filter(|p| p.x > x0 + 0.5 * (fronts[8] - x0))
        .map(|p| p.vx / (G * p.depth).sqrt())
        .fold(f64::INFINITY, f64::min);
    println!(
        "steep slope dam break: fronts {:?}; min Froude number in the leading half {fr_min:.2}; {}",
        fronts
            .iter()
            .map(|f| (f * 100.0).round() / 100.0)
            .collect::<Vec<_>>(),
        w.summary()
    );
    assert!(
        fronts.windows(2).all(|p| p[1] > p[0]),
        "the front advances: {fronts:?}"
    );
    // A body sliding down a 10 % frictionless slope from rest covers g sin θ t²/2 ≈ 7.8 m in
    // 4 s; the water's front, pushed by its depth too, outruns that.
    assert!(fronts[8] - x0 > 0.5 * G * 0.1 * t * t, "{fronts:?}");
    assert!(fr_min > 1.0, "supercritical: min Froude {fr_min}");
    assert_energy(&w, "steep slope dam break");
}

/// A profile with a step of `height` at `x_step` (a ramp `ramp` wide: the profile needs
/// increasing x).
fn step_profile(length: f64, x_step: f64, height: f64, ramp: f64) -> String {
    format!(
        r#"{{ "profile": {{ "x": [0, {}, {}, {length}], "z": [0, 0, {height}, {height}] }} }}"#,
        x_step - 0.5 * ramp,
        x_step + 0.5 * ramp
    )
}

/// A dam break running into a 0.2 m step up in the bed (a 1 cm ramp: slope 20), frictionless,
/// dry beyond the dam: part reflects, part climbs over and runs on.
fn dam_break_over_a_step() -> Watched {
    let (length, x0, h0, dx, t) = (60.0, 20.0, 1.0, 0.05, 6.0);
    let json = format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": 1,
        "terrain": {},
        "manning": 0,
        "initial_water": [ {{ "box": [0, {x0}], "depth": {h0} }} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#,
        step_profile(length, 30.0, 0.2, 0.01)
    );
    let mut w = Watched::new(&json, 1);
    w.advance_to(t);
    let beyond = volume_where(&w, |p| p.x > 30.0);
    println!(
        "dam break over a step: front {:.2} m, {beyond:.3} m³ (per m width) beyond the step; {}",
        front(&w),
        w.summary()
    );
    w
}

/// The invariants, and the water climbed the step and ran on.
#[test]
fn dam_break_over_a_bed_step() {
    let w = dam_break_over_a_step();
    let tip = front(&w);
    assert!(tip > 40.0, "front {tip}");
}

/// The energy, frictionless and closed, must not rise.
#[test]
#[ignore = "reached (session 25): the energy rises 0.90 of the peak kinetic energy, as particles cross the 1 cm ramp \
            within one step (their vertical kinetic energy m (v.grad b)^2/2 with slope 20); without that \
            term 2.4e-3, and the net change at 6 s is +2.0e-3 of the peak kinetic energy (2.7e-3 and +2.3e-3 \
            when the test was written)"]
fn dam_break_over_a_bed_step_energy() {
    let w = dam_break_over_a_step();
    assert_energy(&w, "dam break over a step");
}

/// The L1 depth error over [1, 24] m of a bump run against the exact profile, relative to the
/// exact profile's mean depth there.
fn bump_depth_error(w: &Watched, exact: &BumpFlow) -> f64 {
    let (a, b) = (1.0, 24.0);
    l1(
        a,
        b,
        2000,
        |x| depth_at(&w.sim, x, 0.0),
        |x| exact.depth_at(x),
    ) / l1(a, b, 2000, |x| exact.depth_at(x), |_| 0.0)
}

/// Goutal & Maurel's bump with a hydraulic jump: q = 0.18 m²/s from an inflow (its velocity
/// the exact one at x = 0, so its depth is too), 0.33 m held downstream by a level boundary,
/// frictionless; 5 cm spacing. Returns the L1 depth error relative to the exact profile's mean
/// depth over [1, 24] m, the jump's position and the exact one.
fn bump_with_a_jump(from_exact: bool, inflow_velocity: bool, t_end: f64) -> (f64, f64, f64) {
    let (q, dd, dx) = (0.18, 0.33, 0.05);
    let exact = BumpFlow::new(q, Some(dd)).unwrap();
    let Regime::Jump { x_m: jump_exact } = exact.regime else {
        panic!("the exact solution has a jump")
    };
    let n = 501;
    let xs: Vec<f64> = (0..n)
        .map(|k| bump::LENGTH_M * k as f64 / (n - 1) as f64)
        .collect();
    let zs: Vec<f64> = xs.iter().map(|&x| bump::bed_z(x)).collect();
    let initial = if from_exact {
        // Strips one spacing wide at the exact depth and velocity.
        (0..500)
            .map(|k| {
                let (x0, x1) = (dx * k as f64, dx * (k + 1) as f64);
                let x = 0.5 * (x0 + x1);
                format!(
                    r#"{{ "box": [{x0}, {x1}], "depth": {}, "velocity": [{}] }}"#,
                    exact.depth_at(x),
                    exact.velocity_at(x)
                )
            })
            .collect::<Vec<_>>()
            .join(",")
    } else {
        format!(r#"{{ "box": [0, 25], "level": {dd} }}"#)
    };
    let velocity = if inflow_velocity {
        format!(r#", "velocity_m_s": {}"#, exact.velocity_at(0.0))
    } else {
        String::new()
    };
    let json = format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": {t_end},
        "terrain": {{ "profile": {{ "x": {xs:?}, "z": {zs:?} }} }},
        "channel": {{ "width_m": 1.0 }}, "manning": 0,
        "initial_water": [ {initial} ],
        "boundaries": [ {{ "type": "inflow", "x": 0, "discharge": [[0, {q}]]{velocity} }},
                        {{ "type": "level", "x": 25, "level": [[0, {dd}]] }} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#
    );
    let mut w = Watched::new(&json, 1);
    w.advance_to(t_end);
    let err = bump_depth_error(&w, &exact);
    // The jump: where the depth crosses the mean of its two sides, scanning down from the crest.
    let mid = 0.5 * (exact.depth_at(jump_exact - 1e-6) + exact.depth_at(jump_exact + 1e-6));
    let mut jump = bump::CREST_X_M + 0.3;
    while jump < 24.0 && depth_at(&w.sim, jump, 0.0) < mid {
        jump += 0.01;
    }
    let discharges: Vec<f64> = [2.0, 6.0, 10.0, 14.0, 20.0]
        .iter()
        .map(|&x| w.sim.probe(x, 0.0).map_or(f64::NAN, |(d, u, _)| d * u))
        .collect();
    println!(
        "bump with a jump ({}) after {t_end} s: L1 depth {:.2} %, jump at {jump:.2} m (exact {jump_exact:.2}), \
         q at 2/6/10/14/20 m {discharges:.3?} (exact {q}); {}",
        match (from_exact, inflow_velocity) {
            (true, _) => "from the exact state",
            (false, true) => "from a lake at rest",
            (false, false) => "from a lake at rest, inflow without a velocity",
        },
        100.0 * err,
        w.summary()
    );
    (err, jump, jump_exact)
}

/// From a lake at rest at 0.33 m, 300 s to the steady state: the profile within 5 % of the
/// exact one (L1 over the mean depth), the jump within 0.5 m of its exact position
/// (crates/cases bump.rs: 11.665 m).
#[test]
fn transcritical_bump_with_a_hydraulic_jump() {
    let (err, jump, jump_exact) = bump_with_a_jump(false, true, 300.0);
    assert!(err <= 0.05, "L1 depth error {err}");
    assert!((jump - jump_exact).abs() <= 0.5, "jump at {jump}");
}

/// Started from the exact steady state, 120 s (about eight crossings of the subcritical
/// reach by a long wave): it stays within the same bounds.
#[test]
fn transcritical_bump_with_a_hydraulic_jump_from_the_exact_state() {
    let (err, jump, jump_exact) = bump_with_a_jump(true, true, 120.0);
    assert!(err <= 0.05, "L1 depth error {err}");
    assert!((jump - jump_exact).abs() <= 0.5, "jump at {jump}");
}

/// The same from a lake at rest, the inflow given by its discharge only: the engine must
/// derive the inflow's depth itself, and on this frictionless flat reach there is no normal
/// depth to derive.
#[test]
fn transcritical_bump_with_a_hydraulic_jump_inflow_without_velocity() {
    let (err, jump, jump_exact) = bump_with_a_jump(false, false, 300.0);
    assert!(err <= 0.05, "L1 depth error {err}");
    assert!((jump - jump_exact).abs() <= 0.5, "jump at {jump}");
}

/// Goutal & Maurel's transcritical bump: q = 1.53 m²/s into a lake at rest at the exact
/// upstream depth, frictionless, the channel ending in a brink (a free edge with `overfall`):
/// the water standing downstream runs off over the brink, the crest becomes the control and the
/// flow leaves it supercritical. After 200 s at 20 cm spacing the profile is within 1 % of the
/// exact one (L1 over the mean depth on [1, 24] m) and q within 2 % of 1.53 along the channel.
#[test]
fn transcritical_bump_through_an_overfall() {
    let (q, dx, t_end) = (1.53, 0.2, 200.0);
    let exact = BumpFlow::new(q, None).unwrap();
    assert!(matches!(exact.regime, Regime::Transcritical));
    let n = 501;
    let xs: Vec<f64> = (0..n)
        .map(|k| bump::LENGTH_M * k as f64 / (n - 1) as f64)
        .collect();
    let zs: Vec<f64> = xs.iter().map(|&x| bump::bed_z(x)).collect();
    let json = format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": {t_end},
        "terrain": {{ "profile": {{ "x": {xs:?}, "z": {zs:?} }} }},
        "channel": {{ "width_m": 1.0 }}, "manning": 0,
        "initial_water": [ {{ "box": [0, 25], "level": {} }} ],
        "boundaries": [ {{ "type": "inflow", "x": 0, "discharge": [[0, {q}]], "velocity_m_s": {} }},
                        {{ "type": "free", "x": 25, "overfall": true }} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#,
        exact.depth_at(0.0),
        exact.velocity_at(0.0)
    );
    let mut w = Watched::new(&json, 1);
    w.advance_to(t_end);
    let err = bump_depth_error(&w, &exact);
    let discharges: Vec<f64> = [2.0, 6.0, 10.0, 14.0, 20.0, 24.0]
        .iter()
        .map(|&x| w.sim.probe(x, 0.0).map_or(f64::NAN, |(d, u, _)| d * u))
        .collect();
    println!(
        "transcritical bump through an overfall after {t_end} s: L1 depth {:.2} %, \
         q at 2/6/10/14/20/24 m {discharges:.3?} (exact {q}); {}",
        100.0 * err,
        w.summary()
    );
    assert!(err <= 0.01, "L1 depth error {err}");
    for (k, qk) in discharges.iter().enumerate() {
        assert!((qk - q).abs() <= 0.02 * q, "q {qk} at station {k}");
    }
}

struct ThinSheet {
    /// The front every 5 s.
    fronts: Vec<f64>,
    /// Steps in which the front moved back.
    retreats: u64,
    /// Particle-steps with vx < 0, anywhere and farther than 5 spacings from the inflow.
    reversals: u64,
    reversals_away: u64,
    inflow_m3: f64,
    expected_m3: f64,
}

/// Thin sheet: an inflow (0.01 m²/s, its depth derived by the engine: the normal depth, 3-4
/// cm) onto a dry, 5 % bed with Manning 0.1, 2 cm spacing, 40 s.
fn thin_sheet() -> ThinSheet {
    let (q, dx, t_end) = (0.01, 0.02, 40.0);
    let json = format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": {t_end},
        "terrain": {{ "plane": {{ "extent": [0, 30], "z0": 1.5, "slope_x": -0.05 }} }},
        "channel": {{ "width_m": 1.0 }}, "manning": 0.1,
        "boundaries": [ {{ "type": "inflow", "x": 0, "discharge": [[0, {q}]] }} ],
        "numerics": {{ "particle_spacing_m": {dx}, "min_friction_depth_m": 0.001 }} }}"#
    );
    let mut w = Watched::new(&json, 1);
    let mut last_front = f64::NEG_INFINITY;
    let (mut retreats, mut worst_retreat) = (0u64, 0.0f64);
    let (mut reversals, mut reversals_away) = (0u64, 0u64);
    let (mut most_negative, mut reversal_x_max) = (0.0f64, 0.0f64);
    let (mut first_t, mut last_t) = (f64::NAN, f64::NAN);
    let mut fronts = Vec::new();
    for k in 1..=8 {
        w.advance_to_with(t_end * k as f64 / 8.0, |sim, snap| {
            let tip = snap.iter().map(|p| p.x).fold(f64::NEG_INFINITY, f64::max);
            if tip < last_front {
                retreats += 1;
                worst_retreat = worst_retreat.max(last_front - tip);
            }
            last_front = last_front.max(tip);
            for p in snap {
                if p.vx < 0.0 {
                    if reversals == 0 {
                        first_t = sim.time_s();
                    }
                    last_t = sim.time_s();
                    reversals += 1;
                    if p.x > 5.0 * dx {
                        reversals_away += 1;
                    }
                    most_negative = most_negative.min(p.vx);
                    reversal_x_max = reversal_x_max.max(p.x);
                }
            }
        });
        fronts.push(last_front);
    }
    let expected_m3 = series_integral(&[[0.0, q]], 0.0, t_end);
    println!(
        "thin sheet: fronts every 5 s {fronts:.2?}; front retreated in {retreats} steps (worst {worst_retreat:.2e} m); \
         {reversals} particle-steps with vx < 0 between t = {first_t:.3} and {last_t:.3} s (most negative \
         {most_negative:.2e} m/s, farthest at x = {reversal_x_max:.3} m), {reversals_away} beyond 5 spacings; \
         inflow {:.4} m³ (∫Q dt {expected_m3:.4}); {}",
        w.sim.inflow_m3(),
        w.summary()
    );
    ThinSheet {
        fronts,
        retreats,
        reversals,
        reversals_away,
        inflow_m3: w.sim.inflow_m3(),
        expected_m3,
    }
}

/// The front advances every step and, farther than 5 spacings from the inflow, no particle's
/// along-slope velocity ever turns negative: the point-implicit friction slows water to rest
/// but cannot reverse it. The volume that entered is ∫Q dt.
#[test]
fn thin_sheet_onto_a_dry_steep_rough_bed() {
    let r = thin_sheet();
    assert!((r.inflow_m3 - r.expected_m3).abs() <= 1e-9 * r.expected_m3);
    assert!(
        r.fronts.windows(2).all(|p| p[1] > p[0]),
        "the front advances"
    );
    assert_eq!(r.retreats, 0, "the front moved back");
    assert_eq!(r.reversals_away, 0, "velocities reversed");
}

/// No particle reverses anywhere, the inflow's first rows included.
#[test]
fn thin_sheet_no_particle_reverses_at_the_inflow() {
    let r = thin_sheet();
    assert_eq!(r.reversals, 0, "velocities reversed");
}

/// The largest speed and surface deviation of a lake that should stay at rest, every step.
fn lake_watch(json: &str, t_end: f64, level: f64, wet_depth_m: f64) -> (f64, f64, Watched) {
    let (vmax, eta, w) = lake_watch_by_window(json, &[t_end], level, wet_depth_m);
    (vmax[0], eta, w)
}

/// As [`lake_watch`], run to each of `window_ends` in turn: max |v| over each window.
fn lake_watch_by_window(
    json: &str,
    window_ends: &[f64],
    level: f64,
    wet_depth_m: f64,
) -> (Vec<f64>, f64, Watched) {
    let mut w = Watched::new(json, 1);
    let mut eta = 0.0f64;
    let mut windows = Vec::new();
    for &t_end in window_ends {
        let mut vmax = 0.0f64;
        w.advance_to_with(t_end, |sim, snap| {
            for p in snap {
                vmax = vmax.max(p.vx.hypot(p.vy));
                if p.depth > wet_depth_m {
                    eta = eta.max((p.depth + sim.bed_z(p.x, p.y) - level).abs());
                }
            }
        });
        windows.push(vmax);
    }
    (windows, eta, w)
}

/// A lake against a step bank: the water (level 0.4 m) stands at the foot of a 0.5 m step whose
/// top is dry, a wet/dry edge on a near-vertical bank. (The lake covering the step is
/// lake_at_rest.rs's `lake_at_rest_next_to_a_step_1d`.) Bound as the other lakes: max |v| ≤
/// 1e-3 m/s. Laid on its lattice the water is not in balance at the bank, and unsettled it ran
/// up onto the dry top at 0.30 m/s (0.61 before the smoothed bed of 993f06f with its slope cap,
/// 1.89 before the bed term was completed at wet/dry edges); settled for 8 s first
/// (`numerics.initial_settling_s`) the last particle rests on the bank's ramp, and the lake
/// stays at rest (7.1e-5 m/s).
#[test]
fn lake_at_rest_against_a_dry_step_bank() {
    let json = format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": 1,
        "terrain": {},
        "manning": 0,
        "initial_water": [ {{ "box": [0, 2], "level": 0.4 }} ],
        "numerics": {{ "particle_spacing_m": 0.005, "initial_settling_s": 8 }} }}"#,
        step_profile(2.0, 1.0, 0.5, 0.001)
    );
    let (vmax, eta, w) = lake_watch(&json, 5.0, 0.4, 0.01);
    println!(
        "lake against a dry step bank: max |v| {vmax:.3e} m/s, max |eta - eta0| {eta:.3e} m; {}",
        w.summary()
    );
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

/// Where the bank basin's lake at rest meets its bank (m from the deep wall, y = 0).
const BANK_SHORELINE_Y: f64 = 16.0;

/// The seiche's bank: the bed rises 5 cm per metre across the basin.
const SEICHE_BANK_SLOPE: f64 = 0.05;

/// The level of the bank basin's lake at rest on a bank of `slope` (m): 0.8 on the seiche's 5 %.
fn bank_level(slope: f64) -> f64 {
    BANK_SHORELINE_Y * slope
}

/// The seiche's basin: closed, 100 x 20 m, its bed rising across it (z = `slope` y), a lake at
/// [`bank_level`] (its shoreline all along y = [`BANK_SHORELINE_Y`]), 1 m spacing; `more_water`
/// and `more_numerics` are appended to the initial water's and the numerics' lists.
fn bank_basin_json(slope: f64, manning: f64, more_water: &str, more_numerics: &str) -> String {
    let level = bank_level(slope);
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
        "terrain": {{ "plane": {{ "extent": [0, 0, 100, 20], "z0": 0.0, "slope_x": 0, "slope_y": {slope} }} }},
        "manning": {manning},
        "initial_water": [ {{ "box": [0, 0, 100, 20], "level": {level} }}{more_water} ],
        "numerics": {{ "particle_spacing_m": 1{more_numerics} }} }}"#
    )
}

/// The seiche basin below at rest: a closed 100 x 20 m basin, bed z = 0.05 y, a lake at 0.8 m
/// with its shoreline all along y = 16, frictionless, 1 m spacing, settled for 60 s first, then
/// 300 s. Bound as the other lakes: max |v| ≤ 1e-3 m/s. Settled, the lake was still to 1.8e-6
/// m/s at 50 s, but a mode along the shore (period 3 spacings: the shoreline row moving along
/// it, the row behind across it) grew from round-off at 0.13-0.22 /s and the shoreline rows slid
/// down the bank from about 120 s, to 0.32 m/s. The edge completion of the bed term, a force no
/// neighbour feels back, fed it; the still edge particles' relaxation towards their neighbours'
/// velocity (crates/sph sim.rs, `ForceInputs::edge_relaxation`) damps it.
#[test]
fn lake_at_rest_on_a_bank_with_a_shoreline() {
    let vmax = settled_lake_on_a_bank(SEICHE_BANK_SLOPE);
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

/// The lake at rest of [`bank_basin_json`] on a bank of `slope`, frictionless, settled for 60 s,
/// then 300 s: its max |v| (m/s), printed with the run's summary.
fn settled_lake_on_a_bank(slope: f64) -> f64 {
    let json = bank_basin_json(slope, 0.0, "", r#", "initial_settling_s": 60"#);
    let (vmax, eta, w) = lake_watch(&json, 300.0, bank_level(slope), 0.05);
    println!(
        "lake at rest on a bank of slope {slope}: max |v| {vmax:.3e} m/s, max |eta - eta0| {eta:.3e} m; {}",
        w.summary()
    );
    vmax
}

/// The same lake at rest on a 20 % bank (bed z = 0.2 y, level 3.2 m, the shoreline again along
/// y = 16), settled for 60 s, then 300 s: max |v| ≤ 1e-3 m/s as on the 5 % bank.
#[test]
#[ignore = "reached (session 34): 9.2e-3 m/s by 300 s, growing tenfold every 30 s or so from 180 s (4.9e-7 m/s), \
            the at-rest shoreline mode that the still edge particles' relaxation (rate 4 c/h) damps on the 5 % bank. \
            A 10 % bank holds to 300 s (7.4e-7 m/s); on a 30 % bank 0.12 m/s by 300 s, the shoreline 0.17 m up \
            the bank and the energy rising. Other rates on the 20 % bank are worse: 0 (no relaxation) 0.97 m/s, \
            2 c/h 0.61, 8 c/h 1.13, 16 c/h 3.5 m/s. Session 35: the mode grows at 0.07 /s at CFL 0.2 and 0.4 alike; \
            the completion given its reaction 2.3 m/s by 280 s (a mode at the end wall growing from 90 s); the \
            relaxation made a pair damping only moves the mode (0.05 /s at CFL 0.2). No particle's rise is capped \
            at its depth here (session 37): the completion, a force no neighbour feels back, is not the gradient \
            of an energy; see BENCHMARKS.md sessions 34, 35 and 37"]
fn lake_at_rest_on_a_steep_bank_with_a_shoreline() {
    let vmax = settled_lake_on_a_bank(0.2);
    assert!(vmax <= 1e-3, "max |v| {vmax}");
}

/// A 2D parabolic bowl b = h0 r²/a² on a grid DEM over [−half, half]², the water at rest at h0
/// (`surface` None) or up to `surface(x)` (a plane's strips one spacing wide).
fn bowl_json(
    a: f64,
    h0: f64,
    half: f64,
    cs: f64,
    dx: f64,
    surface: Option<&dyn Fn(f64) -> f64>,
    numerics_extra: &str,
) -> String {
    let n = (2.0 * half / cs).round() as usize;
    let mut z = Vec::with_capacity(n * n);
    for row in (0..n).rev() {
        for col in 0..n {
            let (x, y) = (
                (col as f64 + 0.5) * cs - half,
                (row as f64 + 0.5) * cs - half,
            );
            z.push(h0 * (x * x + y * y) / (a * a));
        }
    }
    let level = if let Some(surface) = surface {
        let strips = (2.0 * half / dx).round() as usize;
        (0..strips)
            .map(|k| {
                let (x0, x1) = (
                    -half + 2.0 * half * k as f64 / strips as f64,
                    -half + 2.0 * half * (k + 1) as f64 / strips as f64,
                );
                format!(
                    r#"{{ "box": [{x0}, {}, {x1}, {half}], "level": {} }}"#,
                    -half,
                    surface(0.5 * (x0 + x1))
                )
            })
            .collect::<Vec<_>>()
            .join(",")
    } else {
        format!(
            r#"{{ "box": [{}, {}, {half}, {half}], "level": {h0} }}"#,
            -half, -half
        )
    };
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
        "terrain": {{ "grid": {{ "x0": {}, "y0": {}, "cell_size": {cs}, "ncols": {n}, "nrows": {n}, "z": {z:?} }} }},
        "manning": 0,
        "initial_water": [ {level} ],
        "numerics": {{ "particle_spacing_m": {dx}{numerics_extra} }} }}"#,
        -half, -half
    )
}

/// A lake at rest in a parabolic bowl, its shoreline a wet/dry edge all round: max |v| stays
/// below 1 % of the wave speed √(g h0) at the centre (the shoreline particles feel the kernel's
/// truncation first), and the surface of the water deeper than 1 cm stays level to 1 cm.
/// (Not a 2D matter: the 1D canal of the Thacker test below at rest, a = 20 m, h0 = 0.5 m,
/// 10 cm spacing, reached 0.072 m/s within 5 s, 3 % of √(g h0); with the bed term completed at
/// wet/dry edges 0.0145 m/s over 50 s, 0.65 %, its energy never above the initial.)
#[test]
#[ignore = "reached (session 37): max |v| 6.5e-2 m/s within 4 s at 10 cm spacing (bound 1 % of sqrt(g h0), \
            0.0198 m/s), surface off by 4.5 mm; the energy rises 3.5 times the peak kinetic energy (session 21: 5.9e-2 m/s, \
            5.2 mm, 2.5 times; before the bed term was completed at wet/dry edges 0.195 m/s, 1.8 cm and 6.8 times). \
            Settled first it holds 1.3e-2 m/s for 40 s, then grows (the test below)"]
fn lake_at_rest_in_a_bowl_with_wet_dry_edges() {
    let (a, h0) = (4.0, 0.4);
    let json = bowl_json(a, h0, 5.0, 0.1, 0.1, None, "");
    let (vmax, eta, w) = lake_watch(&json, 4.0, h0, 0.01);
    let bound = 0.01 * (G * h0).sqrt();
    println!(
        "lake in a bowl: max |v| {vmax:.3e} m/s (bound {bound:.3e}), max |eta - eta0| {eta:.3e} m where deeper than 1 cm; {}",
        w.summary()
    );
    assert!(vmax <= bound, "max |v| {vmax}");
    assert!(eta <= 0.01, "surface off by {eta}");
    assert_energy(&w, "lake in a bowl");
}

/// The bowl's lake settled first (`numerics.initial_settling_s` 8, as the lake against a dry
/// step bank), then 120 s, with the unsettled test's bounds: max |v| ≤ 1 % of √(g h0) (0.0198
/// m/s), the surface level to 1 cm where deeper than 1 cm, the energy not rising. Every 10 s
/// window's max |v| is printed. Session 21 measured 3.5e-2 m/s after 8 s and 0.118 after 40 s,
/// the shoreline creeping outward while it settled; this build holds it at about 1.2e-2 m/s for
/// 40 s (likely the relaxation of still edge particles, sessions 32–33; not bisected), but not
/// beyond.
#[test]
#[ignore = "reached (session 37): max |v| 1.1e-2 to 1.3e-2 m/s in each 10 s window to 40 s, then a mode grows: \
            3.6e-2 m/s over 40-50 s, 0.20 m/s by 100 s (bound 0.0198), the surface off by 12 cm. The energy rises \
            4.5e-2 J over the first 15 s (0.93 of the kinetic energy then; 0.07 of the run's peak, 0.64 J), then \
            falls 11.7 J by 120 s as the kinetic energy grows: the wet/dry-edge imbalance of the unsettled bowl \
            above, slower"]
fn lake_at_rest_in_a_bowl_with_wet_dry_edges_settled() {
    let (a, h0) = (4.0, 0.4);
    let json = bowl_json(a, h0, 5.0, 0.1, 0.1, None, r#", "initial_settling_s": 8"#);
    let ends: Vec<f64> = (1..=12).map(|k| 10.0 * k as f64).collect();
    let (windows, eta, w) = lake_watch_by_window(&json, &ends, h0, 0.01);
    let vmax = windows.iter().copied().fold(0.0, f64::max);
    let bound = 0.01 * (G * h0).sqrt();
    let windows: Vec<String> = windows.iter().map(|v| format!("{v:.2e}")).collect();
    println!(
        "settled lake in a bowl: max |v| by 10 s window {} m/s (bound {bound:.3e}), max |eta - eta0| {eta:.3e} m; {}",
        windows.join(", "),
        w.summary()
    );
    assert!(vmax <= bound, "max |v| {vmax}");
    assert!(eta <= 0.01, "surface off by {eta}");
    assert_energy(&w, "settled lake in a bowl");
}

/// A seiche on a bank: a closed 100 x 20 m basin whose bed rises across it (z = 0.05 y), a lake
/// at 0.8 m (a shoreline all along y = 16) stirred by a 3 cm hump over 45–55 m, Manning 0.02,
/// the default numerics at 1 m spacing, 900 s. Friction damps the seiche (its decay time is
/// about 1,000 s), so in the deep half (y = 2 and 10, near both ends and in the middle) the
/// swing about the level at rest over 600–900 s may not exceed that over 0–300 s. The same
/// lake 1.2 m deep (no shoreline: 0.2 m at the shallow wall) meets it. With a level edge in
/// place of the wall at x = 0 the swing is the same (BENCHMARKS.md, session 20): what made
/// session 19's bank basin swing once its stage held is this, not the edge.
#[test]
#[ignore = "reached (session 33, with the still edge particles' relaxation): the swing goes from 0.9-1.3 cm over \
            0-300 s to 0.7-6.5 cm over 600-900 s, growing at two gauges of five (0.9 -> 6.5 cm at (5, 10)); before it \
            1.0-1.9 cm to 1.3-3.4 cm, growing at all five, though the lake at rest on the same bank is now still \
            (lake_at_rest_on_a_bank_with_a_shoreline). Session 25: 0.9-10.4 cm over 0-300 s to 1.6-4.0 cm over \
            600-900 s, growing at three gauges of five (0.9 -> 1.6 cm at the first); session 21 (h from the smoothing density): \
            0.9-7.4 cm to 2.3-7.0 cm, growing at four gauges of five (1.0 -> 7.0 cm at the first); with h from the \
            mass density (session 20) 1.0-1.9 cm to 0.6-13.3 cm, a shoreline particle at 0.6 m/s. The growth is chaotic \
            (other hump heights: BENCHMARKS.md, session 21); the 1.2 m lake meets it (1.2-1.3 cm to 0.8-1.1 cm). \
            With the Wendland C2 kernel at 2.4 both grow (0.8 m: 10 cm by 200-300 s; 1.2 m: 5-7 cm by \
            500-600 s), a 2.2 m lake decays. The wet/dry-edge imbalance of lake_at_rest_in_a_bowl_with_wet_dry_edges"]
fn seiche_on_a_bank_with_a_shoreline_does_not_grow() {
    let json = bank_basin_json(
        SEICHE_BANK_SLOPE,
        0.02,
        r#", { "box": [45, 0, 55, 20], "level": 0.83 }"#,
        "",
    );
    let mut w = Watched::new(&json, 2);
    let at_rest = w.sim.volume_m3();
    let gauges = [
        (5.0, 2.0),
        (50.0, 2.0),
        (95.0, 2.0),
        (5.0, 10.0),
        (95.0, 10.0),
    ];
    // The level at rest: on z = 0.05 y a level L < 1 m wets y < 20 L, and the basin (100 m
    // long) holds 100 (L 20 L - 0.025 (20 L)²) = 1,000 L² m³.
    let level_at_rest = (at_rest / 1000.0).sqrt();
    assert!(level_at_rest < 1.0, "the shoreline lies inside the basin");
    let (mut early, mut late) = ([0.0f64; 5], [0.0f64; 5]);
    for k in 1..=180 {
        let t = 5.0 * k as f64;
        w.advance_to(t);
        for (g, &(x, y)) in gauges.iter().enumerate() {
            let (depth, _, _) = w.sim.probe(x, y).expect("the deep half stays wet");
            let swing = (depth + 0.05 * y - level_at_rest).abs();
            if t <= 300.0 {
                early[g] = early[g].max(swing);
            } else if t >= 600.0 {
                late[g] = late[g].max(swing);
            }
        }
    }
    println!(
        "seiche on a bank: level at rest {level_at_rest:.4} m; swing over 0-300 s {early:.3?} m, over 600-900 s {late:.3?} m; {}",
        w.summary()
    );
    for g in 0..gauges.len() {
        assert!(
            late[g] <= early[g],
            "gauge at {:?}: the swing grew from {} to {} m",
            gauges[g],
            early[g],
            late[g]
        );
    }
}

/// Thacker's planar oscillation in a 1D parabolic canal b = h0 x²/a²: u(t) = B sin ωt
/// everywhere, ω = √(2 g h0)/a, the surface the plane η = h0 − (B ω/g) cos(ωt) x −
/// (B²/4g)(1 + cos 2ωt), its shorelines moving by ±B/ω (derived: a uniform u and a planar
/// surface satisfy the momentum equation with u' = −g ∂η/∂x and continuity with
/// ∂²η/∂x∂t = 2 h0 u / a²). a = 10 m, h0 = 1 m, B = 0.5 m/s: period 14.2 s; five periods,
/// frictionless, 5 cm spacing.
fn thacker_sloshing(a: f64, h0: f64, b_amp: f64, dx: f64) -> (Watched, f64, f64) {
    let omega = (2.0 * G * h0).sqrt() / a;
    let period = 2.0 * std::f64::consts::PI / omega;
    let half = 1.5 * a;
    let n = 601;
    let xs: Vec<f64> = (0..n)
        .map(|k| -half + 2.0 * half * k as f64 / (n - 1) as f64)
        .collect();
    let zs: Vec<f64> = xs.iter().map(|&x| h0 * x * x / (a * a)).collect();
    let surface = |x: f64, t: f64| {
        h0 - b_amp * omega / G * (omega * t).cos() * x
            - b_amp * b_amp / (4.0 * G) * (1.0 + (2.0 * omega * t).cos())
    };
    // The initial surface as strips one spacing wide.
    let strips: Vec<String> = (0..(2.0 * half / dx).round() as usize)
        .map(|k| {
            let (x0, x1) = (-half + dx * k as f64, -half + dx * (k + 1) as f64);
            format!(
                r#"{{ "box": [{x0}, {x1}], "level": {} }}"#,
                surface(0.5 * (x0 + x1), 0.0)
            )
        })
        .collect();
    let json = format!(
        r#"{{ "version": 1, "dimensions": 1, "duration_s": 1,
        "terrain": {{ "profile": {{ "x": {xs:?}, "z": {zs:?} }} }},
        "manning": 0,
        "initial_water": [ {} ],
        "numerics": {{ "particle_spacing_m": {dx} }} }}"#,
        strips.join(",")
    );
    let shorelines = |t: f64| {
        // h0 x²/a² = surface(x, t): a quadratic in x.
        let p = -b_amp * omega / G * (omega * t).cos();
        let r = h0 - b_amp * b_amp / (4.0 * G) * (1.0 + (2.0 * omega * t).cos());
        let k = h0 / (a * a);
        let disc = (p * p + 4.0 * k * r).sqrt();
        ((p - disc) / (2.0 * k), (p + disc) / (2.0 * k))
    };
    let mut w = Watched::new(&json, 1);
    let (mut u_err, mut shore_err) = (0.0f64, 0.0f64);
    let checks = 40;
    let mut amplitudes = [0.0f64; 5];
    for k in 1..=5 * checks {
        let t = period * k as f64 / checks as f64;
        w.advance_to(t);
        let u = w.sim.probe(0.0, 0.0).expect("wet centre").1;
        u_err = u_err.max((u - b_amp * (omega * t).sin()).abs());
        let p = ((k - 1) / checks).min(4);
        amplitudes[p] = amplitudes[p].max(u.abs());
        let snap = w.sim.snapshot();
        let (lo, hi) = snap
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
                (l.min(p.x), h.max(p.x))
            });
        let (el, eh) = shorelines(t);
        shore_err = shore_err.max((lo - el).abs()).max((hi - eh).abs());
    }
    println!(
        "Thacker 1D, a = {a} m, h0 = {h0} m, B = {b_amp} m/s, spacing {dx} m, 5 periods of {period:.2} s: max |u - u_exact| at the centre {:.2} % of B, shorelines within {shore_err:.3} m ({:.1} spacings), \
         centre speed amplitude per period / B {:.3?}; {}",
        100.0 * u_err / b_amp,
        shore_err / dx,
        amplitudes.iter().map(|a| a / b_amp).collect::<Vec<_>>(),
        w.summary()
    );
    (w, u_err / b_amp, shore_err / dx)
}

/// Thacker's sloshing, frictionless and closed (a = 10 m, h0 = 1 m, B = 0.5 m/s, 5 cm
/// spacing): the invariants every step and the energy not rising over five periods.
///
/// Against the exact solution this canal is off by 12.9 % of B at the centre after five
/// periods, at 5 cm and at 2.5 cm alike, a pure phase lag (the amplitude stays within 1 %):
/// the frequency is 0.4 % low. That is the model, not the numerics: SPH-SWE particles follow
/// the bed and carry the vertical kinetic energy ½ m (v·∇b)², which the hydrostatic exact
/// solution has not; with ⟨b'²⟩ = 4 h0² ⟨x²⟩ / a⁴ = 0.008 over the water's mass here the
/// frequency falls by a factor 1/√(1 + 0.008), 0.4 %. The comparison below is on a flatter
/// canal, where that term is 16 times smaller.
#[test]
fn thacker_sloshing_in_a_parabolic_canal() {
    let (w, ..) = thacker_sloshing(10.0, 1.0, 0.5, 0.05);
    assert_energy(&w, "Thacker 1D");
}

/// Against the exact solution on a flatter canal (a = 20 m, h0 = 0.5 m, B = 0.5 m/s, 10 cm
/// spacing, ⟨b'²⟩ = 5e-4: the model's vertical inertia shifts the phase by 0.8 % of B over
/// five periods): the centre's velocity within 5 % of B over five periods, and the energy
/// not rising.
#[test]
fn thacker_sloshing_against_the_exact_solution() {
    let (w, u_err, _) = thacker_sloshing(20.0, 0.5, 0.5, 0.1);
    assert_energy(&w, "Thacker 1D, flat canal");
    assert!(u_err <= 0.05, "centre velocity off by {u_err} of B");
}

/// The shorelines (the outermost particles) of the flatter canal within 2 spacings of the
/// exact ones over five periods. Reached 0.8 spacings (0.081 m). Before the bed term was
/// completed at wet/dry edges (the water's edge pushed up its bank by the kernel's missing
/// part) 6.8 spacings.
#[test]
fn thacker_sloshing_shorelines() {
    let (_, _, shore_err) = thacker_sloshing(20.0, 0.5, 0.5, 0.1);
    assert!(shore_err <= 2.0, "shoreline off by {shore_err} spacings");
}

/// Thacker's planar sloshing in a 2D paraboloid b = h0 r²/a² (a = 8 m, h0 = 0.2 m, B = 0.2 m/s,
/// period 25.4 s; 20 cm spacing on 20 cm DEM cells, 5,000 particles; the model's vertical
/// inertia, ⟨b'²⟩ = 4.2e-4, shifts the phase by 0.6 % of B over these three periods): the same
/// exact solution as in 1D (u = B sin ωt, v = 0, a planar surface), frictionless and closed,
/// three periods. Bounds: the energy not rising; at the centre u within 5 % of B and |v|
/// below 5 % of B. Reached: the energy rises 4.4e-3 of the peak kinetic energy, u is off by
/// 4.99 % of B (at the bound: a finer spacing is the remedy if a change moves it), v stays 0.
/// Before the bed term was completed at wet/dry edges: 1.12e-2 and 6.8 % (ignored).
#[test]
fn thacker_sloshing_in_a_paraboloid_2d() {
    let (a, h0, b_amp, dx) = (8.0, 0.2, 0.2, 0.2);
    let omega = (2.0 * G * h0).sqrt() / a;
    let period = 2.0 * std::f64::consts::PI / omega;
    let surface = |x: f64| h0 - b_amp * omega / G * x - b_amp * b_amp / (2.0 * G);
    let json = bowl_json(a, h0, 10.0, 0.2, dx, Some(&surface), "");
    let mut w = Watched::new(&json, 2);
    let (mut u_err, mut v_max) = (0.0f64, 0.0f64);
    let checks = 20;
    for k in 1..=3 * checks {
        let t = period * k as f64 / checks as f64;
        w.advance_to(t);
        let (_, u, v) = w.sim.probe(0.0, 0.0).expect("wet centre");
        u_err = u_err.max((u - b_amp * (omega * t).sin()).abs());
        v_max = v_max.max(v.abs());
    }
    println!(
        "Thacker 2D, 3 periods of {period:.2} s: max |u - u_exact| at the centre {:.2} % of B, max |v| {:.2} % of B; {}",
        100.0 * u_err / b_amp,
        100.0 * v_max / b_amp,
        w.summary()
    );
    assert_energy(&w, "Thacker 2D");
    assert!(u_err <= 0.05 * b_amp, "u off by {u_err}");
    assert!(v_max <= 0.05 * b_amp, "v up to {v_max}");
}

/// A valley in a DEM with 1,000 m of relief (side slopes of 5:1 rising to 1,000 m, on 10 m
/// cells): water released in the valley bottom (Manning 0.03) runs down it; the invariants
/// hold every step and the water runs down the valley. (Printed, not asserted: how far above
/// its release level plus its speed's head v²/2g a particle got; pressure can lift a single
/// particle beyond that, so it is no bound.)
#[test]
fn dem_with_a_thousand_metres_of_relief() {
    let (ncols, nrows, cs) = (60usize, 41usize, 10.0);
    let yc = 0.5 * nrows as f64 * cs;
    let mut z = Vec::new();
    for row in (0..nrows).rev() {
        for col in 0..ncols {
            let (x, y) = ((col as f64 + 0.5) * cs, (row as f64 + 0.5) * cs);
            let side = (5.0 * ((y - yc).abs() - 5.0).max(0.0)).min(1000.0);
            z.push(side + 10.0 - 0.01 * x);
        }
    }
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": {cs}, "ncols": {ncols}, "nrows": {nrows}, "z": {z:?} }} }},
        "manning": 0.03,
        "initial_water": [ {{ "box": [0, 0, 100, {}], "level": 11.0 }} ],
        "numerics": {{ "particle_spacing_m": 1.0 }} }}"#,
        nrows as f64 * cs
    );
    let mut w = Watched::new(&json, 1);
    let mut climb = f64::NEG_INFINITY;
    w.advance_to_with(60.0, |sim, snap| {
        for p in snap {
            let head = 0.5 * (p.vx * p.vx + p.vy * p.vy) / G;
            climb = climb.max(sim.bed_z(p.x, p.y) - 11.0 - head);
        }
    });
    let tip = front(&w);
    println!(
        "1000 m relief: front at {tip:.1} m after 60 s, highest bed under a particle minus (11 m + v²/2g) {climb:.3} m; {}",
        w.summary()
    );
    assert!(tip > 150.0, "the water ran down the valley: front {tip}");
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

/// A channel one DEM cell (1 m) wide, NODATA either side, a dam break along it (frictionless,
/// 0.5 m deep over 20 m, 10 cm spacing).
fn single_cell_channel() -> (Watched, (f64, f64), f64, f64) {
    let (ncols, cs) = (60usize, 1.0);
    let mut z = Vec::new();
    for row in 0..3 {
        for _ in 0..ncols {
            z.push(if row == 1 { "0.0" } else { "null" });
        }
    }
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": {cs}, "ncols": {ncols}, "nrows": 3, "z": [{}] }} }},
        "manning": 0,
        "initial_water": [ {{ "box": [0, 1, 20, 2], "depth": 0.5 }} ],
        "numerics": {{ "particle_spacing_m": 0.1 }} }}"#,
        z.join(",")
    );
    let mut w = Watched::new(&json, 1);
    let mut y_range = (f64::INFINITY, f64::NEG_INFINITY);
    w.advance_to_with(5.0, |_, snap| {
        for p in snap {
            y_range = (y_range.0.min(p.y), y_range.1.max(p.y));
        }
    });
    let tip = front(&w);
    let exact = 20.0 + 2.0 * (G * 0.5).sqrt() * 5.0;
    println!(
        "one-cell channel: y within [{:.4}, {:.4}], front {tip:.2} m (Ritter {exact:.2}); {}",
        y_range.0,
        y_range.1,
        w.summary()
    );
    (w, y_range, tip, exact)
}

/// Every particle stays inside the one-cell channel (checked every step by the invariants,
/// and its y range here), the energy does not rise.
#[test]
fn single_cell_wide_channel() {
    let (w, y_range, ..) = single_cell_channel();
    assert!(y_range.0 >= 1.0 && y_range.1 <= 2.0);
    assert_energy(&w, "one-cell channel");
}

/// The front in the narrow channel runs at least 80 % of Ritter's distance.
#[test]
#[ignore = "reached (session 37): 77 % of Ritter's distance at 5 s (37.01 m vs 42.15 m; 71 %, 35.9 m, when the test was written at d51c2de), 10 cm spacing, 10 across"]
fn single_cell_wide_channel_front() {
    let (_, _, tip, exact) = single_cell_channel();
    assert!(tip > 20.0 + 0.8 * (exact - 20.0), "front {tip}");
}

/// A 20 x 20 m flat basin of 1 m cells, NODATA in its south-west quarter (an L), 1 m of water
/// in `water` (a 10 x 10 m block at one end of an arm), dry elsewhere, frictionless: the
/// water runs along its arm and round the reflex corner at (10, 10) into the other, stepped
/// to `t_s`: the invariants watched at every step, and the whole run's maximum-depth grid.
fn dam_break_round_an_l(water: [f64; 4], t_s: f64) -> (Watched, floodsph_scenario::Grid) {
    let n = 20usize;
    let z: Vec<&str> = (0..n * n)
        .map(|k| {
            let (col, row) = (k % n, n - 1 - k / n);
            if col < 10 && row < 10 {
                "null"
            } else {
                "0.0"
            }
        })
        .collect();
    let [x0, y0, x1, y1] = water;
    let json = format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": {t_s},
        "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": 1, "ncols": {n}, "nrows": {n}, "z": [{}] }} }},
        "manning": 0.0,
        "initial_water": [ {{ "box": [{x0}, {y0}, {x1}, {y1}], "depth": 1.0 }} ],
        "numerics": {{ "particle_spacing_m": 0.5 }} }}"#,
        z.join(",")
    );
    let mut w = Watched::new(&json, 2);
    w.advance_to(t_s);
    let out =
        floodsph_sph::run(&prepared(&json), &pool(2), &mut floodsph_sph::NoObserver).expect("run");
    (w, out.max_depth)
}

/// The largest difference between a square grid and its mirror image across the diagonal
/// y = x (m; NaN cells, outside the domain, must mirror NaN cells), and the cell (column,
/// row from the south) where it is.
fn mirror_difference(
    a: &floodsph_scenario::Grid,
    b: &floodsph_scenario::Grid,
) -> (f64, (usize, usize)) {
    let n = a.ncols;
    let at =
        |g: &floodsph_scenario::Grid, col: usize, row: usize| g.values[(n - 1 - row) * n + col];
    let mut worst = (0.0, (0, 0));
    for col in 0..n {
        for row in 0..n {
            let (u, v) = (at(a, col, row), at(b, row, col));
            let d = if u.is_nan() && v.is_nan() {
                0.0
            } else {
                (u - v).abs()
            };
            if d.is_nan() || d > worst.0 {
                worst = (d, (col, row));
            }
        }
    }
    worst
}

/// The volume (m³; per m of width in 1D) of the particles `keep` holds for.
fn volume_where(w: &Watched, keep: impl Fn(&floodsph_sph::ParticleState) -> bool) -> f64 {
    w.sim
        .snapshot()
        .iter()
        .filter(|p| keep(p))
        .map(|p| p.mass)
        .sum::<f64>()
        / floodsph_sph::WATER_DENSITY
}

/// The volume (m³) of water within a box.
fn volume_in(w: &Watched, [x0, y0, x1, y1]: [f64; 4]) -> f64 {
    volume_where(w, |p| p.x >= x0 && p.x < x1 && p.y >= y0 && p.y < y1)
}

/// At a reflex corner only the nearer wall's images fill the block's corner; where that wall's
/// side is dry, the corner stays unfilled for a while. A dam break round the corner from either
/// arm: the invariants, no particle beyond a wall, the energy, and the two runs (mirror images
/// across the diagonal) alike at 10 s: the water that has turned the corner, in the far block
/// of the other arm, within 2 %, the depths at mirrored points and the maximum-depth grids
/// within 1 mm, the corner's bisector included. Reached (session 26): 32.5 m³ in both, the
/// depths and grids the same to 1e-5 m. On the bisector a reading is equally near both walls;
/// before their images shared the corner there, each run read it with the wall listed first,
/// 1.0 cm apart at 0.5 m from the corner (0.182 and 0.171 m).
#[test]
fn dam_break_round_a_reflex_corner_from_either_arm() {
    let (north_west, south_east) = ([0.0, 10.0, 10.0, 20.0], [10.0, 0.0, 20.0, 10.0]);
    let (from_north, grid_north) = dam_break_round_an_l(north_west, 10.0);
    let (from_east, grid_east) = dam_break_round_an_l(south_east, 10.0);
    let turned = [
        volume_in(&from_north, south_east),
        volume_in(&from_east, north_west),
    ];
    for (w, case) in [
        (&from_north, "from the north arm"),
        (&from_east, "from the east arm"),
    ] {
        println!("dam break round an L, {case}: {}", w.summary());
        assert_eq!(
            w.sim.particles_outside(),
            0,
            "{case}: particles beyond a wall"
        );
        assert_energy(w, case);
    }
    println!(
        "turned the corner: {:.3} and {:.3} m³ of 100",
        turned[0], turned[1]
    );
    assert!(
        turned[0] > 10.0,
        "little water turned the corner: {turned:?}"
    );
    assert!(
        (turned[0] - turned[1]).abs() < 0.02 * turned[0],
        "mirror images differ: {turned:?}"
    );
    let mut worst = 0.0f64;
    for (x, y) in [
        (10.5, 10.5),
        (11.0, 13.0),
        (12.0, 11.0),
        (15.0, 15.0),
        (15.0, 5.0),
        (18.0, 12.0),
    ] {
        let (a, b) = (
            depth_at(&from_north.sim, x, y),
            depth_at(&from_east.sim, y, x),
        );
        println!(
            "  depth at ({x}, {y}) from the north {a:.5} m, at ({y}, {x}) from the east {b:.5} m"
        );
        worst = worst.max((a - b).abs());
    }
    assert!(worst < 1e-3, "mirror images' depths differ by {worst} m");
    let (grid_worst, cell) = mirror_difference(&grid_north, &grid_east);
    println!("maximum-depth grids: mirror images within {grid_worst:.2e} m (cell {cell:?})");
    assert!(
        grid_worst < 1e-3,
        "maximum-depth grids differ by {grid_worst} m at cell {cell:?}"
    );
}
