//! Where scenario text comes from and how its errors are located: the default scenarios, file
//! discovery, and the TOML error → (file, field, line) mapping of scenario files.

use std::path::PathBuf;

use crate::error::{Error, Result};

/// The default scenarios run by `flexarm` with no arguments (the paper's scenario I and II
/// with well-posed references; `docs/CONTROLLER.md`), embedded in the binary
/// (`crate::embedded`).
pub const DEFAULT_SCENARIOS: [&str; 2] =
    ["scenarios/paper_sine.toml", "scenarios/paper_square.toml"];

/// A TOML parse error of `text` (from `source`) as a scenario error naming the dotted key and
/// the line where the parser stopped (`controller.gains.c1 (line 12)`; on a line without a key
/// its table, `controller (line 3)`), or the line alone before any key or table
/// ([`crate::error::toml_key_at`]).
pub fn toml_error(text: &str, source: &str, e: &toml::de::Error) -> Error {
    let line = crate::text::toml_error_line(text, e);
    let field = line.map_or("file".to_string(), |l| {
        match crate::error::toml_key_at(text, l, &[]) {
            Some(key) => format!("{key} (line {l})"),
            None => format!("line {l}"),
        }
    });
    Error::scenario(source, &field, plain_words(e.message().trim()))
}

/// serde's type names in a TOML error in words a scenario's author reads (`expected u64` →
/// `expected a whole number ≥ 0`).
pub fn plain_words(message: &str) -> String {
    let mut m = message.to_string();
    for t in ["u64", "u32", "usize", "u16", "u8"] {
        m = m.replace(&format!("expected {t}"), "expected a whole number ≥ 0");
    }
    m.replace("expected f64", "expected a number")
        .replace("expected i64", "expected a whole number")
}

/// Collects scenario files: files as given, folders expanded to their `*.toml` (sorted).
pub fn collect_files(paths: &[PathBuf]) -> Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| Error::io(p, e))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "toml"))
                .collect();
            v.sort();
            out.extend(v);
        } else if p.exists() {
            out.push(p.clone());
        } else {
            return Err(Error::Usage(format!(
                "{}: no such scenario file or folder",
                p.display()
            )));
        }
    }
    Ok(out)
}
