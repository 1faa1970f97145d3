//! The folder of a sweep (or shard) that has not finished: `<out>/.<folder>.partial/`, where
//! `<folder>` is the output folder's name (`<name>` or `<name>.shard-K-of-N`). A run writes
//! everything there and renames it to `<out>/<folder>/` at the end; a run that is killed
//! leaves it, and `--resume` continues it.
//!
//! It holds `sweep.toml`, `base.toml`, `results.csv` (the header, then each finished case's
//! row in case order, one `write` per row, so a kill leaves whole rows and at most a torn last
//! line), `runs/` with `--keep-trajectories`, and `resume.json` ([`Manifest`]: what the run
//! is and what ran it). Resuming checks the manifest against this run, keeps the longest
//! prefix of whole rows of the expected cases (a torn or damaged tail is dropped and run
//! again), and appends the rest. `resume.json` is removed before the final rename, so the
//! finished folder is the one an uninterrupted run writes.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::results::parse_csv_line;
use super::Sweep;
use crate::error::{Error, Result};
use crate::report::{in_temp_dir, write_atomic};

/// The manifest of a partial folder.
pub const MANIFEST: &str = "resume.json";

/// `<out>/.<folder>.partial/` for the output folder `dir` = `<out>/<folder>/`.
pub fn partial_dir(dir: &Path) -> PathBuf {
    dir.with_file_name(format!(".{}.partial", file_name(dir)))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// What a partial folder's run is and what ran it; a resume must match it field for field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub sweep: String,
    pub shard: u64,
    pub shards: u64,
    pub cases: u64,
    /// FNV-1a 64 of the resolved `sweep.toml` without its comment lines (the header names
    /// the file as the command line spelled it).
    pub sweep_hash: String,
    /// FNV-1a 64 of `base.toml` (the base scenario with `[set]` merged in).
    pub base_hash: String,
    /// FNV-1a 64 of each URDF file the checked scenarios loaded, by path.
    pub arm_files: BTreeMap<String, String>,
    /// The resolve options (`--strict`, `--max-steps`) as Rust's `Debug` prints them.
    pub options: String,
    pub keep_trajectories: bool,
    /// The crate's version.
    pub version: String,
    /// [`build_hash`] of the running executable.
    pub build: String,
}

impl Manifest {
    /// The manifest of running `sweep` as shard `(k, n)` with `resolved` and `base` as its
    /// `sweep.toml` and `base.toml`.
    pub fn new(
        sweep: &Sweep,
        (k, n): (u64, u64),
        keep_trajectories: bool,
        resolved: &str,
        base: &str,
    ) -> Result<Manifest> {
        let body: Vec<&str> = resolved.lines().filter(|l| !l.starts_with('#')).collect();
        let mut arm_files = BTreeMap::new();
        for f in sweep.base.arms.files() {
            let bytes = std::fs::read(&f).map_err(|e| Error::io(&f, e))?;
            arm_files.insert(f.display().to_string(), hex(fnv1a(&bytes)));
        }
        Ok(Manifest {
            sweep: sweep.spec.name.clone(),
            shard: k,
            shards: n,
            cases: sweep.cases(),
            sweep_hash: hex(fnv1a(body.join("\n").as_bytes())),
            base_hash: hex(fnv1a(base.as_bytes())),
            arm_files,
            options: format!("{:?}", sweep.base.arms.options()),
            keep_trajectories,
            version: env!("CARGO_PKG_VERSION").to_string(),
            build: build_hash(),
        })
    }

    /// `Ok` if `found` (the partial folder `dir`'s manifest) is this run's; else what differs
    /// and what to do.
    fn same_run(&self, found: &Manifest, dir: &Path, source: &str) -> Result<()> {
        let d = dir.display();
        let fix = format!("or remove {d} (rm -r {d}) to start over");
        let refuse = |m: String| Err(Error::Usage(format!("{d}: cannot resume: {m}")));
        if self.sweep_hash != found.sweep_hash
            || (self.sweep.as_str(), self.shard, self.shards, self.cases)
                != (found.sweep.as_str(), found.shard, found.shards, found.cases)
        {
            return refuse(format!(
                "the sweep file {source} differs from the interrupted run's (hash {} vs {}; that run's is {d}/sweep.toml): resume with the sweep file it started with, {fix}",
                self.sweep_hash, found.sweep_hash
            ));
        }
        if self.base_hash != found.base_hash {
            return refuse(format!(
                "the base scenario (with [set]) differs from the interrupted run's (hash {} vs {}; that run's is {d}/base.toml): resume with the base it started with, {fix}",
                self.base_hash, found.base_hash
            ));
        }
        if self.arm_files != found.arm_files {
            let changed: Vec<&str> = self
                .arm_files
                .keys()
                .chain(found.arm_files.keys())
                .filter(|f| self.arm_files.get(*f) != found.arm_files.get(*f))
                .map(String::as_str)
                .collect();
            return refuse(format!(
                "the arm description(s) {} differ from the interrupted run's: resume with the files it started with, {fix}",
                changed.join(", ")
            ));
        }
        if (self.version.as_str(), self.build.as_str())
            != (found.version.as_str(), found.build.as_str())
        {
            return refuse(format!(
                "this flexarm (version {}, build {}) is not the binary that ran the interrupted run (version {}, build {}), whose rows could differ: resume with that binary, {fix}",
                self.version, self.build, found.version, found.build
            ));
        }
        if self.options != found.options || self.keep_trajectories != found.keep_trajectories {
            return refuse(format!(
                "the interrupted run ran with {} and keep_trajectories = {}, this one with {} and {}: give the same --strict, --max-steps and --keep-trajectories, {fix}",
                found.options, found.keep_trajectories, self.options, self.keep_trajectories
            ));
        }
        Ok(())
    }
}

