//! Exact steady frictionless flow over a bump (Goutal & Maurel's test, CASES.md): a 25 m channel,
//! bed b = 0.2 − 0.05 (x − 10)² for 8 < x < 12 and 0 elsewhere, per unit width q.
//!
//! Without friction the steady equations say q is uniform and the Bernoulli head
//! H = d + q²/(2 g d²) + b is constant along every smooth stretch. Which root of that cubic holds
//! where, and whether H changes at a jump, decides the regime:
//! - **subcritical**: the downstream depth's head H_d = d_d + q²/(2 g d_d²) is at least the head
//!   that makes the flow critical at the crest, H_c = b_max + 3/2 d_c (d_c = (q²/g)^(1/3)); the
//!   subcritical root with H_d holds everywhere.
//! - **transcritical** (choked): H_d < H_c (or no downstream depth, a free outflow): the flow is
//!   critical at the crest, subcritical upstream with head H_c and supercritical downstream of it.
//! - **with a jump**: choked, and the downstream depth is subcritical: the supercritical stream
//!   from the crest jumps to the subcritical root with head H_d where the momentum flux
//!   M = q²/d + g d²/2 of both is the same (Rankine–Hugoniot for a standing jump on a smooth bed:
//!   mass q and M are continuous, the head is lost in the jump).

use crate::GRAVITY;

/// The channel's length (m).
pub const LENGTH_M: f64 = 25.0;
/// The crest's position and height (m).
pub const CREST_X_M: f64 = 10.0;
pub const CREST_Z_M: f64 = 0.2;

/// Bed elevation of Goutal & Maurel's bump (m).
pub fn bed_z(x: f64) -> f64 {
    if x > 8.0 && x < 12.0 {
        CREST_Z_M - 0.05 * (x - CREST_X_M).powi(2)
    } else {
        0.0
    }
}

/// The flow regime the exact solution has.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Regime {
    Subcritical,
    Transcritical,
    /// A standing hydraulic jump at this x (m).
    Jump {
        x_m: f64,
    },
}

/// The exact steady state over the bump for a discharge per unit width.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BumpFlow {
    /// Discharge per unit width (m²/s).
    pub q: f64,
    pub regime: Regime,
    /// Bernoulli head upstream of the crest (or everywhere, subcritical) (m).
    pub head_upstream_m: f64,
    /// Head downstream of the jump (m); equal to the upstream head without one.
    pub head_downstream_m: f64,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BumpError {
    #[error("the discharge must be positive, got {0}")]
    Discharge(f64),
    #[error("the downstream depth must be positive, got {0}")]
    Depth(f64),
    #[error("the jump would stand beyond the bump (at the outlet): {0}")]
    JumpOutside(String),
}

/// Critical depth (q²/g)^(1/3) (m).
pub fn critical_depth(q: f64) -> f64 {
    (q * q / GRAVITY).cbrt()
}

/// Bernoulli head of depth `d` on bed `b` (m).
pub fn head(q: f64, d: f64, b: f64) -> f64 {
    d + q * q / (2.0 * GRAVITY * d * d) + b
}

/// Momentum flux per unit width and ρ: q²/d + g d²/2 (m³/s²).
pub fn momentum_flux(q: f64, d: f64) -> f64 {
    q * q / d + 0.5 * GRAVITY * d * d
}

