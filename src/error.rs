//! The one error type of the crate. Dependency errors (urdf-rs, roxmltree, toml, io) are
//! turned into text here so that their types never appear in the public API. Also
//! [`toml_key_at`], which names the field on the line of a TOML error (scenario files and arm
//! specs alike).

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

/// The dotted key written on 1-based line `line` of a TOML text, for error messages that name
/// a field: the line's `key =` (quotes dropped) under the nearest table header at or above it
/// (`controller.gains.c1`); the header alone on a line with no key (a header, blank or comment
/// line); `None` with neither. A table of an array listed in `counted` is numbered from 1 by
/// the `[[name]]` headers up to the line (`counted = ["stage"]`: `stage[2].motor.kt`); any
/// other header is named as written. Headers are recognised by their leading `[`, keys by
/// `=`: a line-based reading (TOML allows more) that is enough to point at the line.
pub fn toml_key_at(text: &str, line: usize, counted: &[&str]) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let upto = lines.get(..line)?;
    let here = upto.last()?.trim();
    let key = here
        .split_once('=')
        .map(|(k, _)| k.trim().trim_matches('"'))
        .filter(|k| !k.is_empty() && !k.starts_with('#') && !k.starts_with('['));
    let table = upto
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['))
        .map(|h| {
            let h = h.trim_matches(|c| c == '[' || c == ']').trim();
            let array = counted
                .iter()
                .find(|a| h == **a || h.strip_prefix(**a).is_some_and(|r| r.starts_with('.')));
            match array {
                Some(a) => {
                    let opens = format!("[[{a}]]");
                    let n = upto.iter().filter(|l| l.trim().starts_with(&opens)).count();
                    h.replacen(a, &format!("{a}[{n}]"), 1)
                }
                None => h.to_string(),
            }
        });
    match (table, key) {
        (Some(t), Some(k)) => Some(format!("{t}.{k}")),
        (None, Some(k)) => Some(k.to_string()),
        (t, None) => t,
    }
}

#[cfg(test)]
mod tests {
    use super::toml_key_at;

    /// Keys under plain tables, quoted keys, a key before any table, a keyless line (its
    /// table, or nothing before any table), a line past the end.
    #[test]
    fn toml_key_at_names_the_key_under_its_table() {
        let t = "name = \"a\"\n\n[controller.gains]\n\"c1\" = 2.0\n# note\n[[reference]]\nkind = \"sine\"\n";
        let at = |l| toml_key_at(t, l, &[]);
        assert_eq!(at(1).as_deref(), Some("name"));
        assert_eq!(at(2), None);
        assert_eq!(at(3).as_deref(), Some("controller.gains"));
        assert_eq!(at(4).as_deref(), Some("controller.gains.c1"));
        assert_eq!(at(5).as_deref(), Some("controller.gains"));
        assert_eq!(at(7).as_deref(), Some("reference.kind"));
        assert_eq!(at(0), None);
        assert_eq!(at(8), None);
    }

    /// A counted array of tables is numbered from 1 by its `[[name]]` headers, sub-tables
    /// included; a table that only starts with the name is not counted.
    #[test]
    fn toml_key_at_numbers_counted_arrays() {
        let t = "[[stage]]\nlength = 1.0\n[stage.motor]\nkt = 1\n[[stage]]\n[stage.motor]\nkt = 2\n[stages_x]\ny = 1\n";
        let at = |l| toml_key_at(t, l, &["stage"]);
        assert_eq!(at(2).as_deref(), Some("stage[1].length"));
        assert_eq!(at(4).as_deref(), Some("stage[1].motor.kt"));
        assert_eq!(at(5).as_deref(), Some("stage[2]"));
        assert_eq!(at(7).as_deref(), Some("stage[2].motor.kt"));
        assert_eq!(at(9).as_deref(), Some("stages_x.y"));
        assert_eq!(toml_key_at(t, 7, &[]).as_deref(), Some("stage.motor.kt"));
    }
}