/// FNV-1a, 64 bit (Fowler, Noll, Vo), of `bytes`.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_from(0xcbf2_9ce4_8422_2325, bytes)
}

/// FNV-1a, 64 bit, continued from the hash `h`.
pub fn fnv1a_from(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn hex(h: u64) -> String {
    format!("{h:016x}")
}

/// The identity of the running executable: FNV-1a 64 taken over its bytes eight at a time
/// (each little-endian word xor-ed in, then the multiply; a hash of 60 MB in about 10 ms)
/// and its length, as 16 hex digits; `unknown` if it cannot be read. It tells builds apart;
/// it is not a cryptographic hash.
pub fn build_hash() -> String {
    let exe = if cfg!(target_os = "linux") {
        // The running image, even when the file was rebuilt since it started.
        PathBuf::from("/proc/self/exe")
    } else {
        match std::env::current_exe() {
            Ok(p) => p,
            Err(_) => return "unknown".into(),
        }
    };
    let Ok(bytes) = std::fs::read(exe) else {
        return "unknown".into();
    };
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        h ^= u64::from_le_bytes(w.try_into().expect("chunks of 8"));
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h = fnv1a_from(h, words.remainder());
    hex(fnv1a_from(h, &(bytes.len() as u64).to_le_bytes()))
}

/// An open partial folder: its `results.csv` open for appending, the lock held.
pub struct Partial {
    pub dir: PathBuf,
    pub csv: File,
    /// Rows already in `results.csv` (kept from an interrupted run).
    pub rows: u64,
    /// Of those, rows whose status is not `ok`.
    pub not_ok: u64,
    /// `resume.json`, open and locked while this run writes the folder.
    lock: File,
}

/// What a run writes into its partial folder before its first case: `sweep.toml`,
/// `base.toml`, the header of `results.csv`.
pub struct Start<'a> {
    pub files: [(&'a str, &'a str); 2],
    pub header: &'a str,
    /// Number of axis columns (to tell a row's status).
    pub n_axes: usize,
    /// The sweep file, for messages.
    pub source: &'a str,
}

/// Opens the partial folder of the output folder `dir`: a new one, or with `resume` the one
/// an interrupted run left (checked against `manifest`, its rows recovered). Without
/// `resume`, an existing partial folder is refused with a message that names it and says how
/// to resume or remove it.
pub fn open(dir: &Path, manifest: &Manifest, resume: bool, start: &Start) -> Result<Partial> {
    let pd = partial_dir(dir);
    let d = pd.display();
    let m_path = pd.join(MANIFEST);
    if pd.exists() {
        let lock = match m_path.is_file().then(|| lock(&m_path)).transpose()? {
            Some(Some(lock)) => lock,
            Some(None) => {
                return Err(Error::Usage(format!(
                    "{d}: a sweep is writing it now (another flexarm process holds its lock): wait for it to end, or stop it and resume"
                )))
            }
            None => {
                return Err(Error::Usage(format!(
                    "{d}: left by an interrupted run but not resumable (no {MANIFEST}): remove it (rm -r {d}) and run again"
                )))
            }
        };
        if !resume {
            return Err(Error::Usage(format!(
                "{d}: left by an interrupted run of this sweep ({} of its {} cases written): continue it with the same command and --resume, or remove it (rm -r {d}) to start over",
                count_rows(&pd.join("results.csv")),
                manifest.cases / manifest.shards
                    + u64::from(manifest.shard < manifest.cases % manifest.shards)
            )));
        }
        let text = std::fs::read_to_string(&m_path).map_err(|e| Error::io(&m_path, e))?;
        let found: Manifest = serde_json::from_str(&text).map_err(|e| {
            Error::Usage(format!(
                "{}: {e}: not a manifest this flexarm wrote; remove {d} (rm -r {d}) to start over",
                m_path.display()
            ))
        })?;
        manifest.same_run(&found, &pd, start.source)?;
        // The same bodies (the hashes say so); the header comment names the file as this
        // command line spells it, as an uninterrupted run of it would.
        for (f, text) in start.files {
            write_atomic(&pd.join(f), text.as_bytes())?;
        }
        remove_temp_dirs(&pd.join("runs"));
        let csv_path = pd.join("results.csv");
        let (rows, not_ok) = recover(&csv_path, manifest, start)?;
        let csv = append(&csv_path)?;
        return Ok(Partial {
            dir: pd,
            csv,
            rows,
            not_ok,
            lock,
        });
    }
    // Written whole into a temporary sibling, so a partial folder always has its manifest
    // and the full header.
    in_temp_dir(&pd, |tmp| {
        for (f, text) in start.files {
            write(&tmp.join(f), text.as_bytes())?;
        }
        write(&tmp.join("results.csv"), start.header.as_bytes())?;
        let json = serde_json::to_string_pretty(manifest).expect("JSON serialises") + "\n";
        write(&tmp.join(MANIFEST), json.as_bytes())
    })?;
    let lock = lock(&m_path)?.ok_or_else(|| {
        Error::Usage(format!(
            "{d}: another flexarm process took this sweep's folder as it was made: run one at a time"
        ))
    })?;
    let csv = append(&pd.join("results.csv"))?;
    Ok(Partial {
        dir: pd,
        csv,
        rows: 0,
        not_ok: 0,
        lock,
    })
}

