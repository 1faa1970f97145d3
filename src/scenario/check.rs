//! Field checks shared by the scenario's resolution and its physics section: each error names
//! the file and the field.

use crate::error::{Error, Result};

/// Field checks that name the file in their errors.
pub(crate) struct Check<'a> {
    pub source: &'a str,
}

impl Check<'_> {
    pub fn bad(&self, field: &str, msg: String) -> Error {
        Error::scenario(self.source, field, msg)
    }

    pub fn positive(&self, field: &str, v: f64, unit: &str) -> Result<()> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.bad(field, format!("{v}: must be a finite number > 0 ({unit})")))
        }
    }

    pub fn finite(&self, field: &str, v: f64) -> Result<()> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.bad(field, format!("{v}: must be a finite number")))
        }
    }
}
