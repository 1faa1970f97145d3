//! The one error type of the crate. Dependency errors (urdf-rs, roxmltree, toml, io) are
//! turned into text here so that their types never appear in the public API.

use std::path::PathBuf;

/// Every failure flexarm reports. Input errors (`Scenario`, `Urdf`, `Usage`) map to exit
/// code 2; run-time failures (`NonFinite`, `Diverged`, `BarrierEscape`, `Failed`, `Io`) to exit code 1.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scenario file is malformed or holds a value outside its allowed range.
    #[error("{file}: {field}: {message}")]
    Scenario {
        file: String,
        field: String,
        message: String,
    },
    /// A URDF description is malformed or describes an arm flexarm does not support.
    #[error("{file}: <{element}>: {message}")]
    Urdf {
        file: String,
        element: String,
        message: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io { path: PathBuf, message: String },
    /// The simulated state (or a control output) stopped being finite.
    #[error("non-finite {what} at t = {t:.6} s")]
    NonFinite { t: f64, what: String },
    /// The simulated state left every physical range while still finite (|x_i| beyond
    /// `limit`, rad or rad/s): the closed loop diverged.
    #[error("diverged: |{what}| exceeded {limit:e} at t = {t:.6} s")]
    Diverged { t: f64, what: String, limit: f64 },
    /// A barrier sliding variable left its band and the policy is `stop`.
    #[error(
        "barrier escape: |{which}| reached {ratio:.4} of its band at t = {t:.6} s (policy: stop)"
    )]
    BarrierEscape { t: f64, which: String, ratio: f64 },
    /// Wrong use of the command line or of the library API.
    #[error("{0}")]
    Usage(String),
    /// A computation failed while running (a controller design that did not converge, a plant
    /// that could not be rebuilt, run data that do not fit together): not the input's fault as
    /// far as flexarm can tell.
    #[error("{0}")]
    Failed(String),
}

impl Error {
    /// The process exit code for this error: 2 for bad input, 1 for a failed run.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Scenario { .. } | Error::Urdf { .. } | Error::Usage(_) => 2,
            Error::Io { .. }
            | Error::NonFinite { .. }
            | Error::Diverged { .. }
            | Error::BarrierEscape { .. }
            | Error::Failed(_) => 1,
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, err: impl std::fmt::Display) -> Self {
        Error::Io {
            path: path.into(),
            message: err.to_string(),
        }
    }

    pub(crate) fn scenario(file: &str, field: &str, message: impl Into<String>) -> Self {
        Error::Scenario {
            file: file.to_string(),
            field: field.to_string(),
            message: message.into(),
        }
    }

    pub(crate) fn urdf(file: &str, element: &str, message: impl Into<String>) -> Self {
        Error::Urdf {
            file: file.to_string(),
            element: element.to_string(),
            message: message.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
