//! Serde types of the scenario format v1 (`SCENARIO.md`). Field names are a contract with clients:
//! extend, never rename. Every struct rejects unknown fields.

use serde::{Deserialize, Serialize};

/// A scenario document as sent by a client or read by `floodsph run`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub version: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    pub dimensions: u8,
    pub duration_s: f64,
    pub terrain: Terrain,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub channel: Option<Channel>,
    pub manning: Manning,
    #[serde(default)]
    pub initial_water: Vec<WaterRegion>,
    #[serde(default)]
    pub boundaries: Vec<Boundary>,
    #[serde(default)]
    pub gauges: Vec<Gauge>,
    #[serde(default)]
    pub output: Output,
    #[serde(default)]
    pub numerics: Numerics,
}

/// An inline grid: `z` row-major, first row the northernmost; `None` is outside the domain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InlineGrid {
    pub x0: f64,
    pub y0: f64,
    pub cell_size: f64,
    pub ncols: usize,
    pub nrows: usize,
    pub z: Vec<Option<f64>>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plane {
    /// `[xmin, ymin, xmax, ymax]` in 2D, `[xmin, xmax]` in 1D.
    pub extent: Vec<f64>,
    pub z0: f64,
    #[serde(default)]
    pub slope_x: f64,
    #[serde(default)]
    pub slope_y: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    pub x: Vec<f64>,
    pub z: Vec<f64>,
}

/// Bed elevation: exactly one form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Terrain {
    Grid(InlineGrid),
    AsciiGrid(String),
    AsciiGridFile(String),
    Plane(Plane),
    Profile(Profile),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    pub width_m: f64,
}

/// Manning's n: one number, or a grid of its own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Manning {
    Uniform(f64),
    Grid(ManningGrid),
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ManningGrid {
    Grid(InlineGrid),
    AsciiGrid(String),
    AsciiGridFile(String),
}

/// One region of initial water; later regions override earlier ones.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WaterRegion {
    /// `[xmin, ymin, xmax, ymax]` (1D: `[xmin, xmax]`).
    #[serde(rename = "box", default, skip_serializing_if = "Option::is_none")]
    pub bbox: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f64; 2]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<Vec<f64>>,
}

/// A piecewise-linear time series `[[t, value], ...]`, constant after its last point.
pub type Series = Vec<[f64; 2]>;

/// A number or a time series.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ValueOrSeries {
    Constant(f64),
    Series(Series),
}

/// An open boundary on the domain's edge (2D: `segment`; 1D: `x`, an end of the channel).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Boundary {
    Inflow {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segment: Option<[[f64; 2]; 2]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        x: Option<f64>,
        discharge: Series,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        velocity_m_s: Option<ValueOrSeries>,
    },
    Outflow {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segment: Option<[[f64; 2]; 2]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        x: Option<f64>,
        discharge: Series,
    },
    Level {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segment: Option<[[f64; 2]; 2]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        x: Option<f64>,
        level: Series,
    },
    Free {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        segment: Option<[[f64; 2]; 2]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        x: Option<f64>,
    },
}

/// A point gauge (`x`, `y`; 1D: `x` only) or a line gauge (`segment`, 2D).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gauge {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segment: Option<[[f64; 2]; 2]>,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Default: duration / 100.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub interval_s: Option<f64>,
    /// Default 0.01 m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wet_depth_m: Option<f64>,
    /// Default: the terrain's cell size.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extent_cell_size_m: Option<f64>,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stabilization {
    #[default]
    LaxFriedrichsMuscl,
    ArtificialViscosity,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particle_spacing_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cfl: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub smoothing_ratio: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_friction_depth_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stabilization: Option<Stabilization>,
}

impl Numerics {
    pub fn cfl(&self) -> f64 {
        self.cfl.unwrap_or(0.4)
    }
    pub fn smoothing_ratio(&self) -> f64 {
        self.smoothing_ratio.unwrap_or(1.2)
    }
    pub fn min_friction_depth_m(&self) -> f64 {
        self.min_friction_depth_m.unwrap_or(0.05)
    }
    pub fn stabilization(&self) -> Stabilization {
        self.stabilization.unwrap_or_default()
    }
}

impl Output {
    pub fn wet_depth_m(&self) -> f64 {
        self.wet_depth_m.unwrap_or(0.01)
    }
}
