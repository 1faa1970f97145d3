//! Running a sweep: cases handed out in order to the worker threads (rayon), each row written
//! in case order as soon as the rows before it are, at most [`WINDOW`] cases ahead, so memory
//! stays flat in the number of cases, `results.csv` is byte-identical whatever the thread
//! count, and a killed run leaves the rows of its finished cases (resumed by `--resume`,
//! [`partial`]); shards (`--shard K/N`: the cases k with k mod N = K) and their merge.

use std::collections::BTreeMap;
use std::io::{BufRead, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Condvar, Mutex};

use rayon::prelude::*;

use super::partial;
use super::results::{csv_field, header, parse_csv_line, Results};
use super::Sweep;
use crate::error::{Error, Result};
use crate::report::in_temp_dir;
use crate::scenario::Scenario;
use crate::sim::RunOutput;

/// At most this many cases are taken beyond the first whose row is not written yet, so the
/// rows waiting for an earlier case stay few (memory flat in the number of cases).
pub const WINDOW: u64 = 4096;

/// Keys of `metrics.json` that `results.csv` writes in its own columns (`plant`,
/// `controller`, `status`, `message`) or leaves out (the scenario's name is the base's).
const IDENTITY_KEYS: [&str; 5] = [
    "scenario",
    "plant",
    "controller",
    "completed",
    "stop_reason",
];

/// The progress bar of a sweep: one bar over every tick, the finished cases as message.
const BAR: &str = "sweep [{bar:36}] {percent:>3}% {elapsed_precise} eta {eta} {msg}";

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// `Some((k, n))`: run only the cases i with i mod n = k (`--shard K/N`).
    pub shard: Option<(u64, u64)>,
    /// Write every case's trajectory, metrics and scenario under `runs/case_<k>/`.
    pub keep_trajectories: bool,
    /// Refuse to start above this many ticks in all (`--max-total-ticks`).
    pub max_total_ticks: f64,
    pub progress: bool,
    pub plots: bool,
    /// Continue the run that the partial folder of this sweep (or shard) holds, if any
    /// (`--resume`); without it, a partial folder is refused.
    pub resume: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions {
            shard: None,
            keep_trajectories: false,
            max_total_ticks: super::DEFAULT_MAX_TOTAL_TICKS,
            progress: false,
            plots: true,
            resume: false,
        }
    }
}

/// What a sweep (or a merge) wrote.
#[derive(Clone, Debug)]
pub struct SweepOutcome {
    pub dir: PathBuf,
    /// Rows written.
    pub rows: u64,
    /// Rows whose status is not `ok`.
    pub not_ok: u64,
    /// Rows kept from an interrupted run (`--resume`; 0 for a merge or a fresh run).
    pub resumed: u64,
    pub files: Vec<PathBuf>,
}

/// `--shard K/N` → (K, N).
pub fn parse_shard(s: &str) -> Result<(u64, u64)> {
    let bad = || {
        Error::Usage(format!(
            "--shard {s}: give K/N with 0 ≤ K < N, e.g. --shard 0/4 … --shard 3/4"
        ))
    };
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    Ok((
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    ))
}

/// The metric columns: the keys of `metrics.json` (without its identity keys) of one-tick runs
/// of `checked`, in order of first appearance (a chain adds per-stage keys, the stiff
/// integrator its step counts, end stops their contacts).
pub fn metric_columns(checked: &[Scenario]) -> Result<Vec<String>> {
    let keys: Vec<Result<Vec<String>>> = checked
        .par_iter()
        .map(|sc| {
            let s = sc.modified(|s| s.timing.duration_s = s.timing.period_s)?;
            let out = s.run(&mut |_| {})?;
            Ok(crate::report::metrics_entries(&s, s.plant_name(), &out)
                .into_iter()
                .map(|(k, _)| k)
                .collect())
        })
        .collect();
    let mut cols: Vec<String> = Vec::new();
    let mut last_err = None;
    for k in keys {
        match k {
            Ok(keys) => {
                for k in keys {
                    if !IDENTITY_KEYS.contains(&k.as_str()) && !cols.contains(&k) {
                        cols.push(k);
                    }
                }
            }
            Err(e) => last_err = Some(e),
        }
    }
    match (cols.is_empty(), last_err) {
        (true, Some(e)) => Err(e),
        _ => Ok(cols),
    }
}