/// The root of d + q²/(2 g d²) = specific_energy on the chosen branch (`None` when the energy is
/// below the critical minimum 3/2 d_c). Bisection: the specific energy is monotonic on each
/// side of d_c.
pub fn depth_for_energy(q: f64, specific_energy: f64, subcritical: bool) -> Option<f64> {
    let dc = critical_depth(q);
    let e = |d: f64| d + q * q / (2.0 * GRAVITY * d * d);
    if specific_energy < e(dc) * (1.0 - 1e-14) {
        return None;
    }
    // Subcritical: E rises from E(dc) to ∞ on [dc, E]; supercritical: E falls on (0, dc].
    let (mut lo, mut hi) = if subcritical {
        (dc, specific_energy.max(dc))
    } else {
        (dc * 1e-6, dc)
    };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let above = e(mid) > specific_energy;
        // Subcritical: too deep when above; supercritical: too shallow when above.
        if above == subcritical {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

impl BumpFlow {
    /// The exact steady state for `q` (m²/s) with a downstream depth held at the outlet
    /// (`Some(d)`), or a free outflow (`None`: the supercritical stream leaves).
    pub fn new(q: f64, downstream_depth_m: Option<f64>) -> Result<BumpFlow, BumpError> {
        if !(q > 0.0 && q.is_finite()) {
            return Err(BumpError::Discharge(q));
        }
        let dc = critical_depth(q);
        let critical_head = CREST_Z_M + 1.5 * dc;
        let Some(dd) = downstream_depth_m else {
            return Ok(BumpFlow {
                q,
                regime: Regime::Transcritical,
                head_upstream_m: critical_head,
                head_downstream_m: critical_head,
            });
        };
        if !(dd > 0.0 && dd.is_finite()) {
            return Err(BumpError::Depth(dd));
        }
        let downstream_head = head(q, dd, bed_z(LENGTH_M));
        if downstream_head >= critical_head {
            return Ok(BumpFlow {
                q,
                regime: Regime::Subcritical,
                head_upstream_m: downstream_head,
                head_downstream_m: downstream_head,
            });
        }
        if dd <= dc {
            // A supercritical outlet depth cannot hold the stream back: it leaves freely.
            return Ok(BumpFlow {
                q,
                regime: Regime::Transcritical,
                head_upstream_m: critical_head,
                head_downstream_m: critical_head,
            });
        }
        // The jump: where M(supercritical) = M(subcritical), downstream of the crest. The
        // supercritical M grows away from the crest and the subcritical one falls (its depth
        // rises as the bed falls), so the difference changes sign once.
        let flow = BumpFlow {
            q,
            regime: Regime::Transcritical,
            head_upstream_m: critical_head,
            head_downstream_m: downstream_head,
        };
        let gap = |x: f64| -> Option<f64> {
            let b = bed_z(x);
            let sup = depth_for_energy(q, critical_head - b, false)?;
            let sub = depth_for_energy(q, downstream_head - b, true)?;
            Some(momentum_flux(q, sup) - momentum_flux(q, sub))
        };
        // Where the subcritical branch starts to exist (downstream of the crest): its M is at
        // its minimum there, below the supercritical one.
        let (mut lo, mut hi) = (CREST_X_M, 12.0);
        if gap(hi).is_some_and(|g| g > 0.0) {
            return Err(BumpError::JumpOutside(format!(
                "q {q} m²/s, downstream depth {dd} m"
            )));
        }
        let mut start = (CREST_X_M, 12.0);
        for _ in 0..200 {
            let mid = 0.5 * (start.0 + start.1);
            if gap(mid).is_some() {
                start.1 = mid;
            } else {
                start.0 = mid;
            }
        }
        lo = lo.max(start.1);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            match gap(mid) {
                Some(g) if g <= 0.0 => hi = mid,
                _ => lo = mid,
            }
        }
        Ok(BumpFlow {
            regime: Regime::Jump {
                x_m: 0.5 * (lo + hi),
            },
            ..flow
        })
    }

    /// Exact depth at x (m).
    pub fn depth_at(&self, x: f64) -> f64 {
        let b = bed_z(x);
        let root = |head: f64, subcritical: bool| {
            // On the crest the choked flow is exactly critical (round-off may put E a hair
            // below its minimum).
            depth_for_energy(self.q, head - b, subcritical).unwrap_or(critical_depth(self.q))
        };
        match self.regime {
            Regime::Subcritical => root(self.head_upstream_m, true),
            Regime::Transcritical => root(self.head_upstream_m, x <= CREST_X_M),
            Regime::Jump { x_m } => {
                if x <= CREST_X_M {
                    root(self.head_upstream_m, true)
                } else if x < x_m {
                    root(self.head_upstream_m, false)
                } else {
                    root(self.head_downstream_m, true)
                }
            }
        }
    }

    /// Exact velocity q / d at x (m/s).
    pub fn velocity_at(&self, x: f64) -> f64 {
        self.q / self.depth_at(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_head_is_uniform_on_smooth_stretches() {
        for (q, dd) in [(4.42, Some(2.0)), (1.53, None), (0.18, Some(0.33))] {
            let flow = BumpFlow::new(q, dd).unwrap();
            let jump = match flow.regime {
                Regime::Jump { x_m } => x_m,
                _ => f64::INFINITY,
            };
            for k in 0..=250 {
                let x = 0.1 * k as f64;
                let d = flow.depth_at(x);
                let expected = if x < jump {
                    flow.head_upstream_m
                } else {
                    flow.head_downstream_m
                };
                let h = head(q, d, bed_z(x));
                assert!(
                    (h - expected).abs() < 1e-9,
                    "q {q} x {x}: head {h} vs {expected}"
                );
            }
            if let Some(dd) = dd {
                if flow.regime != Regime::Transcritical {
                    assert!((flow.depth_at(LENGTH_M) - dd).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn regimes_of_the_three_goutal_maurel_cases() {
        assert_eq!(
            BumpFlow::new(4.42, Some(2.0)).unwrap().regime,
            Regime::Subcritical
        );
        assert_eq!(
            BumpFlow::new(1.53, None).unwrap().regime,
            Regime::Transcritical
        );
        assert!(matches!(
            BumpFlow::new(0.18, Some(0.33)).unwrap().regime,
            Regime::Jump { .. }
        ));
    }

    #[test]
    fn choked_flow_is_critical_at_the_crest() {
        for (q, dd) in [(1.53, None), (0.18, Some(0.33))] {
            let flow = BumpFlow::new(q, dd).unwrap();
            let dc = critical_depth(q);
            assert!((flow.depth_at(CREST_X_M) - dc).abs() < 1e-6 * dc);
            // Subcritical just upstream, supercritical just downstream.
            assert!(flow.depth_at(CREST_X_M - 0.1) > dc);
            assert!(flow.depth_at(CREST_X_M + 0.1) < dc);
        }
    }

    #[test]
    fn the_jump_conserves_mass_and_momentum_and_loses_head() {
        let q = 0.18;
        let flow = BumpFlow::new(q, Some(0.33)).unwrap();
        let Regime::Jump { x_m } = flow.regime else {
            panic!("no jump")
        };
        // The literature puts it at x ≈ 11.66 m.
        assert!((x_m - 11.665).abs() < 0.01, "jump at {x_m}");
        let (d1, d2) = (flow.depth_at(x_m - 1e-9), flow.depth_at(x_m + 1e-9));
        assert!(d1 < critical_depth(q) && d2 > critical_depth(q));
        let (m1, m2) = (momentum_flux(q, d1), momentum_flux(q, d2));
        assert!((m1 - m2).abs() < 1e-6 * m1, "{m1} {m2}");
        // The conjugate-depth relation d2 = d1 (√(1 + 8 Fr1²) − 1) / 2.
        let fr1 = q / (d1 * (GRAVITY * d1).sqrt());
        let d2_conjugate = 0.5 * d1 * ((1.0 + 8.0 * fr1 * fr1).sqrt() - 1.0);
        assert!((d2 - d2_conjugate).abs() < 1e-6, "{d2} {d2_conjugate}");
        assert!(flow.head_downstream_m < flow.head_upstream_m);
    }

    #[test]
    fn bad_input_is_refused() {
        assert!(BumpFlow::new(0.0, None).is_err());
        assert!(BumpFlow::new(0.18, Some(-1.0)).is_err());
    }
}
