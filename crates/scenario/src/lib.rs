//! The floodsph scenario format, version 1 (see `SCENARIO.md` in the repository).
//!
//! [`parse`] reads a JSON document into [`Scenario`] and [`validate`]s it; [`prepare`] loads its
//! terrain and Manning fields into the [`Prepared`] model the solver consumes and checks what
//! depends on the domain. Every error names the offending field by its JSON path
//! (`boundaries[1].discharge[3]`, no leading dot; `""` for the document itself).
//!
//! Choices made where `SCENARIO.md` is silent (the rules themselves are listed in [`validate`]
//! and [`prepare`]):
//! - A number JSON cannot hold as an `f64` (`1e999`) is an [`ErrorKind::Invalid`] value at its
//!   path, not a syntax error: the document is JSON.
//! - `null` for an optional field means the field is absent.
//! - The first error found is reported; checks run in document order.

mod ascii_grid;
mod domain;
mod model;
mod series;
mod types;
mod validate;

#[cfg(test)]
mod tests;

pub use ascii_grid::{parse_ascii_grid, read_ascii_grid_text, AsciiGridError};
pub use model::*;
pub use series::{series_at, series_integral};
pub use types::*;
pub use validate::{validate, CFL_RANGE, MAX_OUTPUT_STEPS, SMOOTHING_RATIO_RANGE};

use std::fmt;
use std::path::Path;

/// Why a scenario was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct ScenarioError {
    pub kind: ErrorKind,
    /// JSON path of the offending field (`""` for the document itself).
    pub path: String,
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.path.is_empty() {
            f.write_str(&self.message)
        } else {
            write!(f, "{}: {}", self.path, self.message)
        }
    }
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

/// Parse and validate a scenario document (no files are read; see [`prepare`] for the checks
/// that need the terrain).
pub fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let result: Result<Scenario, _> = serde_path_to_error::deserialize(&mut *de);
    let scenario = match result {
        Ok(s) => match de.end() {
            Ok(()) => s,
            Err(e) => return Err(syntax_error(String::new(), &e)),
        },
        Err(e) => {
            let path = e.path().to_string();
            // `.` is the root; `?` an unknown place (a key not yet read, say).
            let path = path.trim_end_matches('?').trim_end_matches('.');
            let path = if path == "." {
                String::new()
            } else {
                path.to_string()
            };
            let inner = e.into_inner();
            // serde_json reports some errors in valid JSON as syntax errors (a number out of
            // `f64` range, say). Whether the text is JSON at all is decided by a purely
            // syntactic pass: `IgnoredAny` checks no ranges.
            if let Err(syntax) = serde_json::from_str::<serde::de::IgnoredAny>(text) {
                let path = if inner.is_data() { String::new() } else { path };
                return Err(syntax_error(path, &syntax));
            }
            return Err(ScenarioError::invalid(path, data_message(&inner)));
        }
    };
    validate(&scenario)?;
    Ok(scenario)
}

fn syntax_error(path: String, e: &serde_json::Error) -> ScenarioError {
    ScenarioError {
        kind: ErrorKind::Syntax,
        path,
        message: format!("invalid JSON: {e}"),
    }
}

/// serde's message, made plain where it is cryptic for a reader of the scenario.
fn data_message(e: &serde_json::Error) -> String {
    let message = e.to_string();
    if message.starts_with("number out of range") {
        return format!("{message} (not a finite number)");
    }
    // In valid JSON, serde_json says this of an array longer than a fixed-length one.
    if message.starts_with("trailing characters") {
        return format!("{message}: too many elements in a fixed-length array");
    }
    message
}

pub use domain::prepare;