/// A run's `status`: `ok`, `escaped` (completed with barrier escapes), `diverged` (the state
/// or an input stopped being finite, or the state passed `sim::STATE_LIMIT`), `barrier_stop` (an escape under `on_escape = "stop"`),
/// `stopped` (any other early end); a case that could not be built or run is `error`.
pub fn status(out: &RunOutput) -> &'static str {
    match &out.stopped {
        Some(Error::NonFinite { .. } | Error::Diverged { .. }) => "diverged",
        Some(Error::BarrierEscape { .. }) => "barrier_stop",
        Some(_) => "stopped",
        None if out.metrics.barrier_escapes > 0 => "escaped",
        None => "ok",
    }
}

/// A metric's cell: numbers in the shortest round-trip form (as `trajectory.csv`), booleans
/// and integers as themselves, null empty.
fn cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::Number(n) if n.is_f64() => {
            let mut s = String::new();
            crate::report::push_number(&mut s, n.as_f64().unwrap_or(f64::NAN));
            s
        }
        serde_json::Value::String(s) => csv_field(s),
        other => other.to_string(),
    }
}

/// One case: built, run, its row (with its newline); the run's output for `--keep-trajectories`.
fn case_row(
    sweep: &Sweep,
    k: u64,
    progress: &mut dyn FnMut(u64),
) -> (String, Option<(Scenario, RunOutput)>) {
    let (labels, sc, table) = sweep.case(k);
    let kind = |section: &str| {
        table
            .get(section)
            .and_then(|t| t.get("kind"))
            .and_then(|v| v.as_str())
            .map(str::to_string)
    };
    let (plant, controller, status, message, entries, kept) = match sc {
        Err(e) => (
            kind("plant").unwrap_or_else(|| "analytic".into()),
            kind("controller").unwrap_or_default(),
            "error",
            e.to_string(),
            Vec::new(),
            None,
        ),
        Ok(sc) => match sc.run(progress) {
            Err(e) => (
                sc.plant_name().to_string(),
                kind("controller").unwrap_or_default(),
                "error",
                e.to_string(),
                Vec::new(),
                None,
            ),
            Ok(out) => {
                let entries = crate::report::metrics_entries(&sc, sc.plant_name(), &out);
                let msg = out
                    .stopped
                    .as_ref()
                    .map(|e| e.to_string())
                    .unwrap_or_default();
                (
                    sc.plant_name().to_string(),
                    out.controller.to_string(),
                    status(&out),
                    msg,
                    entries,
                    Some((sc, out)),
                )
            }
        },
    };
    let mut row = k.to_string();
    for l in &labels {
        row.push(',');
        row.push_str(&csv_field(l));
    }
    for f in [plant.as_str(), controller.as_str(), status] {
        row.push(',');
        row.push_str(&csv_field(f));
    }
    row.push(',');
    row.push_str(&csv_field(&message.replace(['\n', '\r'], " ")));
    for col in &sweep.metric_columns {
        row.push(',');
        if let Some((_, v)) = entries.iter().find(|(key, _)| key == col) {
            row.push_str(&cell(v));
        }
    }
    row.push('\n');
    (row, kept)
}

/// The folder a sweep writes: `<out>/<name>/`, or `<out>/<name>.shard-<K>-of-<N>/` for a shard.
pub fn output_dir(out: &Path, name: &str, shard: Option<(u64, u64)>) -> PathBuf {
    match shard {
        Some((k, n)) => out.join(format!("{name}.shard-{k}-of-{n}")),
        None => out.join(name),
    }
}

