//! The narrow neighbour lists (built for 1.05 times the predicted smoothing length, redone
//! at the wide 1.2 when a particle outgrows them) give the same bits as wide lists. (The
//! set-up's lists are narrow in both runs: the reference switches to wide lists after it.)

mod common;
use common::*;

fn scenario(file: &str) -> String {
    let path = format!("{}/../../scenarios/{file}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn run(json: &str, t_end: f64, wide: bool) -> (Vec<floodsph_sph::ParticleState>, u64, u64) {
    let p = prepared(json);
    let pool = pool(2);
    let mut sim = floodsph_sph::Simulation::from_scenario(&p, &pool).unwrap();
    if wide {
        sim.always_wide_lists();
    }
    sim.advance_to(t_end, &pool).unwrap();
    (sim.snapshot(), sim.widened_steps(), sim.steps())
}

fn assert_same_bits(json: &str, t_end: f64) -> u64 {
    let (narrow, widened, steps) = run(json, t_end, false);
    let (wide, widened_wide, steps_wide) = run(json, t_end, true);
    assert_eq!(widened_wide, 0, "always-wide lists never widen");
    assert_eq!(steps, steps_wide);
    assert_eq!(narrow.len(), wide.len());
    for (a, b) in narrow.iter().zip(&wide) {
        assert_eq!(a.id, b.id);
        for (u, v) in [
            (a.x, b.x),
            (a.y, b.y),
            (a.vx, b.vx),
            (a.vy, b.vy),
            (a.depth, b.depth),
            (a.smoothing_length, b.smoothing_length),
        ] {
            assert_eq!(u.to_bits(), v.to_bits(), "particle {}", a.id);
        }
    }
    println!("{steps} steps, {widened} redone with wide lists");
    widened
}

#[test]
fn narrow_lists_give_the_wide_lists_bits_2d_dam_break_on_a_dry_slope() {
    // The README's example: two wet/dry fronts over a rough sloping bed, and walls. Since the
    // warm start follows ρ̃ on a parabola its smoothing lengths stay within the narrow lists
    // (before, 1 step of 323 was redone; a dam break onto a dry bed does not outgrow them
    // either): the redo is exercised in 2D by the open boundaries below.
    assert_same_bits(&scenario("example.json"), 10.0);
}

#[test]
fn narrow_lists_give_the_wide_lists_bits_1d_dam_break_onto_a_dry_bed() {
    // (The lake next to a step did this until the smoothed bed calmed it: no list outgrown.)
    let widened = assert_same_bits(&scenario("ritter_1d.json"), 10.0);
    assert!(widened > 0, "no step outgrew the narrow lists");
}

/// Open boundaries in 2D: an inflow onto a dry sloping bed, a level edge and a free edge, and
/// the artificial-viscosity stabilisation (its lists are not pruned by the gradient pass).
#[test]
fn narrow_lists_give_the_wide_lists_bits_with_open_boundaries() {
    for stabilization in ["lax_friedrichs_muscl", "artificial_viscosity"] {
        let json = format!(
            r#"{{"version":1,"dimensions":2,"duration_s":20,
            "terrain":{{"plane":{{"extent":[0,0,40,10],"z0":1.0,"slope_x":-0.01,"slope_y":0}}}},
            "manning":0.03,
            "initial_water":[{{"box":[30,0,40,10],"level":0.9}}],
            "boundaries":[{{"type":"inflow","segment":[[0,3],[0,7]],"discharge":[[0,0],[2,3.0]]}},
                {{"type":"level","segment":[[40,0],[40,5]],"level":[[0,0.9],[20,1.0]]}},
                {{"type":"free","segment":[[40,5],[40,10]]}}],
            "numerics":{{"particle_spacing_m":0.4,"stabilization":"{stabilization}"}}}}"#
        );
        let widened = assert_same_bits(&json, 20.0);
        // Here steps are redone (19 and 28 of 415 and 627): the redo is exercised.
        assert!(
            widened > 0,
            "{stabilization}: no step outgrew the narrow lists"
        );
    }
}