impl Partial {
    /// Ends the run: removes the manifest and renames the folder to `dir` (replacing it).
    pub fn finish(self, dir: &Path) -> Result<()> {
        drop(self.csv);
        let m = self.dir.join(MANIFEST);
        std::fs::remove_file(&m).map_err(|e| Error::io(&m, e))?;
        crate::report::replace_dir(&self.dir, dir)?;
        drop(self.lock);
        Ok(())
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

fn append(path: &Path) -> Result<File> {
    OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| Error::io(path, e))
}

/// `Some(file)` with an exclusive lock (flock(2), released when the file closes or the
/// process dies, SIGKILL included), `None` if another process holds it.
fn lock(path: &Path) -> Result<Option<File>> {
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    #[cfg(unix)]
    {
        use std::os::unix::io::AsRawFd;
        // SAFETY: flock on a descriptor this function owns; no memory is passed.
        if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::WouldBlock {
                return Ok(None);
            }
            return Err(Error::io(path, e));
        }
    }
    Ok(Some(f))
}

/// Lines after the header of the file at `p` that end with a newline (0 if unreadable).
fn count_rows(p: &Path) -> u64 {
    std::fs::read(p)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1) as u64)
        .unwrap_or(0)
}

/// Keeps the longest prefix of `results.csv` at `p` made of the header and whole rows of the
/// run's cases in order (case k0, k0 + n, …, each with every column), truncates the file
/// after it, and returns the rows kept and how many are not `ok`.
fn recover(p: &Path, m: &Manifest, start: &Start) -> Result<(u64, u64)> {
    let io = |e: std::io::Error| Error::io(p, e);
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .open(p)
        .map_err(io)?;
    let mut bytes = Vec::new();
    f.read_to_end(&mut bytes).map_err(io)?;
    if !bytes.starts_with(start.header.as_bytes()) {
        return Err(Error::Usage(format!(
            "{}: its header is not this sweep's: the file was edited; remove {} (rm -r) to start over",
            p.display(),
            p.parent().unwrap_or(p).display()
        )));
    }
    let columns = parse_csv_line(start.header.trim_end()).len();
    let mut end = start.header.len();
    let (mut rows, mut not_ok) = (0u64, 0u64);
    while let Some(nl) = bytes[end..].iter().position(|&b| b == b'\n') {
        let Ok(line) = std::str::from_utf8(&bytes[end..end + nl]) else {
            break;
        };
        let fields = parse_csv_line(line);
        let k = m.shard + rows * m.shards;
        if fields.len() != columns || fields[0] != k.to_string() {
            break;
        }
        if fields.get(1 + start.n_axes + 2).is_none_or(|s| s != "ok") {
            not_ok += 1;
        }
        rows += 1;
        end += nl + 1;
    }
    f.set_len(end as u64).map_err(io)?;
    f.seek(SeekFrom::End(0)).map_err(io)?;
    Ok((rows, not_ok))
}

/// Removes the temporary folders (`.case_<k>.tmp<pid>`) a killed run left in `runs/`.
fn remove_temp_dirs(runs: &Path) {
    let Ok(entries) = std::fs::read_dir(runs) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".tmp") {
            let _ = std::fs::remove_dir_all(e.path());
        }
    }
}

/// Temporary folders that an interrupted write of the output folder `dir` left beside it
/// (`.<folder>.tmp<pid>`, as older flexarm versions and `merge` name them, and
/// `..<folder>.partial.tmp<pid>`): they cannot be resumed; the caller names them.
pub fn stale_temp_dirs(dir: &Path) -> Vec<PathBuf> {
    let name = file_name(dir);
    let parent = dir
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let prefixes = [format!(".{name}.tmp"), format!("..{name}.partial.tmp")];
    let Ok(entries) = std::fs::read_dir(parent) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .flatten()
        .filter(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            prefixes.iter().any(|p| {
                n.strip_prefix(p.as_str())
                    .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
            })
        })
        .map(|e| dir.with_file_name(e.file_name()))
        .collect();
    found.sort();
    found
}
