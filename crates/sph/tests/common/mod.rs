//! Helpers shared by the solver's physics tests.
#![allow(dead_code)]

pub mod invariants;

use floodsph_scenario::{prepare, FileAccess, Prepared};
use floodsph_sph::Simulation;

pub fn prepared(json: &str) -> Prepared {
    let scenario =
        floodsph_scenario::parse(json).unwrap_or_else(|e| panic!("test scenario invalid: {e}"));
    prepare(&scenario, FileAccess::Denied).unwrap_or_else(|e| panic!("test scenario invalid: {e}"))
}

pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
}

pub fn simulate(json: &str, t_end: f64, threads: usize) -> Simulation {
    let p = prepared(json);
    let pool = pool(threads);
    let mut sim = Simulation::from_scenario(&p, &pool).unwrap();
    sim.advance_to(t_end, &pool).unwrap();
    sim
}

/// Mean of |f(x) - g(x)| over [a, b], by the midpoint rule on `samples` points.
pub fn l1(a: f64, b: f64, samples: usize, f: impl Fn(f64) -> f64, g: impl Fn(f64) -> f64) -> f64 {
    let dx = (b - a) / samples as f64;
    (0..samples)
        .map(|k| {
            let x = a + (k as f64 + 0.5) * dx;
            (f(x) - g(x)).abs()
        })
        .sum::<f64>()
        / samples as f64
}

/// Interpolated depth (0 where dry).
pub fn depth_at(sim: &Simulation, x: f64, y: f64) -> f64 {
    sim.probe(x, y).map_or(0.0, |(d, _, _)| d)
}

pub const G: f64 = 9.81;

// The exact dam breaks live with the other reference solutions (floodsph-cases).
#[allow(unused_imports)]
pub use floodsph_cases::dam_break::{ritter_depth, stoker, stoker_bore};
