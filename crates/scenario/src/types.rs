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
#[serde(rename_all = "snake_case", try_from = "RawTerrain")]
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
///
/// Deserialized by hand (not `untagged`) so that a bad grid keeps its JSON path and a wrong type
/// says what was expected.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Manning {
    Uniform(f64),
    Grid(ManningGrid),
}

/// A Manning grid: exactly one form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", try_from = "RawManningGrid")]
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

/// A number or a time series. Deserialized by hand (not `untagged`), like [`Manning`].
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ValueOrSeries {
    Constant(f64),
    Series(Series),
}

/// An open boundary on the domain's edge (2D: `segment`; 1D: `x`, an end of the channel).
///
/// Deserialized through a flat struct rather than serde's internally tagged enum, which buffers
/// the object and so loses the JSON path of errors inside it (`boundaries[1].discharge[3]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(
    tag = "type",
    rename_all = "snake_case",
    deny_unknown_fields,
    try_from = "RawBoundary"
)]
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
        /// The edge is a brink (the channel ends in a drop): water leaves at least at the
        /// critical speed, so subcritical water next to it draws down to critical flow.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        overfall: bool,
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

/// `numerics.kernel`: the smoothing kernel (an extension of the format).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KernelShape {
    #[default]
    CubicSpline,
    WendlandC2,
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
    /// The smoothing kernel (an extension of the format).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel: Option<KernelShape>,
    /// Stop before `duration_s` once the flow is steady (an extension of the format).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_when_steady: Option<SteadyStop>,
    /// Let the initial water settle for this long before t = 0 (an extension of the format).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_settling_s: Option<f64>,
    /// Take the seed lattice's shear rigidity back from the pressure (2D, cubic spline at the
    /// default smoothing ratio; an extension of the format).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice_shear_correction: Option<bool>,
    /// Stiffen the particle lattice against its shortest shear waves (2D; an extension of the
    /// format): the coefficient c of the energy c Σ (g / 2ρ*) m ρ (curl M)², 0 (off) by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lattice_shear_stiffness: Option<f64>,
}

/// `numerics.stop_when_steady`: the run stops at the first output time at which, over the last
/// `window_s`, the water volume, the kinetic energy and every point gauge's depth and speed have
/// each stayed within `tolerance` (relative) of their current value.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SteadyStop {
    pub tolerance: f64,
    /// Default: ten output intervals.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_s: Option<f64>,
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
    pub fn kernel(&self) -> KernelShape {
        self.kernel.unwrap_or_default()
    }
    pub fn lattice_shear_correction(&self) -> bool {
        self.lattice_shear_correction.unwrap_or(false)
    }
    pub fn lattice_shear_stiffness(&self) -> f64 {
        self.lattice_shear_stiffness.unwrap_or(0.0)
    }
}

impl Output {
    pub fn wet_depth_m(&self) -> f64 {
        self.wet_depth_m.unwrap_or(0.01)
    }
}

impl Boundary {
    pub fn kind(&self) -> BoundaryKind {
        match self {
            Boundary::Inflow { .. } => BoundaryKind::Inflow,
            Boundary::Outflow { .. } => BoundaryKind::Outflow,
            Boundary::Level { .. } => BoundaryKind::Level,
            Boundary::Free { .. } => BoundaryKind::Free,
        }
    }

    /// The segment (2D).
    pub fn segment(&self) -> Option<&[[f64; 2]; 2]> {
        match self {
            Boundary::Inflow { segment, .. }
            | Boundary::Outflow { segment, .. }
            | Boundary::Level { segment, .. }
            | Boundary::Free { segment, .. } => segment.as_ref(),
        }
    }

    /// The position along the channel (1D).
    pub fn x(&self) -> Option<f64> {
        match self {
            Boundary::Inflow { x, .. }
            | Boundary::Outflow { x, .. }
            | Boundary::Level { x, .. }
            | Boundary::Free { x, .. } => *x,
        }
    }
}

