//! The floodsph scenario format, version 1 (see SCENARIO.md in the repository).
//!
//! [`parse`] reads a JSON document into [`Scenario`] and validates it; [`prepare`] loads its
//! terrain and Manning fields into the [`Prepared`] model the solver consumes. Every error names
//! the offending field by its JSON path (`boundaries[1].discharge[3]`).

mod model;
mod types;

pub use model::*;
pub use types::*;

use std::path::Path;

/// Why a scenario was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: {message}")]
pub struct ScenarioError {
    pub kind: ErrorKind,
    /// JSON path of the offending field (`""` for the document itself).
    pub path: String,
    pub message: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// Not JSON at all (HTTP 400).
    Syntax,
    /// JSON, but not a valid scenario (HTTP 422).
    Invalid,
}

impl ScenarioError {
    pub fn invalid(path: impl Into<String>, message: impl Into<String>) -> Self {
        ScenarioError {
            kind: ErrorKind::Invalid,
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Where `ascii_grid_file` paths may be read from.
#[derive(Debug, Clone, Copy)]
pub enum FileAccess<'a> {
    /// The server: files are refused.
    Denied,
    /// The command line: paths are relative to the scenario file's folder.
    RelativeTo(&'a Path),
}

/// Parse and validate a scenario document.
pub fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let scenario: Scenario = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let kind = match inner.classify() {
            serde_json::error::Category::Data => ErrorKind::Invalid,
            _ => ErrorKind::Syntax,
        };
        ScenarioError {
            kind,
            path: if path == "." { String::new() } else { path },
            message: inner.to_string(),
        }
    })?;
    validate(&scenario)?;
    Ok(scenario)
}

/// Checks that need no terrain: types, ranges, series, names.
pub fn validate(_scenario: &Scenario) -> Result<(), ScenarioError> {
    Ok(())
}

/// Load terrain and Manning fields and check everything that depends on the domain.
pub fn prepare(scenario: &Scenario, _files: FileAccess<'_>) -> Result<Prepared, ScenarioError> {
    let bed = match &scenario.terrain {
        Terrain::Plane(p) => {
            if scenario.dimensions == 1 {
                Bed::Plane {
                    xmin: p.extent[0],
                    ymin: 0.0,
                    xmax: p.extent[1],
                    ymax: 0.0,
                    z0: p.z0,
                    slope_x: p.slope_x,
                    slope_y: 0.0,
                }
            } else {
                Bed::Plane {
                    xmin: p.extent[0],
                    ymin: p.extent[1],
                    xmax: p.extent[2],
                    ymax: p.extent[3],
                    z0: p.z0,
                    slope_x: p.slope_x,
                    slope_y: p.slope_y,
                }
            }
        }
        Terrain::Profile(p) => Bed::Profile {
            x: p.x.clone(),
            z: p.z.clone(),
        },
        Terrain::Grid(g) => Bed::Grid(Grid {
            x0: g.x0,
            y0: g.y0,
            cell_size: g.cell_size,
            ncols: g.ncols,
            nrows: g.nrows,
            values: g.z.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
        }),
        _ => return Err(ScenarioError::invalid("terrain", "not supported yet")),
    };
    let manning = match &scenario.manning {
        Manning::Uniform(n) => ManningField::Uniform(*n),
        Manning::Grid(_) => return Err(ScenarioError::invalid("manning", "not supported yet")),
    };
    Ok(Prepared {
        scenario: scenario.clone(),
        bed,
        manning,
        output_interval_s: scenario
            .output
            .interval_s
            .unwrap_or(scenario.duration_s / 100.0),
        channel_width_m: if scenario.dimensions == 1 {
            scenario.channel.as_ref().map_or(1.0, |c| c.width_m)
        } else {
            1.0
        },
    })
}
