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

/// Ritter's dam break on a dry bed: depth at x, t (dam at x0, upstream depth h0).
pub fn ritter_depth(x: f64, t: f64, x0: f64, h0: f64) -> f64 {
    let c0 = (G * h0).sqrt();
    let xi = (x - x0) / t;
    if xi <= -c0 {
        h0
    } else if xi >= 2.0 * c0 {
        0.0
    } else {
        (2.0 * c0 - xi).powi(2) / (9.0 * G)
    }
}

/// Stoker's dam break on a wet bed: (depth, velocity) at x, t; upstream h_l, downstream h_r.
pub fn stoker(x: f64, t: f64, x0: f64, h_l: f64, h_r: f64) -> (f64, f64) {
    let (cl, cr) = ((G * h_l).sqrt(), (G * h_r).sqrt());
    // Plateau depth hm from u_m = 2 (cl - cm) and the shock relations, by bisection on cm.
    let shock = |cm: f64| {
        let hm = cm * cm / G;
        let um = 2.0 * (cl - cm);
        // Mass and momentum across the bore moving at s into still water h_r.
        let s = hm * um / (hm - h_r);
        // Momentum: hm um (um - s) + g hm²/2 = g h_r²/2 - 0 ... with still water ahead.
        hm * um * (um - s) + 0.5 * G * hm * hm - 0.5 * G * h_r * h_r
    };
    let (mut lo, mut hi) = (cr * (1.0 + 1e-12), cl);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if shock(lo) * shock(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let cm = 0.5 * (lo + hi);
    let hm = cm * cm / G;
    let um = 2.0 * (cl - cm);
    let s = hm * um / (hm - h_r);
    let xi = (x - x0) / t;
    if xi <= -cl {
        (h_l, 0.0)
    } else if xi <= um - cm {
        let c = (2.0 * cl - xi) / 3.0;
        (c * c / G, 2.0 * (xi + cl) / 3.0)
    } else if xi <= s {
        (hm, um)
    } else {
        (h_r, 0.0)
    }
}

/// Position of the Stoker bore at time t.
pub fn stoker_bore(t: f64, x0: f64, h_l: f64, h_r: f64) -> f64 {
    // The bore is where the exact depth drops from the plateau to h_r.
    let (mut lo, mut hi) = (x0, x0 + 10.0 * (G * h_l).sqrt() * t);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if stoker(mid, t, x0, h_l, h_r).0 > h_r * (1.0 + 1e-9) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
