//! The smoothing kernels, support 2h, in 1D and 2D: the cubic spline (the default, as in
//! SWE-SPHysics) and the Wendland C2 kernel (`numerics.kernel`).
//!
//! Why two: at the wide supports some scenes need (smoothing ratios of 1.6 and more) the cubic
//! spline's gradient vanishes near r = 2h/3 and its particles pair up: a regular lattice breaks
//! up even at rest (a closed basin at 1.6 within 1,000 s). The Wendland C2 kernel's Fourier
//! transform is positive, so it has no pairing instability at any support (Dehnen & Aly 2012),
//! and the water keeps an even arrangement. That is what a 2D level edge's trail needs in a long
//! M1 run (BENCHMARKS.md, session 16).

use crate::lanes::positive;
use floodsph_scenario::KernelShape;
use wide::f64x4;

/// Kernel of dimension `dim` (1 or 2).
#[derive(Debug, Clone, Copy)]
pub struct Kernel {
    dim: u8,
    sigma: f64,
    shape: Shape,
    /// See [`Kernel::half_cut_centroid`]: integrated once, here.
    half_cut_centroid: f64,
}

/// The kernel's shape and dimension in one (each has its own polynomial).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    CubicSpline,
    Wendland1d,
    Wendland2d,
}

impl Kernel {
    pub fn new(dim: u8, shape: KernelShape) -> Self {
        let (shape, sigma) = match (shape, dim) {
            (KernelShape::CubicSpline, 1) => (Shape::CubicSpline, 2.0 / 3.0),
            (KernelShape::CubicSpline, _) => {
                (Shape::CubicSpline, 10.0 / (7.0 * std::f64::consts::PI))
            }
            (KernelShape::WendlandC2, 1) => (Shape::Wendland1d, 5.0 / 8.0),
            (KernelShape::WendlandC2, _) => (Shape::Wendland2d, 7.0 / (4.0 * std::f64::consts::PI)),
        };
        let mut kernel = Kernel {
            dim,
            sigma,
            shape,
            half_cut_centroid: 0.75,
        };
        if shape != Shape::CubicSpline {
            kernel.half_cut_centroid = kernel.integrate_half_cut_centroid();
        }
        kernel
    }

    /// The cubic spline (the default kernel).
    #[cfg(test)]
    pub fn cubic_spline(dim: u8) -> Self {
        Kernel::new(dim, KernelShape::CubicSpline)
    }

    #[inline]
    pub fn shape(&self) -> Shape {
        self.shape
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
        let f = match self.shape {
            Shape::CubicSpline => {
                if q <= 1.0 {
                    1.0 - 1.5 * q * q + 0.75 * q * q * q
                } else if q < 2.0 {
                    let t = 2.0 - q;
                    0.25 * t * t * t
                } else {
                    0.0
                }
            }
            Shape::Wendland1d => {
                let t = (1.0 - 0.5 * q).max(0.0);
                t * t * t * (1.5 * q + 1.0)
            }
            Shape::Wendland2d => {
                let t = (1.0 - 0.5 * q).max(0.0);
                t * t * t * t * (2.0 * q + 1.0)
            }
        };
        self.norm(h) * f
    }

    /// ∂W/∂r (r, h), negative inside the support (the reference for [`KernelAt`]).
    #[cfg(test)]
    pub fn dw_dr(&self, r: f64, h: f64) -> f64 {
        let q = r / h;
        let f = match self.shape {
            Shape::CubicSpline => {
                if q <= 1.0 {
                    -3.0 * q + 2.25 * q * q
                } else if q < 2.0 {
                    let t = 2.0 - q;
                    -0.75 * t * t
                } else {
                    0.0
                }
            }
            Shape::Wendland1d => {
                let t = (1.0 - 0.5 * q).max(0.0);
                -3.0 * q * t * t
            }
            Shape::Wendland2d => {
                let t = (1.0 - 0.5 * q).max(0.0);
                -5.0 * q * t * t * t
            }
        };
        self.norm(h) / h * f
    }