/// Checks the options against the sweep (shard, total work) before anything is written;
/// returns this run's case count and ticks.
pub fn check(sweep: &Sweep, opts: &SweepOptions) -> Result<(u64, u64)> {
    let cases = sweep.cases();
    let (k, n) = opts.shard.unwrap_or((0, 1));
    if n == 0 || k >= n {
        return Err(Error::Usage(format!(
            "--shard {k}/{n}: {}: give K/N with N ≥ 1 and 0 ≤ K < N (shards are numbered from 0: --shard 0/{m} … --shard {}/{m})",
            sweep.source,
            if n == 0 { 0 } else { n - 1 },
            m = n.max(1)
        )));
    }
    let t = opts.max_total_ticks;
    if !(t.is_finite() && t >= 1.0) {
        return Err(Error::Usage(format!(
            "--max-total-ticks {t}: must be a finite number ≥ 1"
        )));
    }
    let mine = cases / n + u64::from(k < cases % n);
    let ticks = sweep.total_ticks(k, n);
    if ticks as f64 > t {
        let all = if n == 1 {
            ticks
        } else {
            sweep.total_ticks(0, 1)
        };
        return Err(Error::Usage(format!(
            "{}: {mine} cases of about {:.3e} ticks in all ({:.3e} for the whole sweep of {cases} cases) is above --max-total-ticks = {t:.3e} (default {:.0e}): shorten timing.duration_s, coarsen the axes, split it with --shard K/N, or raise --max-total-ticks",
            sweep.source,
            ticks as f64,
            all as f64,
            super::DEFAULT_MAX_TOTAL_TICKS
        )));
    }
    Ok((mine, ticks))
}

/// Runs a sweep (or its shard) into [`output_dir`]: `sweep.toml` (resolved), `base.toml` (the
/// base scenario with `[set]`), `results.csv`, and for a whole sweep `summary.md` and the plots,
/// for a shard `shard.json`. The folder is written in its partial folder
/// ([`partial::partial_dir`]) and renamed at the end, so an existing result is replaced whole
/// and nothing is written before the checks pass; a killed run leaves the partial folder, which
/// `opts.resume` continues (and which a run without it refuses to overwrite).
pub fn run(sweep: &Sweep, out: &Path, opts: &SweepOptions) -> Result<SweepOutcome> {
    let (mine, ticks) = check(sweep, opts)?;
    let dir = output_dir(out, &sweep.spec.name, opts.shard);
    let (k0, n) = opts.shard.unwrap_or((0, 1));
    let resolved = sweep.resolved_toml();
    let base = sweep.base_toml();
    let axes: Vec<&str> = sweep
        .layout
        .axes
        .iter()
        .map(|a| a.column.as_str())
        .collect();
    let header = header(&axes, &sweep.metric_columns);
    let manifest =
        partial::Manifest::new(sweep, (k0, n), opts.keep_trajectories, &resolved, &base)?;
    let start = partial::Start {
        files: [("sweep.toml", &resolved), ("base.toml", &base)],
        header: &header,
        n_axes: axes.len(),
        source: &sweep.source,
    };
    let part = partial::open(&dir, &manifest, opts.resume, &start)?;
    let tmp = part.dir.clone();
    let csv_path = tmp.join("results.csv");
    let resumed = part.rows;
    let bar = crate::progress::bar(ticks, opts.progress, BAR);
    bar.set_position((u128::from(ticks) * u128::from(resumed) / u128::from(mine.max(1))) as u64);
    let done = AtomicU64::new(resumed);
    let width = sweep.cases().saturating_sub(1).to_string().len();
    // Rows are handed out in case order and written in case order as soon as every earlier
    // one is: a kill loses only the cases running (and any finished after the first of them).
    let queue = Mutex::new(Queue {
        take: resumed,
        write: resumed,
        pending: BTreeMap::new(),
        error: None,
        not_ok: part.not_ok,
        csv: &part.csv,
    });
    let turn = Condvar::new();
    let lock = || queue.lock().unwrap_or_else(|e| e.into_inner());
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads() {
            s.spawn(|_| loop {
                let i = {
                    let mut q = lock();
                    while q.error.is_none() && q.take < mine && q.take - q.write >= WINDOW {
                        q = turn.wait(q).unwrap_or_else(|e| e.into_inner());
                    }
                    if q.error.is_some() || q.take >= mine {
                        return;
                    }
                    q.take += 1;
                    q.take - 1
                };
                let k = k0 + i * n;
                let mut last = 0u64;
                let (row, kept) = case_row(sweep, k, &mut |t| {
                    bar.inc(t.saturating_sub(last));
                    last = last.max(t);
                });
                bar.inc(sweep.ticks(k).saturating_sub(last));
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                bar.set_message(format!("{d}/{mine} cases"));
                let written = match (opts.keep_trajectories, kept) {
                    (true, Some((sc, out))) => {
                        let d = tmp.join("runs").join(format!("case_{k:0width$}"));
                        crate::report::write_run(&d, &sc, sc.plant_name(), &out, false).map(drop)
                    }
                    _ => Ok(()),
                };
                let mut q = lock();
                match written {
                    Ok(()) => q.put(i, row, sweep.layout.axes.len(), &csv_path),
                    Err(e) => q.error = q.error.take().or(Some(e)),
                }
                turn.notify_all();
            });
        }
    });
    let q = queue.into_inner().unwrap_or_else(|e| e.into_inner());
    if let Some(e) = q.error {
        return Err(e);
    }
    let not_ok = q.not_ok;
    bar.finish_and_clear();
    let mut files = vec![
        "sweep.toml".into(),
        "base.toml".into(),
        "results.csv".into(),
    ];
    if let Some((k, n)) = opts.shard {
        let manifest = serde_json::json!({
            "sweep": sweep.spec.name,
            "hash": super::identity(&resolved, &base),
            "shard": k,
            "shards": n,
            "cases": sweep.cases(),
            "rows": mine,
        });
        let text = serde_json::to_string_pretty(&manifest).expect("JSON serialises") + "\n";
        write(&tmp.join("shard.json"), text.as_bytes())?;
        files.push("shard.json".into());
    } else {
        files.extend(write_reports(
            &tmp,
            &sweep.resolved_spec(),
            &sweep.layout,
            &csv_path,
            opts.plots,
        )?);
    }
    part.finish(&dir)?;
    Ok(SweepOutcome {
        dir: dir.clone(),
        rows: mine,
        not_ok,
        resumed,
        files: files.into_iter().map(|f: String| dir.join(f)).collect(),
    })
}

