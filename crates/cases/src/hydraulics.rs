//! Open-channel hydraulics of a rectangular channel: normal and critical depth, and the steady
//! gradually varied flow (GVF) profile integrated upstream from a downstream depth.
//!
//! Everything is per unit width: `q` is the discharge per metre of width (m²/s). The section
//! decides only the hydraulic radius used by Manning's friction slope: a channel of finite width
//! (1D runs, R = A/P) or a wide channel (2D runs, R = depth).

use crate::GRAVITY;

/// The cross-section as friction sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Section {
    /// Rectangular channel of this width: R = A/P = w d / (w + 2 d).
    Rectangular { width_m: f64 },
    /// Wide channel (or a 2D run, where friction uses R = d).
    Wide,
}

impl Section {
    /// Hydraulic radius (m) at `depth`.
    pub fn hydraulic_radius(&self, depth: f64) -> f64 {
        match *self {
            Section::Rectangular { width_m } => width_m * depth / (width_m + 2.0 * depth),
            Section::Wide => depth,
        }
    }
}

/// A prismatic channel of constant slope carrying a steady discharge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// Bed slope S0 (positive: the bed falls in +x).
    pub slope: f64,
    /// Manning's n (s m^-1/3).
    pub manning: f64,
    /// Discharge per metre of width (m²/s).
    pub q: f64,
    pub section: Section,
}

impl Channel {
    /// Manning friction slope at `depth`: Sf = n² v² / R^(4/3), v = q / d.
    pub fn friction_slope(&self, depth: f64) -> f64 {
        let v = self.q / depth;
        let r = self.section.hydraulic_radius(depth);
        self.manning * self.manning * v * v / r.powf(4.0 / 3.0)
    }

    /// Froude number squared of a rectangular section: q² / (g d³).
    pub fn froude_squared(&self, depth: f64) -> f64 {
        self.q * self.q / (GRAVITY * depth.powi(3))
    }

    /// Critical depth (q²/g)^(1/3) (m).
    pub fn critical_depth(&self) -> f64 {
        (self.q * self.q / GRAVITY).cbrt()
    }

    /// Normal depth (m): Sf(d) = S0, by bisection (Sf falls monotonically with depth).
    /// `None` for a flat or adverse bed.
    pub fn normal_depth(&self) -> Option<f64> {
        if !(self.slope > 0.0 && self.manning > 0.0 && self.q > 0.0) {
            return None;
        }
        let (mut lo, mut hi) = (1e-9, 1.0);
        while self.friction_slope(hi) > self.slope {
            hi *= 2.0;
            if hi > 1e6 {
                return None;
            }
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.friction_slope(mid) > self.slope {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-13 * hi {
                break;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// dd/dx = (S0 − Sf) / (1 − Fr²).
    pub fn depth_gradient(&self, depth: f64) -> f64 {
        (self.slope - self.friction_slope(depth)) / (1.0 - self.froude_squared(depth))
    }

    /// The steady profile on `[x_upstream, x_downstream]` with `downstream_depth` at
    /// `x_downstream`, integrated upstream by classical RK4 at steps of at most `max_step_m`
    /// (shorter where the profile is steep, so that the depth changes by at most 0.01 % a step). Errors if the downstream depth is critical or the profile crosses critical depth
    /// (no gradually varied solution there).
    pub fn gvf_profile(
        &self,
        x_upstream: f64,
        x_downstream: f64,
        downstream_depth: f64,
        max_step_m: f64,
    ) -> Result<GvfProfile, GvfError> {
        let dc = self.critical_depth();
        if downstream_depth.is_nan()
            || downstream_depth <= 0.0
            || (downstream_depth - dc).abs() < 1e-9 * dc
        {
            return Err(GvfError::Critical { x: x_downstream });
        }
        let subcritical = downstream_depth > dc;
        let mut x = x_downstream;
        let mut d = downstream_depth;
        let mut xs = vec![x];
        let mut ds = vec![d];
        while x > x_upstream {
            // Where the profile is steep (near critical depth) the step is shortened so that the
            // depth changes by at most 0.01 % per step.
            let steep = 1e-4 * d / self.depth_gradient(d).abs().max(1e-300);
            let step = max_step_m.min(steep).min(x - x_upstream);
            let h = -step;
            let f = |d: f64| self.depth_gradient(d);
            let k1 = f(d);
            let k2 = f(d + 0.5 * h * k1);
            let k3 = f(d + 0.5 * h * k2);
            let k4 = f(d + h * k3);
            d += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            x = if step == x - x_upstream {
                x_upstream
            } else {
                x + h
            };
            if !d.is_finite() || d <= 0.0 || (d > dc) != subcritical {
                return Err(GvfError::Critical { x });
            }
            xs.push(x);
            ds.push(d);
        }
        xs.reverse();
        ds.reverse();
        Ok(GvfProfile {
            x: xs,
            depth: ds,
            q: self.q,
        })
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GvfError {
    #[error("the profile reaches critical depth at x = {x} m: no gradually varied solution")]
    Critical { x: f64 },
}

/// A steady depth profile, x increasing.
#[derive(Debug, Clone, PartialEq)]
pub struct GvfProfile {
    pub x: Vec<f64>,
    pub depth: Vec<f64>,
    /// Discharge per metre of width (m²/s).
    pub q: f64,
}

impl GvfProfile {
    /// Depth at `x` (linear between the integration points; clamped at the ends).
    pub fn depth_at(&self, x: f64) -> f64 {
        let n = self.x.len();
        if x <= self.x[0] {
            return self.depth[0];
        }
        if x >= self.x[n - 1] {
            return self.depth[n - 1];
        }
        let k = self.x.partition_point(|&xi| xi <= x).clamp(1, n - 1);
        let (x0, x1) = (self.x[k - 1], self.x[k]);
        let s = (x - x0) / (x1 - x0);
        self.depth[k - 1] + s * (self.depth[k] - self.depth[k - 1])
    }

    /// Depth-averaged velocity q / d at `x`.
    pub fn velocity_at(&self, x: f64) -> f64 {
        self.q / self.depth_at(x)
    }
}
