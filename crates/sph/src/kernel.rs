//! The cubic-spline kernel with support 2h, in 1D and 2D.

/// Kernel of dimension `dim` (1 or 2).
#[derive(Debug, Clone, Copy)]
pub struct CubicSpline {
    dim: u8,
    sigma: f64,
}

impl CubicSpline {
    pub fn new(dim: u8) -> Self {
        let sigma = if dim == 1 {
            2.0 / 3.0
        } else {
            10.0 / (7.0 * std::f64::consts::PI)
        };
        CubicSpline { dim, sigma }
    }

    #[inline]
    fn norm(&self, h: f64) -> f64 {
        if self.dim == 1 {
            self.sigma / h
        } else {
            self.sigma / (h * h)
        }
    }

    /// W(r, h).
    #[inline]
    pub fn w(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        let f = if q <= 1.0 {
            1.0 - 1.5 * q * q + 0.75 * q * q * q
        } else if q < 2.0 {
            let t = 2.0 - q;
            0.25 * t * t * t
        } else {
            0.0
        };
        self.norm(h) * f
    }

    /// ∂W/∂r (r, h), negative inside the support (the reference for [`KernelAt`]).
    #[cfg(test)]
    pub fn dw_dr(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        let f = if q <= 1.0 {
            -3.0 * q + 2.25 * q * q
        } else if q < 2.0 {
            let t = 2.0 - q;
            -0.75 * t * t
        } else {
            0.0
        };
        self.norm(h) / h * f
    }

    /// W and ∂W/∂r together (one branch).
    #[cfg(test)]
    pub fn w_and_dw(&self, r: f64, h: f64) -> (f64, f64) {
        let q = r / h;
        let n = self.norm(h);
        if q <= 1.0 {
            (
                n * (1.0 - 1.5 * q * q + 0.75 * q * q * q),
                n / h * (-3.0 * q + 2.25 * q * q),
            )
        } else if q < 2.0 {
            let t = 2.0 - q;
            (n * 0.25 * t * t * t, n / h * (-0.75 * t * t))
        } else {
            (0.0, 0.0)
        }
    }
}

/// The kernel at one smoothing length, with its normalisations precomputed: pair loops then
/// multiply instead of divide.
#[derive(Debug, Clone, Copy)]
pub struct KernelAt {
    inv_h: f64,
    /// σ / h^D.
    w_norm: f64,
    /// σ / h^(D+1).
    dw_norm: f64,
}

impl CubicSpline {
    /// The kernel at smoothing length `h`.
    #[inline]
    pub fn at(&self, h: f64) -> KernelAt {
        let inv_h = 1.0 / h;
        let w_norm = if self.dim == 1 {
            self.sigma * inv_h
        } else {
            self.sigma * inv_h * inv_h
        };
        KernelAt {
            inv_h,
            w_norm,
            dw_norm: w_norm * inv_h,
        }
    }
}

impl KernelAt {
    /// W and ∂W/∂r at distance r (zero outside the support: W is +0 there, ∂W/∂r ±0, which
    /// leave a sum unchanged, so a pair loop needs no support test of its own: the outer piece
    /// is taken with 2 − q floored at 0). Each piece is the same expression as in
    /// [`CubicSpline::w`], so the same bits.
    ///
    /// (Selecting the piece without a branch, `std::hint::select_unpredictable`, removed half
    /// the simulated mispredictions of the pair loops but cost 6 % more instructions per step
    /// and measured slower: 2,314 against 2,188 CPU ns per particle-step.)
    #[inline(always)]
    pub fn w_and_dw(&self, r: f64) -> (f64, f64) {
        let q = r * self.inv_h;
        let t = (2.0 - q).max(0.0);
        let inner = (
            self.w_norm * (1.0 - q * q * (1.5 - 0.75 * q)),
            self.dw_norm * (q * (2.25 * q - 3.0)),
        );
        let outer = (
            self.w_norm * 0.25 * t * t * t,
            self.dw_norm * (-0.75 * t * t),
        );
        if q <= 1.0 {
            inner
        } else {
            outer
        }
    }

    /// ∂W/∂r / r at distance r > 0 (zero outside the support): the factor of x_ij in ∇W.
    #[inline(always)]
    pub fn dw_dr_over_r(&self, r: f64, inv_r: f64) -> f64 {
        gradient_factor(self.inv_h, self.dw_norm, r, inv_r)
    }

    /// 1 / h.
    #[inline(always)]
    pub fn inv_h(&self) -> f64 {
        self.inv_h
    }

    /// σ / h^(D+1), the normalisation of ∂W/∂r.
    #[inline(always)]
    pub fn dw_norm(&self) -> f64 {
        self.dw_norm
    }
}

/// ∂W/∂r / r at distance r > 0 from the two factors of [`KernelAt`] (1 / h and σ / h^(D+1)),
/// for pair loops that keep those factors per point instead of dividing by every neighbour's h.
/// Zero (±0) outside the support (see [`KernelAt::w_and_dw`]).
#[inline(always)]
pub fn gradient_factor(inv_h: f64, dw_norm: f64, r: f64, inv_r: f64) -> f64 {
    let q = r * inv_h;
    let t = (2.0 - q).max(0.0);
    let inner = q * (2.25 * q - 3.0);
    let outer = -0.75 * t * t;
    let f = if q <= 1.0 { inner } else { outer };
    dw_norm * f * inv_r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn integrate(dim: u8) -> f64 {
        let k = CubicSpline::new(dim);
        let h = 0.7;
        let n = 4000;
        let dr = 2.0 * h / n as f64;
        (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                let shell = if dim == 1 {
                    2.0
                } else {
                    2.0 * std::f64::consts::PI * r
                };
                k.w(r, h) * shell * dr
            })
            .sum()
    }

    #[test]
    fn normalised_in_1d_and_2d() {
        assert!((integrate(1) - 1.0).abs() < 1e-6);
        assert!((integrate(2) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        for dim in [1, 2] {
            let k = CubicSpline::new(dim);
            for r in [0.1, 0.5, 0.99, 1.01, 1.5, 1.9] {
                let e = 1e-6;
                let fd = (k.w(r + e, 1.0) - k.w(r - e, 1.0)) / (2.0 * e);
                assert!((fd - k.dw_dr(r, 1.0)).abs() < 1e-6, "dim {dim} r {r}");
                let (w, dw) = k.w_and_dw(r, 1.0);
                assert!((w - k.w(r, 1.0)).abs() < 1e-15 && (dw - k.dw_dr(r, 1.0)).abs() < 1e-15);
                for h in [0.37, 1.0, 2.9] {
                    let at = k.at(h);
                    let (w, dw) = at.w_and_dw(r * h);
                    let scale = k.w(0.0, h);
                    assert!(
                        (w - k.w(r * h, h)).abs() < 1e-14 * scale,
                        "dim {dim} r {r} h {h}"
                    );
                    assert!((dw - k.dw_dr(r * h, h)).abs() < 1e-14 * scale / h);
                    let f = at.dw_dr_over_r(r * h, 1.0 / (r * h));
                    assert!((f - k.dw_dr(r * h, h) / (r * h)).abs() < 1e-14 * scale / (h * h * r));
                }
            }
        }
    }
}