/// The rows of a run between their cases and `results.csv`: cases are taken in order
/// (`take`), rows written in order (`write`), those finished early wait in `pending`.
struct Queue<'a> {
    take: u64,
    write: u64,
    pending: BTreeMap<u64, String>,
    error: Option<Error>,
    not_ok: u64,
    csv: &'a std::fs::File,
}

impl Queue<'_> {
    /// Row `i` of this run is done: writes it and every waiting row after it, one `write`
    /// per row (no buffer), so a kill leaves whole rows and at most a torn last one.
    fn put(&mut self, i: u64, row: String, n_axes: usize, path: &Path) {
        self.pending.insert(i, row);
        while let Some(row) = self.pending.remove(&self.write) {
            if let Err(e) = (&*self.csv).write_all(row.as_bytes()) {
                self.error = self.error.take().or(Some(Error::io(path, e)));
                return;
            }
            if !row_is_ok(&row, n_axes) {
                self.not_ok += 1;
            }
            self.write += 1;
        }
    }
}

/// The row's status is `ok` (its field after the axes, plant and controller).
/// `summary.md` and (with `plots`) the plots, into `dir`, from the `results.csv` at `csv`, so
/// that a merge of shards writes exactly what one unsharded run writes; the file names.
fn write_reports(
    dir: &Path,
    spec: &super::SweepSpec,
    layout: &super::Layout,
    csv: &Path,
    plots: bool,
) -> Result<Vec<String>> {
    let r = Results::read(csv, layout.axes.len())?;
    let mut files = vec![super::summary::write(dir, spec, layout, &r)?];
    if plots {
        files.extend(super::plot::write_all(dir, spec, layout, &r)?);
    }
    Ok(files)
}

