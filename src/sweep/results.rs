//! `results.csv`, the one table a sweep writes: its columns, its CSV dialect (RFC 4180
//! quoting) and its reading back for the summary and the plots. Every writer and reader of the
//! file uses this module.

use std::io::BufRead;
use std::path::Path;

use crate::error::{Error, Result};

/// The columns of `results.csv` that are not axes or metrics: `case` first, then (after the
/// axis columns) these four.
pub const FIXED_COLUMNS: [&str; 5] = ["case", "plant", "controller", "status", "message"];

/// The statuses of `results.csv`, in the order the summary counts them.
pub const STATUSES: [&str; 6] = [
    "ok",
    "escaped",
    "diverged",
    "barrier_stop",
    "stopped",
    "error",
];

/// Failing cases listed in the summary.
pub const MAX_FAILURES_LISTED: usize = 20;

/// A CSV field: quoted (with doubled quotes) when it holds a comma or a quote (RFC 4180).
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The fields of one CSV line written by [`csv_field`].
pub fn parse_csv_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', true) => quoted = false,
            ('"', false) if cur.is_empty() => quoted = true,
            (',', false) => out.push(std::mem::take(&mut cur)),
            (c, _) => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// The header line of `results.csv` (with its newline): `case`, the axis columns, the other
/// [`FIXED_COLUMNS`], the metric columns.
pub fn header(axis_columns: &[&str], metric_columns: &[String]) -> String {
    let mut cols: Vec<&str> = vec![FIXED_COLUMNS[0]];
    cols.extend(axis_columns);
    cols.extend(&FIXED_COLUMNS[1..]);
    cols.extend(metric_columns.iter().map(String::as_str));
    let mut s = cols
        .iter()
        .map(|c| csv_field(c))
        .collect::<Vec<_>>()
        .join(",");
    s.push('\n');
    s
}

/// `results.csv` read back: per row its case, status and metrics (NaN when empty).
pub struct Results {
    pub metric_names: Vec<String>,
    pub case: Vec<u64>,
    /// Index into [`STATUSES`].
    pub status: Vec<u8>,
    /// The axis labels of each row (only the failures keep theirs: see `failures`).
    pub failures: Vec<(u64, Vec<String>, String, String)>,
    /// `metrics[m][row]`: metric m of row `row`.
    pub metrics: Vec<Vec<f64>>,
}

impl Results {
    /// Reads `results.csv` (written for a sweep of `n_axes` axes).
    pub fn read(path: &Path, n_axes: usize) -> Result<Results> {
        let f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
        let mut lines = std::io::BufReader::new(f).lines();
        let header = match lines.next() {
            Some(l) => parse_csv_line(&l.map_err(|e| Error::io(path, e))?),
            None => return Err(Error::Failed(format!("{}: empty", path.display()))),
        };
        let first_metric = 1 + n_axes + 4;
        let metric_names = header.get(first_metric..).unwrap_or_default().to_vec();
        let mut r = Results {
            metrics: vec![Vec::new(); metric_names.len()],
            metric_names,
            case: Vec::new(),
            status: Vec::new(),
            failures: Vec::new(),
        };
        for line in lines {
            let line = line.map_err(|e| Error::io(path, e))?;
            let f = parse_csv_line(&line);
            if f.len() != header.len() {
                return Err(Error::Failed(format!(
                    "{}: a row of {} fields under a header of {}",
                    path.display(),
                    f.len(),
                    header.len()
                )));
            }
            let case: u64 = f[0].parse().map_err(|_| {
                Error::Failed(format!(
                    "{}: case '{}' is not a number",
                    path.display(),
                    f[0]
                ))
            })?;
            let st = STATUSES
                .iter()
                .position(|s| *s == f[1 + n_axes + 2])
                .unwrap_or(STATUSES.len() - 1) as u8;
            if st != 0 && r.failures.len() < MAX_FAILURES_LISTED {
                r.failures.push((
                    case,
                    f[1..1 + n_axes].to_vec(),
                    STATUSES[st as usize].to_string(),
                    f[1 + n_axes + 3].clone(),
                ));
            }
            r.case.push(case);
            r.status.push(st);
            for (m, col) in r.metrics.iter_mut().enumerate() {
                col.push(f[first_metric + m].parse().unwrap_or(f64::NAN));
            }
        }
        Ok(r)
    }

    /// Rows whose run completed (`ok` or `escaped`).
    pub fn completed(&self, row: usize) -> bool {
        self.status[row] <= 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fields with commas and quotes are quoted and read back as written; plain ones are not
    /// quoted (RFC 4180).
    #[test]
    fn csv_fields_round_trip() {
        let fields = ["12", "", "a,b", "say \"hi\", twice", "plain"];
        let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
        let line = line.join(",");
        assert_eq!(line, "12,,\"a,b\",\"say \"\"hi\"\", twice\",plain");
        assert_eq!(parse_csv_line(&line), fields);
    }
}