    /// Where dry ground cuts a point's kernel off along a straight edge through it, the
    /// distance (in units of h) at which the force pass puts the missing ground: the centroid
    /// of the missing half weighted by the kernel gradient's component across the edge (what
    /// that half would push with). 1D: ∫ q |W'| dq / ∫ |W'| dq over [0, 2]; 2D:
    /// (π/4) ∫ q² |W'| dq / ∫ q |W'| dq. The cubic spline's is 0.75 in 1D and 0.73 in 2D, and
    /// kept at 0.75 for both (as it always was); the Wendland kernel's, 0.80 and 0.67, is
    /// integrated.
    #[inline]
    pub fn half_cut_centroid(&self) -> f64 {
        self.half_cut_centroid
    }

    fn integrate_half_cut_centroid(&self) -> f64 {
        let samples = 20_000;
        let (mut moment, mut weight) = (0.0, 0.0);
        for k in 0..samples {
            let q = 2.0 * (k as f64 + 0.5) / samples as f64;
            let g = self.dw_dr_unit(q).abs();
            let shell = if self.dim == 1 { 1.0 } else { q };
            moment += q * g * shell;
            weight += g * shell;
        }
        let angular = if self.dim == 1 {
            1.0
        } else {
            std::f64::consts::FRAC_PI_4
        };
        angular * moment / weight
    }

    /// ∂W/∂r at h = 1.
    fn dw_dr_unit(&self, q: f64) -> f64 {
        self.at(1.0).w_and_dw(q).1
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
    shape: Shape,
}

impl Kernel {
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
            shape: self.shape,
        }
    }
}