fn row_is_ok(row: &str, n_axes: usize) -> bool {
    parse_csv_line(row.trim_end())
        .get(1 + n_axes + 2)
        .is_some_and(|s| s == "ok")
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// One shard folder as `merge` reads it.
struct Shard {
    dir: PathBuf,
    k: u64,
    n: u64,
    cases: u64,
    hash: String,
    sweep_toml: String,
    base_toml: String,
}

fn read_shard(dir: &Path) -> Result<Shard> {
    let read = |f: &str| {
        let p = dir.join(f);
        std::fs::read_to_string(&p).map_err(|e| {
            Error::Usage(format!(
                "{}: not a shard folder ({f}: {e}); give the folders written by `flexarm sweep FILE --shard K/N`",
                dir.display()
            ))
        })
    };
    let manifest: serde_json::Value = serde_json::from_str(&read("shard.json")?)
        .map_err(|e| Error::Usage(format!("{}: shard.json: {e}", dir.display())))?;
    let get = |k: &str| {
        manifest.get(k).and_then(|v| v.as_u64()).ok_or_else(|| {
            Error::Usage(format!("{}: shard.json has no number '{k}'", dir.display()))
        })
    };
    let shard = Shard {
        dir: dir.to_path_buf(),
        k: get("shard")?,
        n: get("shards")?,
        cases: get("cases")?,
        hash: manifest
            .get("hash")
            .and_then(|v| v.as_str())
            .unwrap_or_default()
            .to_string(),
        sweep_toml: read("sweep.toml")?,
        base_toml: read("base.toml")?,
    };
    let h = super::identity(&shard.sweep_toml, &shard.base_toml);
    if h != shard.hash {
        return Err(Error::Usage(format!(
            "{}: sweep.toml or base.toml changed after the shard ran (hash {h}, shard.json says {}); re-run the shard",
            dir.display(),
            shard.hash
        )));
    }
    Ok(shard)
}

/// Merges shard folders into one sweep folder `<out>/<name>/`: checks that they are shards of
/// the same sweep (same hash of `sweep.toml` and `base.toml`, same N) and that together they
/// hold every case exactly once, then writes the `results.csv` an unsharded run writes
/// (byte-identical), `summary.md` and the plots.
pub fn merge(dirs: &[PathBuf], out: &Path, plots: bool) -> Result<SweepOutcome> {
    if dirs.is_empty() {
        return Err(Error::Usage(
            "sweep merge: give the shard folders (e.g. results/<name>.shard-*)".into(),
        ));
    }
    let shards = dirs
        .iter()
        .map(|d| read_shard(d))
        .collect::<Result<Vec<_>>>()?;
    let first = &shards[0];
    for s in &shards[1..] {
        if s.hash != first.hash {
            return Err(Error::Usage(format!(
                "{} and {}: shards of different sweeps (hash {} vs {}): merge only the shards of one run",
                first.dir.display(),
                s.dir.display(),
                first.hash,
                s.hash
            )));
        }
        if s.n != first.n || s.cases != first.cases {
            return Err(Error::Usage(format!(
                "{} is shard {}/{}, {} is {}/{}: merge the shards of one split",
                first.dir.display(),
                first.k,
                first.n,
                s.dir.display(),
                s.k,
                s.n
            )));
        }
    }
    let n = first.n;
    let mut by_k: Vec<Option<&Shard>> = vec![None; n as usize];
    for s in &shards {
        match by_k.get_mut(s.k as usize) {
            Some(slot @ None) => *slot = Some(s),
            Some(Some(other)) => {
                return Err(Error::Usage(format!(
                    "shard {}/{n} given twice ({} and {}): give each shard once",
                    s.k,
                    other.dir.display(),
                    s.dir.display()
                )))
            }
            None => {
                return Err(Error::Usage(format!(
                    "{}: shard {} of {n} is out of range",
                    s.dir.display(),
                    s.k
                )))
            }
        }
    }
    let missing: Vec<String> = (0..n)
        .filter(|&k| by_k[k as usize].is_none())
        .map(|k| format!("{k}/{n}"))
        .collect();
    if !missing.is_empty() {
        return Err(Error::Usage(format!(
            "missing shard(s) {}: run them (flexarm sweep FILE --shard K/N) and merge every one",
            missing.join(", ")
        )));
    }
    let source = first.dir.join("sweep.toml").display().to_string();
    let spec: super::SweepSpec = toml::from_str(&first.sweep_toml)
        .map_err(|e| crate::scenario::toml_error(&first.sweep_toml, &source, &e))?;
    let layout = super::Layout::new(&spec, &source)?;
    if layout.cases() != first.cases {
        return Err(Error::Usage(format!(
            "{source}: {} cases, shard.json says {}",
            layout.cases(),
            first.cases
        )));
    }
    let dir = output_dir(out, &spec.name, None);
    let n_axes = layout.axes.len();
    in_temp_dir(&dir, |tmp| {
        write(&tmp.join("sweep.toml"), first.sweep_toml.as_bytes())?;
        write(&tmp.join("base.toml"), first.base_toml.as_bytes())?;
        let mut readers = Vec::new();
        let mut header: Option<String> = None;
        for s in by_k.iter().flatten() {
            let p = s.dir.join("results.csv");
            let f = std::fs::File::open(&p).map_err(|e| Error::io(&p, e))?;
            let mut r = std::io::BufReader::new(f);
            let mut h = String::new();
            r.read_line(&mut h).map_err(|e| Error::io(&p, e))?;
            match &header {
                None => header = Some(h),
                Some(h0) if *h0 != h => {
                    return Err(Error::Usage(format!(
                    "{}: its header differs from the first shard's: shards of different builds?",
                    p.display()
                )))
                }
                _ => {}
            }
            readers.push((p, r));
        }
        let csv_path = tmp.join("results.csv");
        let file = std::fs::File::create(&csv_path).map_err(|e| Error::io(&csv_path, e))?;
        let mut w = BufWriter::new(file);
        let io = |e: std::io::Error| Error::io(&csv_path, e);
        w.write_all(header.unwrap_or_default().as_bytes())
            .map_err(io)?;
        let mut line = String::new();
        let mut not_ok = 0;
        for i in 0..first.cases {
            let (p, r) = &mut readers[(i % n) as usize];
            line.clear();
            r.read_line(&mut line).map_err(|e| Error::io(&*p, e))?;
            let idx = line.split(',').next().unwrap_or("");
            if idx != i.to_string() {
                return Err(Error::Usage(format!(
                    "{}: expected case {i}, found {}: the shard is incomplete or was edited; re-run it",
                    p.display(),
                    if line.is_empty() { "the end of the file" } else { idx }
                )));
            }
            if !row_is_ok(&line, n_axes) {
                not_ok += 1;
            }
            w.write_all(line.as_bytes()).map_err(io)?;
        }
        for (p, r) in &mut readers {
            line.clear();
            if r.read_line(&mut line).map_err(|e| Error::io(&*p, e))? > 0 {
                return Err(Error::Usage(format!(
                    "{}: rows beyond the sweep's {} cases: the shard was edited; re-run it",
                    p.display(),
                    first.cases
                )));
            }
        }
        w.flush().map_err(io)?;
        drop(w);
        let mut files: Vec<String> = vec![
            "sweep.toml".into(),
            "base.toml".into(),
            "results.csv".into(),
        ];
        files.extend(write_reports(tmp, &spec, &layout, &csv_path, plots)?);
        Ok(SweepOutcome {
            dir: dir.clone(),
            rows: first.cases,
            not_ok,
            resumed: 0,
            files: files.into_iter().map(|f| dir.join(f)).collect(),
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `--shard K/N` parses; anything else is a usage error (exit 2).
    #[test]
    fn shard_argument() {
        assert_eq!(parse_shard("3/8").unwrap(), (3, 8));
        for bad in ["3", "a/2", "1/", "-1/2"] {
            assert_eq!(parse_shard(bad).unwrap_err().exit_code(), 2, "{bad}");
        }
    }
}
