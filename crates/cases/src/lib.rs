//! Reference solutions and error metrics for the cases of the SPH-SWE paper (CASES.md): the
//! exact dam breaks ([`dam_break`]), the semi-analytical gradually-varied-flow profiles with
//! normal and critical depths
//! ([`hydraulics`]), the paper's error metrics and the readers that turn a run into stations
//! ([`metrics`]), the flood-wave hydrographs and rating curves ([`waves`]), the Environment
//! Agency tests' data ([`ea`]), the paper's own figures ([`paper`]) and the exact steady flows
//! over Goutal & Maurel's bump, with and without a hydraulic jump ([`bump`]), and a fine
//! finite-volume solution of the flood-wave channel ([`channel_fv`]).
//!
//! Pure computation; used by the tests in `tests/` and by `floodsph report`.

pub mod bump;
pub mod channel_fv;
pub mod dam_break;
pub mod ea;
pub mod hydraulics;
pub mod metrics;
pub mod paper;
pub mod waves;

/// g (m/s²), as in the solver.
pub const GRAVITY: f64 = floodsph_sph::GRAVITY;

pub use hydraulics::{Channel, GvfError, GvfProfile, Section};
pub use metrics::{profile_errors, ProfileErrors, Station};

#[cfg(test)]
mod tests;

/// The repository's `scenarios/` folder (for tests and the report run from the workspace).
pub fn scenarios_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

/// Read and prepare a scenario file (its `ascii_grid_file` relative to it).
pub fn load_scenario(
    path: &std::path::Path,
) -> Result<floodsph_scenario::Prepared, floodsph_scenario::ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        floodsph_scenario::ScenarioError::invalid("", format!("{}: {e}", path.display()))
    })?;
    let scenario = floodsph_scenario::parse(&text)?;
    let dir = path.parent().unwrap_or(std::path::Path::new("."));
    floodsph_scenario::prepare(&scenario, floodsph_scenario::FileAccess::RelativeTo(dir))
}

/// The volume that the inflow boundaries of a scenario must have let in over `[0, t_s]` (m³).
pub fn inflow_volume_m3(scenario: &floodsph_scenario::Scenario, t_s: f64) -> f64 {
    scenario
        .boundaries
        .iter()
        .filter_map(|b| match b {
            floodsph_scenario::Boundary::Inflow { discharge, .. } => {
                Some(floodsph_scenario::series_integral(discharge, 0.0, t_s))
            }
            _ => None,
        })
        .sum()
}

/// The semi-analytical profile of a steady case over its whole channel (RK4, steps ≤ 0.5 m).
pub fn reference_profile(case: &paper::GvfCase) -> GvfProfile {
    case.channel()
        .gvf_profile(0.0, case.length_m, case.downstream_depth_m, 0.5)
        .expect("the cases of CASES.md A are subcritical everywhere")
}