/// The `type` of a boundary.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundaryKind {
    Inflow,
    Outflow,
    Level,
    Free,
}

impl BoundaryKind {
    pub fn name(self) -> &'static str {
        match self {
            BoundaryKind::Inflow => "inflow",
            BoundaryKind::Outflow => "outflow",
            BoundaryKind::Level => "level",
            BoundaryKind::Free => "free",
        }
    }
}

// ---- Hand-written deserialization -------------------------------------------------------------
//
// The raw structs below are what serde derives against (with `deny_unknown_fields`, so serde's
// own messages name unknown and missing fields, and serde_path_to_error keeps the path into
// them); `TryFrom` then checks the "exactly one of" rules that derive cannot express.

/// Names of the present fields among `(name, present)`, for "exactly one of" messages.
fn one_of(context: &str, fields: &[(&str, bool)]) -> Result<usize, String> {
    let present: Vec<usize> = (0..fields.len()).filter(|&i| fields[i].1).collect();
    let names = || {
        fields
            .iter()
            .map(|(n, _)| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match present.as_slice() {
        [i] => Ok(*i),
        [] => Err(format!("{context} needs one of {}", names())),
        more => Err(format!(
            "{context} needs exactly one of {}; found {}",
            names(),
            more.iter()
                .map(|&i| format!("`{}`", fields[i].0))
                .collect::<Vec<_>>()
                .join(" and ")
        )),
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTerrain {
    grid: Option<InlineGrid>,
    ascii_grid: Option<String>,
    ascii_grid_file: Option<String>,
    plane: Option<Plane>,
    profile: Option<Profile>,
}

impl TryFrom<RawTerrain> for Terrain {
    type Error = String;
    fn try_from(raw: RawTerrain) -> Result<Self, String> {
        one_of(
            "terrain",
            &[
                ("grid", raw.grid.is_some()),
                ("ascii_grid", raw.ascii_grid.is_some()),
                ("ascii_grid_file", raw.ascii_grid_file.is_some()),
                ("plane", raw.plane.is_some()),
                ("profile", raw.profile.is_some()),
            ],
        )?;
        // Exactly one is present.
        Ok(match raw {
            RawTerrain { grid: Some(g), .. } => Terrain::Grid(g),
            RawTerrain {
                ascii_grid: Some(t),
                ..
            } => Terrain::AsciiGrid(t),
            RawTerrain {
                ascii_grid_file: Some(p),
                ..
            } => Terrain::AsciiGridFile(p),
            RawTerrain { plane: Some(p), .. } => Terrain::Plane(p),
            RawTerrain {
                profile: Some(p), ..
            } => Terrain::Profile(p),
            _ => return Err("terrain needs one form".into()),
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawManningGrid {
    grid: Option<InlineGrid>,
    ascii_grid: Option<String>,
    ascii_grid_file: Option<String>,
}

impl TryFrom<RawManningGrid> for ManningGrid {
    type Error = String;
    fn try_from(raw: RawManningGrid) -> Result<Self, String> {
        one_of(
            "a Manning grid",
            &[
                ("grid", raw.grid.is_some()),
                ("ascii_grid", raw.ascii_grid.is_some()),
                ("ascii_grid_file", raw.ascii_grid_file.is_some()),
            ],
        )?;
        Ok(match raw {
            RawManningGrid { grid: Some(g), .. } => ManningGrid::Grid(g),
            RawManningGrid {
                ascii_grid: Some(t),
                ..
            } => ManningGrid::AsciiGrid(t),
            RawManningGrid {
                ascii_grid_file: Some(p),
                ..
            } => ManningGrid::AsciiGridFile(p),
            _ => return Err("a Manning grid needs one form".into()),
        })
    }
}

impl<'de> Deserialize<'de> for Manning {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ManningVisitor;
        impl<'de> serde::de::Visitor<'de> for ManningVisitor {
            type Value = Manning;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "Manning's n: a number, or an object with one of `grid`, `ascii_grid`, `ascii_grid_file`",
                )
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Manning, E> {
                Ok(Manning::Uniform(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Manning, E> {
                Ok(Manning::Uniform(v as f64))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Manning, E> {
                Ok(Manning::Uniform(v as f64))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, map: A) -> Result<Manning, A::Error> {
                // Through the same MapAccess, so the path into the grid is kept.
                ManningGrid::deserialize(serde::de::value::MapAccessDeserializer::new(map))
                    .map(Manning::Grid)
            }
        }
        deserializer.deserialize_any(ManningVisitor)
    }
}

impl<'de> Deserialize<'de> for ValueOrSeries {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct ValueOrSeriesVisitor;
        impl<'de> serde::de::Visitor<'de> for ValueOrSeriesVisitor {
            type Value = ValueOrSeries;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a time series [[t, value], ...]")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<ValueOrSeries, E> {
                Ok(ValueOrSeries::Constant(v))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<ValueOrSeries, E> {
                Ok(ValueOrSeries::Constant(v as f64))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<ValueOrSeries, E> {
                Ok(ValueOrSeries::Constant(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                seq: A,
            ) -> Result<ValueOrSeries, A::Error> {
                Series::deserialize(serde::de::value::SeqAccessDeserializer::new(seq))
                    .map(ValueOrSeries::Series)
            }
        }
        deserializer.deserialize_any(ValueOrSeriesVisitor)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBoundary {
    #[serde(rename = "type")]
    kind: BoundaryKind,
    segment: Option<[[f64; 2]; 2]>,
    x: Option<f64>,
    discharge: Option<Series>,
    level: Option<Series>,
    velocity_m_s: Option<ValueOrSeries>,
    overfall: Option<bool>,
}

impl TryFrom<RawBoundary> for Boundary {
    type Error = String;
    fn try_from(raw: RawBoundary) -> Result<Self, String> {
        let kind = raw.kind.name();
        let missing =
            |field: &str| format!("missing field `{field}` (a boundary of type `{kind}` needs it)");
        let unexpected = |field: &str| {
            format!("unknown field `{field}`: a boundary of type `{kind}` does not take it")
        };
        let RawBoundary {
            kind: _,
            segment,
            x,
            discharge,
            level,
            velocity_m_s,
            overfall,
        } = raw;
        if overfall.is_some() && raw.kind != BoundaryKind::Free {
            return Err(unexpected("overfall"));
        }
        match raw.kind {
            BoundaryKind::Inflow => {
                if level.is_some() {
                    return Err(unexpected("level"));
                }
                Ok(Boundary::Inflow {
                    segment,
                    x,
                    discharge: discharge.ok_or_else(|| missing("discharge"))?,
                    velocity_m_s,
                })
            }
            BoundaryKind::Outflow => {
                if level.is_some() {
                    return Err(unexpected("level"));
                }
                if velocity_m_s.is_some() {
                    return Err(unexpected("velocity_m_s"));
                }
                Ok(Boundary::Outflow {
                    segment,
                    x,
                    discharge: discharge.ok_or_else(|| missing("discharge"))?,
                })
            }
            BoundaryKind::Level => {
                if discharge.is_some() {
                    return Err(unexpected("discharge"));
                }
                if velocity_m_s.is_some() {
                    return Err(unexpected("velocity_m_s"));
                }
                Ok(Boundary::Level {
                    segment,
                    x,
                    level: level.ok_or_else(|| missing("level"))?,
                })
            }
            BoundaryKind::Free => {
                for (name, present) in [
                    ("discharge", discharge.is_some()),
                    ("level", level.is_some()),
                    ("velocity_m_s", velocity_m_s.is_some()),
                ] {
                    if present {
                        return Err(unexpected(name));
                    }
                }
                Ok(Boundary::Free {
                    segment,
                    x,
                    overfall: overfall.unwrap_or(false),
                })
            }
        }
    }
}