impl KernelAt {
    /// W and ∂W/∂r at distance r (zero outside the support: W is +0 there, ∂W/∂r ±0, which
    /// leave a sum unchanged, so a pair loop needs no support test of its own: the outer piece
    /// is taken with 2 − q floored at 0). Each piece is the same expression as in
    /// [`Kernel::w`], so the same bits.
    ///
    /// (Selecting the cubic spline's piece without a branch, `std::hint::select_unpredictable`,
    /// removed half the simulated mispredictions of the pair loops but cost 6 % more
    /// instructions per step and measured slower: 2,314 against 2,188 CPU ns per particle-step.
    /// The shape's branch is the same for every pair of a run.)
    #[inline(always)]
    pub fn w_and_dw(&self, r: f64) -> (f64, f64) {
        let q = r * self.inv_h;
        match self.shape {
            Shape::CubicSpline => {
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
            Shape::Wendland1d => {
                let t = (1.0 - 0.5 * q).max(0.0);
                let t2 = t * t;
                (
                    self.w_norm * t2 * t * (1.5 * q + 1.0),
                    self.dw_norm * (-3.0 * q * t2),
                )
            }
            Shape::Wendland2d => {
                let t = (1.0 - 0.5 * q).max(0.0);
                let t3 = t * t * t;
                (
                    self.w_norm * t3 * t * (2.0 * q + 1.0),
                    self.dw_norm * (-5.0 * q * t3),
                )
            }
        }
    }

    /// [`Self::w_and_dw`] on four distances at once, lane by lane the same operations in the
    /// same order (so the same bits; a lane's select is the scalar's branch).
    #[inline(always)]
    pub fn w_and_dw_lanes(&self, r: f64x4) -> (f64x4, f64x4) {
        let splat = f64x4::splat;
        let q = r * splat(self.inv_h);
        let (w_norm, dw_norm) = (splat(self.w_norm), splat(self.dw_norm));
        match self.shape {
            Shape::CubicSpline => {
                let t = positive(splat(2.0) - q);
                let inner_w = w_norm * (f64x4::ONE - q * q * (splat(1.5) - splat(0.75) * q));
                let inner_dw = dw_norm * (q * (splat(2.25) * q - splat(3.0)));
                let outer_w = w_norm * splat(0.25) * t * t * t;
                let outer_dw = dw_norm * (splat(-0.75) * t * t);
                let inner = q.simd_le(f64x4::ONE);
                (
                    inner.select(inner_w, outer_w),
                    inner.select(inner_dw, outer_dw),
                )
            }
            Shape::Wendland1d => {
                let t = positive(f64x4::ONE - f64x4::HALF * q);
                let t2 = t * t;
                (
                    w_norm * t2 * t * (splat(1.5) * q + f64x4::ONE),
                    dw_norm * (splat(-3.0) * q * t2),
                )
            }
            Shape::Wendland2d => {
                let t = positive(f64x4::ONE - f64x4::HALF * q);
                let t3 = t * t * t;
                (
                    w_norm * t3 * t * (splat(2.0) * q + f64x4::ONE),
                    dw_norm * (splat(-5.0) * q * t3),
                )
            }
        }
    }

    /// ∂W/∂r / r at distance r > 0 (zero outside the support): the factor of x_ij in ∇W.
    #[inline(always)]
    pub fn dw_dr_over_r(&self, r: f64, inv_r: f64) -> f64 {
        gradient_factor(self.shape, self.inv_h, self.dw_norm, r, inv_r)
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

/// [`Shape`] as a constant, for pair loops compiled once per kernel (see [`gradient_factor_of`]).
pub const CUBIC_SPLINE: u8 = 0;
pub const WENDLAND_1D: u8 = 1;
pub const WENDLAND_2D: u8 = 2;

impl Shape {
    const fn of_code(code: u8) -> Shape {
        match code {
            CUBIC_SPLINE => Shape::CubicSpline,
            WENDLAND_1D => Shape::Wendland1d,
            _ => Shape::Wendland2d,
        }
    }
}

/// ∂W/∂r / r at distance r > 0 from the two factors of [`KernelAt`] (1 / h and σ / h^(D+1)),
/// for pair loops that keep those factors per point instead of dividing by every neighbour's h.
/// Zero (±0) outside the support (see [`KernelAt::w_and_dw`]).
#[inline(always)]
pub fn gradient_factor(shape: Shape, inv_h: f64, dw_norm: f64, r: f64, inv_r: f64) -> f64 {
    match shape {
        Shape::CubicSpline => gradient_factor_of::<CUBIC_SPLINE>(inv_h, dw_norm, r, inv_r),
        Shape::Wendland1d => gradient_factor_of::<WENDLAND_1D>(inv_h, dw_norm, r, inv_r),
        Shape::Wendland2d => gradient_factor_of::<WENDLAND_2D>(inv_h, dw_norm, r, inv_r),
    }
}

/// [`gradient_factor`] for a shape fixed at compile time: the force pass, two of these per
/// pair, is compiled once per kernel (a shape read per pair cost it 6.6 % more instructions).
#[inline(always)]
pub fn gradient_factor_of<const SHAPE: u8>(inv_h: f64, dw_norm: f64, r: f64, inv_r: f64) -> f64 {
    let q = r * inv_h;
    let f = match Shape::of_code(SHAPE) {
        Shape::CubicSpline => {
            let t = (2.0 - q).max(0.0);
            let inner = q * (2.25 * q - 3.0);
            let outer = -0.75 * t * t;
            if q <= 1.0 {
                inner
            } else {
                outer
            }
        }
        Shape::Wendland1d => {
            let t = (1.0 - 0.5 * q).max(0.0);
            -3.0 * q * t * t
        }
        Shape::Wendland2d => {
            let t = (1.0 - 0.5 * q).max(0.0);
            -5.0 * q * t * t * t
        }
    };
    dw_norm * f * inv_r
}

/// [`gradient_factor_of`] on four pairs at once, lane by lane the same operations in the same
/// order (so the same bits; a lane's select is the scalar's branch).
#[inline(always)]
pub fn gradient_factor_lanes<const SHAPE: u8>(
    inv_h: f64x4,
    dw_norm: f64x4,
    r: f64x4,
    inv_r: f64x4,
) -> f64x4 {
    let q = r * inv_h;
    let f = match Shape::of_code(SHAPE) {
        Shape::CubicSpline => {
            let t = positive(f64x4::splat(2.0) - q);
            let inner = q * (f64x4::splat(2.25) * q - f64x4::splat(3.0));
            let outer = f64x4::splat(-0.75) * t * t;
            q.simd_le(f64x4::ONE).select(inner, outer)
        }
        Shape::Wendland1d => {
            let t = positive(f64x4::ONE - f64x4::HALF * q);
            f64x4::splat(-3.0) * q * t * t
        }
        Shape::Wendland2d => {
            let t = positive(f64x4::ONE - f64x4::HALF * q);
            f64x4::splat(-5.0) * q * t * t * t
        }
    };
    dw_norm * f * inv_r
}

/// W(q, 1) / σ (1 at q = 0, zero from q = 2 on) for a shape fixed at compile time, without a
/// branch, for loops over many cells that should vectorize (the extent grids): the cubic
/// spline's (2 − q)+³ / 4 − (1 − q)+³, Wendland C2's t³ (1 + 3q/2) in 1D and t⁴ (1 + 2q) in 2D,
/// t = (1 − q/2)+. The grids once wrote the cubic spline's in their own loop and summed it for
/// Wendland runs too: keep every shape's pieces here, beside [`KernelAt::w_and_dw`].
#[inline(always)]
pub fn unit_w_of<const SHAPE: u8>(q: f64) -> f64 {
    match Shape::of_code(SHAPE) {
        Shape::CubicSpline => {
            let (t2, t1) = (2.0 - q, 1.0 - q);
            let t2 = if t2 > 0.0 { t2 } else { 0.0 };
            let t1 = if t1 > 0.0 { t1 } else { 0.0 };
            0.25 * t2 * t2 * t2 - t1 * t1 * t1
        }
        Shape::Wendland1d => {
            let t = 1.0 - 0.5 * q;
            let t = if t > 0.0 { t } else { 0.0 };
            t * t * t * (1.5 * q + 1.0)
        }
        Shape::Wendland2d => {
            let t = 1.0 - 0.5 * q;
            let t = if t > 0.0 { t } else { 0.0 };
            let t2 = t * t;
            t2 * t2 * (2.0 * q + 1.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The branch-free unit shape is the kernel's own, for every shape in 1D and 2D.
    #[test]
    fn unit_shape_is_the_kernels() {
        for shape in SHAPES {
            for dim in [1, 2] {
                let k = Kernel::new(dim, shape);
                let unit = |q: f64| match k.shape() {
                    Shape::CubicSpline => unit_w_of::<CUBIC_SPLINE>(q),
                    Shape::Wendland1d => unit_w_of::<WENDLAND_1D>(q),
                    Shape::Wendland2d => unit_w_of::<WENDLAND_2D>(q),
                };
                let h = 0.7;
                for i in 0..=250 {
                    let q = 0.01 * i as f64;
                    let expected = k.w(q * h, h) / k.w(0.0, h);
                    assert!(
                        (unit(q) - expected).abs() < 1e-12,
                        "{shape:?} {dim}D at q = {q}: {} against {expected}",
                        unit(q)
                    );
                }
            }
        }
    }

    const SHAPES: [KernelShape; 2] = [KernelShape::CubicSpline, KernelShape::WendlandC2];

    fn integrate(k: &Kernel, dim: u8) -> f64 {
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
        for shape in SHAPES {
            for dim in [1, 2] {
                let k = Kernel::new(dim, shape);
                assert!((integrate(&k, dim) - 1.0).abs() < 1e-6, "{shape:?} {dim}");
                // Compact support 2h, continuous to zero there.
                assert_eq!(k.w(2.0, 1.0), 0.0);
                assert!(k.w(1.999, 1.0) < 1e-6 * k.w(0.0, 1.0));
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        for shape in SHAPES {
            for dim in [1, 2] {
                let k = Kernel::new(dim, shape);
                for r in [0.1, 0.5, 0.99, 1.01, 1.5, 1.9] {
                    let e = 1e-6;
                    let fd = (k.w(r + e, 1.0) - k.w(r - e, 1.0)) / (2.0 * e);
                    assert!(
                        (fd - k.dw_dr(r, 1.0)).abs() < 1e-6,
                        "{shape:?} dim {dim} r {r}"
                    );
                    for h in [0.37, 1.0, 2.9] {
                        let at = k.at(h);
                        let (w, dw) = at.w_and_dw(r * h);
                        let scale = k.w(0.0, h);
                        assert!(
                            (w - k.w(r * h, h)).abs() < 1e-14 * scale,
                            "{shape:?} dim {dim} r {r} h {h}"
                        );
                        assert!((dw - k.dw_dr(r * h, h)).abs() < 1e-14 * scale / h);
                        let f = at.dw_dr_over_r(r * h, 1.0 / (r * h));
                        assert!(
                            (f - k.dw_dr(r * h, h) / (r * h)).abs() < 1e-14 * scale / (h * h * r)
                        );
                    }
                }
            }
        }
    }

    /// The half-cut centroids against direct quadratures over the missing half (2D: over the
    /// half-disc, weighted by the gradient's component across the edge), and the cubic
    /// spline's 0.75.
    #[test]
    fn half_cut_centroids() {
        assert_eq!(Kernel::cubic_spline(2).half_cut_centroid(), 0.75);
        let k1 = Kernel::new(1, KernelShape::WendlandC2);
        assert!((k1.half_cut_centroid() - 0.8).abs() < 1e-6);
        for (shape, expected) in [
            (KernelShape::CubicSpline, 0.733),
            (KernelShape::WendlandC2, 0.673),
        ] {
            let k = Kernel::new(2, shape);
            let n = 800;
            let (mut moment, mut weight) = (0.0, 0.0);
            for i in 0..n {
                for j in 0..2 * n {
                    let (x, y) = (
                        2.0 * (i as f64 + 0.5) / n as f64,
                        2.0 * (j as f64 + 0.5) / n as f64 - 2.0,
                    );
                    let r = (x * x + y * y).sqrt();
                    let g = -k.dw_dr(r, 1.0) * x / r;
                    moment += x * g;
                    weight += g;
                }
            }
            let direct = moment / weight;
            assert!((direct - expected).abs() < 2e-3, "{shape:?}: {direct}");
            if shape == KernelShape::WendlandC2 {
                assert!((k.half_cut_centroid() - direct).abs() < 2e-3);
            }
        }
    }

    /// The waves of the square lattice the solver seeds 2D water on, from the solver's own
    /// potential energy: V = Σ_i ρ_i (times g m / 2ρ*), ρ_i = Σ_j W(r_ij, h_i) with h_i = η
    /// (m / ρ_i)^½, whose gradient the pair forces are. A plane wave of displacement
    /// a e cos(k·x) on a periodic N x N lattice (unit spacing and mass) gives ω² = V''(a) / (N²/2);
    /// the continuum's is g d k² along k and 0 across it, so `wave` (ω² over 2k², in units of
    /// g d) reads 1 for a long wave along k and 0 across.
    mod seed_lattice {
        use super::*;

        const N: usize = 24;

        /// An offset along one side of the periodic N x N lattice, to its nearest image.
        fn periodic(d: f64) -> f64 {
            d - N as f64 * (d / N as f64).round()
        }

        /// ρ = Σ W(h) at h = `ratio` / √ρ (unit mass), by fixed point: `sum_at(h)` is the sum.
        fn consistent_density(ratio: f64, sum_at: impl Fn(f64) -> f64) -> f64 {
            let mut rho = 1.0_f64;
            for _ in 0..200 {
                let next = sum_at(ratio / rho.sqrt());
                let done = (next - rho).abs() < 1e-15;
                rho = next;
                if done {
                    break;
                }
            }
            rho
        }

        /// A point's ρ (consistent with its h), its anisotropy D = Σ W e^{2iθ} / Σ W (j ≠ i)
        /// and its weights W_ij at h_i, from its offsets x_i − x_j (itself included).
        fn point_state(
            kernel: &Kernel,
            ratio: f64,
            offsets: &[[f64; 2]],
        ) -> (f64, [f64; 2], Vec<f64>) {
            let r: Vec<f64> = offsets.iter().map(|o| o[0].hypot(o[1])).collect();
            let rho = consistent_density(ratio, |h| r.iter().map(|&r| kernel.w(r, h)).sum());
            let h = ratio / rho.sqrt();
            let w: Vec<f64> = r.iter().map(|&r| kernel.w(r, h)).collect();
            let (mut a, mut b, mut t) = (0.0, 0.0, 0.0);
            for (o, (&r, &w)) in offsets.iter().zip(r.iter().zip(&w)) {
                if r > 0.0 {
                    a += w * (o[0] * o[0] - o[1] * o[1]) / (r * r);
                    b += w * 2.0 * o[0] * o[1] / (r * r);
                    t += w;
                }
            }
            (rho, [a / t, b / t], w)
        }

        /// The solver's energy of one point, over g m / 2ρ*: ρ (1 − c f(|D̄|²)) with the
        /// lattice-shear correction's c (0: off) and f (`Simulation::compute_shear`).
        fn point_energy(rho: f64, mean_d: [f64; 2], shear: f64) -> f64 {
            let x = mean_d[0] * mean_d[0] + mean_d[1] * mean_d[1];
            rho * (1.0 - shear * x / (1.0 + x / crate::sim::SHEAR_SATURATION))
        }

        /// Σ_i of the points' energies of the lattice displaced by `shift`.
        fn energy(
            kernel: &Kernel,
            ratio: f64,
            shift: &[[f64; 2]],
            pairs: &[Vec<usize>],
            shear: f64,
        ) -> f64 {
            let point = |i: usize| {
                let (gx, gy) = ((i % N) as f64, (i / N) as f64);
                [gx + shift[i][0], gy + shift[i][1]]
            };
            let states: Vec<(f64, [f64; 2], Vec<f64>)> = (0..N * N)
                .map(|i| {
                    let pi = point(i);
                    let offsets: Vec<[f64; 2]> = pairs[i]
                        .iter()
                        .map(|&j| {
                            let pj = point(j);
                            [periodic(pi[0] - pj[0]), periodic(pi[1] - pj[1])]
                        })
                        .collect();
                    point_state(kernel, ratio, &offsets)
                })
                .collect();
            (0..N * N)
                .map(|i| {
                    let (rho, _, w) = &states[i];
                    // D̄_i = Σ_j W_ij D_j / Σ_j W_ij, the point itself included.
                    let (mut a, mut b) = (0.0, 0.0);
                    for (&j, &w) in pairs[i].iter().zip(w) {
                        a += w * states[j].1[0];
                        b += w * states[j].1[1];
                    }
                    let t: f64 = w.iter().sum();
                    point_energy(*rho, [a / t, b / t], shear)
                })
                .sum()
        }

        /// The long-wave limit of `wave` along n: E'' / 2E of a point of the lattice strained
        /// uniformly by I + ε n nᵀ (the continuum's ρ / (1 + ε) gives 1).
        fn long_wave(kernel: &Kernel, ratio: f64, n: [f64; 2], shear: f64) -> f64 {
            let length = n[0].hypot(n[1]);
            let n = [n[0] / length, n[1] / length];
            let reach = (3.0 * ratio).ceil() as i32;
            let energy = |strain: f64| {
                let mut offsets = Vec::new();
                for i in -reach..=reach {
                    for j in -reach..=reach {
                        let (x, y) = (i as f64, j as f64);
                        let along = strain * (n[0] * x + n[1] * y);
                        offsets.push([x + along * n[0], y + along * n[1]]);
                    }
                }
                // Uniform: D̄ = D.
                let (rho, d, _) = point_state(kernel, ratio, &offsets);
                point_energy(rho, d, shear)
            };
            let e = 1e-3;
            (energy(e) + energy(-e) - 2.0 * energy(0.0)) / (e * e) / (2.0 * energy(0.0))
        }

        /// ω² / 2k² of the wave of N-lattice wavenumber (mx, my), along k or across it.
        fn wave(kernel: &Kernel, ratio: f64, (mx, my): (f64, f64), along: bool, shear: f64) -> f64 {
            let reach = 2.0 * ratio * 1.05;
            let side = N as f64;
            let pairs: Vec<Vec<usize>> = (0..N * N)
                .map(|i| {
                    (0..N * N)
                        .filter(|&j| {
                            let d = |a: usize, b: usize| periodic(a as f64 - b as f64);
                            d(i % N, j % N).hypot(d(i / N, j / N)) < reach
                        })
                        .collect()
                })
                .collect();
            let k = [
                2.0 * std::f64::consts::PI * mx / side,
                2.0 * std::f64::consts::PI * my / side,
            ];
            let k2 = k[0] * k[0] + k[1] * k[1];
            let unit = [k[0] / k2.sqrt(), k[1] / k2.sqrt()];
            let e = if along { unit } else { [-unit[1], unit[0]] };
            let a = 1e-4;
            let at = |s: f64| {
                let shift: Vec<[f64; 2]> = (0..N * N)
                    .map(|i| {
                        let phase = (k[0] * (i % N) as f64 + k[1] * (i / N) as f64).cos();
                        [s * phase * e[0], s * phase * e[1]]
                    })
                    .collect();
                energy(kernel, ratio, &shift, &pairs, shear)
            };
            let second = (at(a) + at(-a) - 2.0 * at(0.0)) / (a * a);
            second / (0.5 * side * side) / (2.0 * k2)
        }

        /// The cubic spline at 1.2 spacings: a long wave runs √1.0356 − 1 = 1.8 % fast along
        /// the rows and 0.9 % along the diagonals (`tests/wave_speed.rs` measures 1.6–1.8 %
        /// along a channel): the lattice resists a shear, which water does not. That rigidity
        /// is also what holds the lattice together, and thinly: at the zone's edge along the
        /// rows the transverse wave's ω² is 5e-4 of the continuum's longitudinal one. Kernels of
        /// the same support reshaped so the long waves run true (four free terms, fitted with
        /// the lattice sum kept at 1; BENCHMARKS.md, session 27) all put those transverse waves
        /// at −4e-3 to −2e-2, a lattice that shears apart; a quarter of the way there, −1.5e-3.
        /// The Wendland kernel at 2.4 spacings runs within 0.6 % and stays stable, with four
        /// times the neighbours.
        #[test]
        fn the_seed_lattice_is_stable_and_its_long_waves_run_as_measured() {
            let cubic = Kernel::new(2, KernelShape::CubicSpline);
            let wendland = Kernel::new(2, KernelShape::WendlandC2);
            let (rows, diagonal) = (
                long_wave(&cubic, 1.2, [1.0, 0.0], 0.0),
                long_wave(&cubic, 1.2, [1.0, 1.0], 0.0),
            );
            println!(
                "cubic 1.2: long waves {rows:.4} along the rows, {diagonal:.4} along the diagonals"
            );
            assert!((1.030..1.045).contains(&rows) && (1.015..1.030).contains(&diagonal));
            let w_rows = long_wave(&wendland, 2.4, [1.0, 0.0], 0.0);
            let w_diagonal = long_wave(&wendland, 2.4, [1.0, 1.0], 0.0);
            println!("Wendland 2.4: {w_rows:.4}, {w_diagonal:.4}");
            assert!((w_rows - 1.0).abs() < 0.01 && (w_diagonal - 1.0).abs() < 0.01);
            // Across the Brillouin zone, both ways: nothing grows faster than ω² = −1e-4, which
            // the runs' dissipation holds. The Wendland kernel's transverse waves along the
            // rows at wavenumbers 6 and 7 of 24 reach −8e-5; the reshaped kernels above, −4e-3.
            let zone = [
                (4.0, 0.0),
                (6.0, 0.0),
                (7.0, 0.0),
                (8.0, 0.0),
                (12.0, 0.0),
                (3.0, 3.0),
                (6.0, 6.0),
                (12.0, 6.0),
                (12.0, 3.0),
            ];
            for (kernel, ratio) in [(&cubic, 1.2), (&wendland, 2.4)] {
                for m in zone {
                    for along in [true, false] {
                        let w = wave(kernel, ratio, m, along, 0.0);
                        assert!(
                            w > -1e-4,
                            "{:?} at {ratio}, m = {m:?}, along {along}: {w}",
                            kernel.shape()
                        );
                    }
                }
            }
            let rows_edge = wave(&cubic, 1.2, (12.0, 0.0), false, 0.0);
            println!("cubic 1.2: transverse wave at the zone's edge along the rows {rows_edge:.5}");
            assert!(
                rows_edge < 2e-3,
                "the cubic's lattice is only thinly rigid there"
            );
        }

        /// With the lattice-shear correction (`numerics.lattice_shear_correction`): the long
        /// waves along the rows run true and the diagonals as before, and no wave of the lattice
        /// becomes unstable, at the zone points above and where the correction unsmoothed, or
        /// smoothed once, made the diagonals' transverse waves grow (BENCHMARKS.md, session 28).
        #[test]
        fn the_lattice_shear_correction_runs_long_waves_true_and_keeps_the_lattice_stable() {
            let cubic = Kernel::new(2, KernelShape::CubicSpline);
            let c = crate::sim::SHEAR_CORRECTION;
            let (rows, diagonal) = (
                long_wave(&cubic, 1.2, [1.0, 0.0], c),
                long_wave(&cubic, 1.2, [1.0, 1.0], c),
            );
            println!("corrected: long waves {rows:.5} along the rows, {diagonal:.5} diagonally");
            assert!((rows - 1.0).abs() < 1e-3, "rows {rows}");
            assert!((1.010..1.020).contains(&diagonal), "diagonals {diagonal}");
            let mut least = f64::INFINITY;
            for m in [
                (1.0, 0.0),
                (4.0, 0.0),
                (6.0, 0.0),
                (8.0, 0.0),
                (12.0, 0.0),
                (1.0, 1.0),
                (4.0, 4.0),
                (5.0, 5.0),
                (7.0, 7.0),
                (8.0, 8.0),
                (12.0, 6.0),
                (12.0, 3.0),
            ] {
                for along in [true, false] {
                    let w = wave(&cubic, 1.2, m, along, c);
                    least = least.min(w);
                    assert!(w > -1e-4, "m = {m:?}, along {along}: {w}");
                }
            }
            println!("corrected: least ω² / 2k² {least:.2e}");
            // The rigidity to the shear the rows' compression carries (x² − y²) is gone at long
            // waves: the transverse wave along the diagonals, 0.034 without. (The xy shear's,
            // which D reads 14 times more weakly, stays: the rows' transverse wave, 0.016.)
            let shear_wave = wave(&cubic, 1.2, (1.0, 1.0), false, c);
            assert!(shear_wave < 2e-3, "transverse long wave {shear_wave}");
        }
    }
}
