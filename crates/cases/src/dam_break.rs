//! Exact solutions of the one-dimensional dam break on a flat, frictionless bed (CASES.md,
//! standard analytical cases): Ritter's on a dry bed, Stoker's on a wet bed (a rarefaction, a
//! plateau and a bore). Used by the solver's tests and by `floodsph bench suite`.

use crate::GRAVITY;

/// Ritter's dam break on a dry bed: depth at x, t (dam at x0, upstream depth h0).
pub fn ritter_depth(x: f64, t: f64, x0: f64, h0: f64) -> f64 {
    let c0 = (GRAVITY * h0).sqrt();
    let xi = (x - x0) / t;
    if xi <= -c0 {
        h0
    } else if xi >= 2.0 * c0 {
        0.0
    } else {
        (2.0 * c0 - xi).powi(2) / (9.0 * GRAVITY)
    }
}

/// Stoker's dam break on a wet bed: (depth, velocity) at x, t; upstream h_l, downstream h_r.
pub fn stoker(x: f64, t: f64, x0: f64, h_l: f64, h_r: f64) -> (f64, f64) {
    let (cl, cr) = ((GRAVITY * h_l).sqrt(), (GRAVITY * h_r).sqrt());
    // Plateau depth hm from u_m = 2 (cl - cm) and the shock relations, by bisection on cm.
    let shock = |cm: f64| {
        let hm = cm * cm / GRAVITY;
        let um = 2.0 * (cl - cm);
        // Mass across the bore moving at s into still water h_r.
        let s = hm * um / (hm - h_r);
        // Momentum across the bore, still water ahead.
        hm * um * (um - s) + 0.5 * GRAVITY * hm * hm - 0.5 * GRAVITY * h_r * h_r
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
    let hm = cm * cm / GRAVITY;
    let um = 2.0 * (cl - cm);
    let s = hm * um / (hm - h_r);
    let xi = (x - x0) / t;
    if xi <= -cl {
        (h_l, 0.0)
    } else if xi <= um - cm {
        let c = (2.0 * cl - xi) / 3.0;
        (c * c / GRAVITY, 2.0 * (xi + cl) / 3.0)
    } else if xi <= s {
        (hm, um)
    } else {
        (h_r, 0.0)
    }
}

/// Position of the Stoker bore at time t.
pub fn stoker_bore(t: f64, x0: f64, h_l: f64, h_r: f64) -> f64 {
    // The bore is where the exact depth drops from the plateau to h_r.
    let (mut lo, mut hi) = (x0, x0 + 10.0 * (GRAVITY * h_l).sqrt() * t);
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stoker_matches_the_published_figures() {
        let (h, u) = stoker(1200.0, 50.0, 1000.0, 10.0, 5.0);
        assert!(
            (h - 7.269).abs() < 2e-3 && (u - 2.920).abs() < 2e-3,
            "{h} {u}"
        );
        assert!((stoker_bore(50.0, 1000.0, 10.0, 5.0) - 1467.7).abs() < 0.2);
        let (h, u) = stoker(1200.0, 50.0, 1000.0, 10.0, 1.0);
        assert!(
            (h - 3.962).abs() < 2e-3 && (u - 7.341).abs() < 2e-3,
            "{h} {u}"
        );
        assert!((stoker_bore(50.0, 1000.0, 10.0, 1.0) - 1491.0).abs() < 0.2);
    }

    #[test]
    fn ritter_conserves_the_released_volume() {
        // The wave between x0 - c0 t and x0 + 2 c0 t holds the volume that left the reservoir.
        let (x0, h0, t) = (0.0, 1.0, 10.0);
        let c0 = (GRAVITY * h0).sqrt();
        let (a, b) = (x0 - c0 * t, x0 + 2.0 * c0 * t);
        let n = 100_000;
        let dx = (b - a) / n as f64;
        let v: f64 = (0..n)
            .map(|k| ritter_depth(a + (k as f64 + 0.5) * dx, t, x0, h0) * dx)
            .sum();
        // Mass conservation: the wave holds what the reservoir's h0 x c0 t held.
        assert!((v - h0 * (x0 - a)).abs() < 1e-6 * v, "{v}");
    }
}
