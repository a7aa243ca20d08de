//! Exact steady flow over the Goutal & Maurel bump (CASES.md): a 25 m frictionless channel with
//! the bed b = 0.2 − 0.05 (x − 10)² for 8 < x < 12, discharge q per unit width.
//!
//! Written here because `floodsph_cases::bump` (planned by the hard-cases work) was not there
//! when the suite needed it; the lead may replace this module by that one when both are merged.
//!
//! Along a smooth steady profile the specific energy plus the bed is constant (Bernoulli):
//! h + q²/(2 g h²) + b = H. Subcritical: H from the downstream depth, the subcritical root
//! everywhere. Transcritical: critical depth on the crest fixes H; subcritical upstream,
//! supercritical downstream. With a jump: the transcritical profile up to the jump, where the
//! supercritical depth's conjugate (Rankine–Hugoniot: h₂ = h₁ (√(1 + 8 Fr₁²) − 1)/2) meets the
//! subcritical profile from the downstream depth.

use floodsph_cases::GRAVITY;

pub const LENGTH_M: f64 = 25.0;
pub const CREST_X_M: f64 = 10.0;
pub const CREST_M: f64 = 0.2;

/// The bed elevation (m).
pub fn bed(x: f64) -> f64 {
    if x > 8.0 && x < 12.0 {
        CREST_M - 0.05 * (x - CREST_X_M).powi(2)
    } else {
        0.0
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BumpFlow {
    /// Subcritical everywhere; downstream depth given.
    Subcritical { q: f64, downstream_depth_m: f64 },
    /// Critical on the crest, supercritical to the outlet (free outflow).
    Transcritical { q: f64 },
    /// Critical on the crest, then a hydraulic jump to the subcritical downstream depth.
    Jump { q: f64, downstream_depth_m: f64 },
}

/// Critical depth (q²/g)^(1/3).
pub fn critical_depth(q: f64) -> f64 {
    (q * q / GRAVITY).cbrt()
}

fn specific_energy(h: f64, q: f64) -> f64 {
    h + q * q / (2.0 * GRAVITY * h * h)
}

/// The depth with specific energy `e` on the subcritical (`sub`) or supercritical branch, by
/// bisection (the critical depth when `e` is at or below the minimum).
fn depth_for_energy(e: f64, q: f64, sub: bool) -> f64 {
    let hc = critical_depth(q);
    if e <= specific_energy(hc, q) {
        return hc;
    }
    let (mut lo, mut hi) = if sub { (hc, e) } else { (1e-9 * hc, hc) };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        // Subcritical branch: E grows with h; supercritical: E falls with h.
        let above = specific_energy(mid, q) > e;
        if above == sub {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The conjugate depth after a jump from `h1` (Rankine–Hugoniot for a stationary jump).
pub fn conjugate_depth(h1: f64, q: f64) -> f64 {
    let fr2 = q * q / (GRAVITY * h1.powi(3));
    0.5 * h1 * ((1.0 + 8.0 * fr2).sqrt() - 1.0)
}

impl BumpFlow {
    pub fn q(&self) -> f64 {
        match *self {
            BumpFlow::Subcritical { q, .. }
            | BumpFlow::Transcritical { q }
            | BumpFlow::Jump { q, .. } => q,
        }
    }

    /// Where the jump stands (m), for [`BumpFlow::Jump`].
    pub fn jump_x_m(&self) -> Option<f64> {
        let BumpFlow::Jump {
            q,
            downstream_depth_m,
        } = *self
        else {
            return None;
        };
        let h_crit = 1.5 * critical_depth(q) + CREST_M;
        let h_down = specific_energy(downstream_depth_m, q);
        // mismatch(x) = conjugate of the supercritical depth − the subcritical depth there.
        let mismatch = |x: f64| {
            let h1 = depth_for_energy(h_crit - bed(x), q, false);
            let h2 = depth_for_energy(h_down - bed(x), q, true);
            conjugate_depth(h1, q) - h2
        };
        let (mut lo, mut hi) = (CREST_X_M, LENGTH_M);
        if mismatch(lo) * mismatch(hi) > 0.0 {
            return None;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mismatch(lo) * mismatch(mid) <= 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// The exact steady depth at x (m).
    pub fn depth(&self, x: f64) -> f64 {
        let q = self.q();
        match *self {
            BumpFlow::Subcritical {
                downstream_depth_m, ..
            } => depth_for_energy(specific_energy(downstream_depth_m, q) - bed(x), q, true),
            BumpFlow::Transcritical { .. } => {
                let h = 1.5 * critical_depth(q) + CREST_M;
                depth_for_energy(h - bed(x), q, x < CREST_X_M)
            }
            BumpFlow::Jump {
                downstream_depth_m, ..
            } => {
                let h = 1.5 * critical_depth(q) + CREST_M;
                let jump = self.jump_x_m().unwrap_or(LENGTH_M);
                if x < CREST_X_M {
                    depth_for_energy(h - bed(x), q, true)
                } else if x < jump {
                    depth_for_energy(h - bed(x), q, false)
                } else {
                    depth_for_energy(specific_energy(downstream_depth_m, q) - bed(x), q, true)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bernoulli_holds_along_the_smooth_profiles() {
        for flow in [
            BumpFlow::Subcritical {
                q: 4.42,
                downstream_depth_m: 2.0,
            },
            BumpFlow::Transcritical { q: 1.53 },
        ] {
            let q = flow.q();
            let h0 = specific_energy(flow.depth(0.0), q);
            for k in 0..=250 {
                let x = 0.1 * k as f64;
                let e = specific_energy(flow.depth(x), q) + bed(x);
                assert!((e - h0).abs() < 1e-9, "{flow:?} at {x}: {e} vs {h0}");
            }
        }
    }

    #[test]
    fn transcritical_is_critical_on_the_crest_and_supercritical_after() {
        let flow = BumpFlow::Transcritical { q: 1.53 };
        let hc = critical_depth(1.53);
        assert!((flow.depth(CREST_X_M) - hc).abs() < 1e-6);
        assert!(flow.depth(9.0) > hc && flow.depth(11.0) < hc);
    }

    #[test]
    fn the_jump_conserves_momentum_and_stands_downstream_of_the_crest() {
        let q = 0.18;
        let flow = BumpFlow::Jump {
            q,
            downstream_depth_m: 0.33,
        };
        let x = flow.jump_x_m().expect("a jump");
        // The published solution puts it at about 11.7 m.
        assert!(x > 11.0 && x < 12.5, "jump at {x}");
        // Probe within 1e-9 m of the jump: the bed slope changes momentum by ~0.4 per m there.
        let (h1, h2) = (flow.depth(x - 1e-9), flow.depth(x + 1e-9));
        let momentum = |h: f64| q * q / h + 0.5 * GRAVITY * h * h;
        assert!(
            (momentum(h1) - momentum(h2)).abs() < 1e-6 * momentum(h2),
            "jump at {x}: h1 {h1} h2 {h2}"
        );
        assert!((flow.depth(LENGTH_M) - 0.33).abs() < 1e-9);
    }
}
