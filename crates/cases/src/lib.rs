//! Reference solutions and error metrics for the cases of the SPH-SWE paper (CASES.md): the
//! semi-analytical gradually-varied-flow profiles with normal and critical depths
//! ([`hydraulics`]), the paper's error metrics and the readers that turn a run into stations
//! ([`metrics`]), the flood-wave hydrographs and rating curves ([`waves`]), the Environment
//! Agency tests' data ([`ea`]) and the paper's own figures ([`paper`]).
//!
//! Pure computation; used by the tests in `tests/` and by `floodsph report`.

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
