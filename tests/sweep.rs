//! `flexarm sweep`: through the library (case numbering, draws) and through the binary
//! (thread-count and shard independence of results.csv, refusals before any output, failing
//! cases as rows). Every sweep here is short (analytic plant, ≤ 0.1 s per case).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use flexarm::sweep::{Layout, SweepSpec};

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-sweep-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn flexarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .output()
        .unwrap()
}

/// A shipped scenario's absolute path, for `base = ...`.
fn shipped(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

/// Writes a sweep file `name.toml` into `dir` with `base` = the paper's sine and `body`.
fn sweep_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    let text = format!(
        "name = \"{name}\"\nbase = \"{}\"\n{body}",
        shipped("paper_sine")
    );
    std::fs::write(&p, text).unwrap();
    p
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `flexarm sweep -q --no-plots -o OUT FILE`, which must succeed.
fn sweep_ok(out: &Path, file: &Path) {
    ok(&flexarm(&[
        "sweep",
        "-q",
        "--no-plots",
        "-o",
        s(out),
        s(file),
    ]));
}

/// `flexarm sweep -q -o OUT merge DIR...`.
fn merge(out: &Path, dirs: &[&str]) -> Output {
    let mut args = vec!["sweep", "-q", "-o", s(out), "merge"];
    args.extend(dirs);
    flexarm(&args)
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}: {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A mixed sweep (3 grid points × 3 draws, 0.05 s each).
const MIXED: &str = r#"
seed = 7
samples = 3
[set.timing]
duration_s = 0.05
[[axis]]
field = "plant.stiffness_scale"
values = [0.8, 1.0, 1.2]
[[axis]]
field = "plant.disturbance.amplitude"
draw = { dist = "uniform", low = 0.0, high = 1.0 }
"#;

/// The same sweep with 1 and with 2 worker threads writes the same results.csv, byte for
/// byte (rows in case order, numbers in shortest round-trip form).
#[test]
fn results_csv_is_byte_identical_with_1_and_2_threads() {
    let dir = scratch("threads");
    let f = sweep_file(&dir, "mixed", MIXED);
    let (o1, o2) = (dir.join("j1"), dir.join("j2"));
    ok(&flexarm(&[
        "sweep",
        "-q",
        "--no-plots",
        "-j",
        "1",
        "-o",
        s(&o1),
        s(&f),
    ]));
    ok(&flexarm(&[
        "sweep",
        "-q",
        "--no-plots",
        "-j",
        "2",
        "-o",
        s(&o2),
        s(&f),
    ]));
    let a = std::fs::read(o1.join("mixed/results.csv")).unwrap();
    let b = std::fs::read(o2.join("mixed/results.csv")).unwrap();
    assert_eq!(a, b);
    let text = String::from_utf8(a).unwrap();
    assert_eq!(text.lines().count(), 1 + 9, "{text}");
    assert!(text.starts_with(
        "case,plant.stiffness_scale,plant.disturbance.amplitude,plant,controller,status,message,max_abs_e1_deg,"
    ));
}

/// Three shards run as three processes at once, then merged: results.csv and summary.md are
/// byte-identical to the unsharded run's. Merging two shards only, or a shard twice, or
/// shards of another sweep, is refused (exit 2).
#[test]
fn shards_run_as_processes_merge_to_the_unsharded_run() {
    let dir = scratch("shards");
    // A relative base, as the shipped sweep files have: the summary of the merge (read back
    // from sweep.toml) must name it as the unsharded run's does.
    std::fs::copy(shipped("paper_sine"), dir.join("paper_sine.toml")).unwrap();
    let f = dir.join("mixed.toml");
    std::fs::write(
        &f,
        format!("name = \"mixed\"\nbase = \"paper_sine.toml\"\n{MIXED}"),
    )
    .unwrap();
    let whole = dir.join("whole");
    let shards = dir.join("shards");
    sweep_ok(&whole, &f);
    let children: Vec<_> = (0..3)
        .map(|k| {
            Command::new(env!("CARGO_BIN_EXE_flexarm"))
                .args(["sweep", "-q", "-j", "1", "-o", s(&shards), s(&f)])
                .args(["--shard", &format!("{k}/3")])
                .output()
        })
        .collect();
    for c in children {
        ok(&c.unwrap());
    }
    let parts: Vec<String> = (0..3)
        .map(|k| s(&shards.join(format!("mixed.shard-{k}-of-3"))).to_string())
        .collect();
    let merged = dir.join("merged");
    let all: Vec<&str> = parts.iter().map(String::as_str).collect();
    ok(&merge(&merged, &all));
    for file in ["results.csv", "summary.md"] {
        assert_eq!(
            std::fs::read(whole.join("mixed").join(file)).unwrap(),
            std::fs::read(merged.join("mixed").join(file)).unwrap(),
            "{file}"
        );
    }
    // Two of three shards.
    let o = merge(&merged, &[&parts[0], &parts[1]]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing shard(s) 2/3"));
    // A shard twice.
    let o = merge(&merged, &[&parts[0], &parts[0], &parts[1]]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("given twice"));
    // A shard of another sweep (another seed).
    let g = sweep_file(&dir, "mixed", &MIXED.replace("seed = 7", "seed = 8"));
    let other = dir.join("other");
    ok(&flexarm(&[
        "sweep",
        "-q",
        "-o",
        s(&other),
        "--shard",
        "2/3",
        s(&g),
    ]));
    let o2 = other.join("mixed.shard-2-of-3");
    let o = merge(&merged, &[&parts[0], &parts[1], s(&o2)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("different sweeps"));
}

/// Bad sweep files and options stop with exit code 2 and a message naming the file and the
/// field, and write no output folder.
#[test]
fn bad_sweeps_exit_2_naming_the_field_before_writing_anything() {
    let dir = scratch("bad");
    let axis = |a: &str| format!("[set.timing]\nduration_s = 0.01\n[[axis]]\n{a}\n");
    let cases: [(&str, String, &[&str], &[&str]); 7] = [
        (
            "unknown_field",
            axis("field = \"plant.stiffnes_scale\"\nvalues = [1.0]"),
            &[],
            &["axis[0] (plant.stiffnes_scale)", "unknown field `stiffnes_scale`", "fix the axis's field"],
        ),
        (
            "empty_axis",
            axis("field = \"plant.stiffness_scale\"\nvalues = []"),
            &[],
            &["axis[0] (plant.stiffness_scale)", "at least one value"],
        ),
        (
            "out_of_range",
            axis("field = \"plant.stiffness_scale\"\nvalues = [1.0, -0.5]"),
            &[],
            &["axis[0] (plant.stiffness_scale)", "value -0.5", "plant.stiffness_scale: -0.5: must be a finite number > 0"],
        ),
        (
            "bad_range",
            axis("field = \"timing.period_s\"\nrange = { from = 0.0, to = 1e-3, steps = 3, scale = \"log\" }"),
            &[],
            &["axis[0] (timing.period_s)", "both ends must be > 0"],
        ),
        (
            "negative_samples",
            format!("samples = -3\nseed = 1\n{}", axis("field = \"plant.stiffness_scale\"\ndraw = { dist = \"uniform\", low = 0.8, high = 1.2 }")),
            &[],
            &["samples (line", "expected a whole number ≥ 0"],
        ),
        (
            "shard",
            axis("field = \"plant.stiffness_scale\"\nvalues = [1.0]"),
            &["--shard", "2/2"],
            &["--shard 2/2", "0 ≤ K < N"],
        ),
        (
            "too_much_work",
            axis("field = \"plant.stiffness_scale\"\nvalues = [0.9, 1.0, 1.1]"),
            &["--max-total-ticks", "2000"],
            // 3 cases of 0.01 s / 1e-5 s = 1000 ticks each.
            &["3 cases of about 3.000e3 ticks", "--max-total-ticks"],
        ),
    ];
    for (name, body, extra, want) in cases {
        let f = sweep_file(&dir, name, &body);
        let out = dir.join(format!("out-{name}"));
        let mut args = vec!["sweep", "-q", "-o", s(&out)];
        args.extend(extra);
        args.push(s(&f));
        let o = flexarm(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(s(&f)), "{name}: names the file: {err}");
        for w in want {
            assert!(err.contains(w), "{name}: wants '{w}' in: {err}");
        }
        assert!(!out.exists(), "{name}: wrote {}", out.display());
    }
}

/// A case that diverges is a row with status `diverged` and the stop as its message, and with
/// `--keep-trajectories` a run folder like every case (the
/// barrier ISMC sampled at 1e-3 s, beyond its SMD's forward-Euler limit of about 2e-5 s); a
/// case the scenario refuses (a period that does not divide the duration, at a grid point
/// that is no corner) is a row with status `error` and the scenario's message; the sweep
/// itself succeeds.
#[test]
fn failing_cases_are_rows_with_their_status() {
    let dir = scratch("fail");
    let f = sweep_file(
        &dir,
        "diverge",
        r#"
[set.timing]
coupling = "sampled"
duration_s = 1.0
allow_unstable_step = true
[set.output]
record_every_s = 1e-3
[[axis]]
field = "timing.period_s"
values = [1e-5, 1e-3]
"#,
    );
    let out = dir.join("out");
    let o = flexarm(&[
        "sweep",
        "-q",
        "--no-plots",
        "--keep-trajectories",
        "-o",
        s(&out),
        s(&f),
    ]);
    ok(&o);
    // --keep-trajectories: every case's run folder, the diverged one included (its trajectory
    // up to the stop).
    for case in ["case_0", "case_1"] {
        for file in ["scenario.toml", "trajectory.csv", "metrics.json"] {
            let p = out.join("diverge/runs").join(case).join(file);
            assert!(p.exists(), "{}", p.display());
        }
    }
    let csv = std::fs::read_to_string(out.join("diverge/results.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert!(
        rows[1].starts_with("0,1e-5,analytic,barrier_ismc,ok,,"),
        "{}",
        rows[1]
    );
    assert!(
        rows[2].starts_with("1,0.001,analytic,barrier_ismc,diverged,diverged: |θ̇ of stage 1"),
        "{}",
        rows[2]
    );
    // Periods 1e-3, 4e-3, 2e-3 × durations 0.012, 0.006, 0.008: every corner and every value on
    // the base divides, but 0.006 / 4e-3 = 1.5 does not (case 3·1 + 1 = 4).
    let p = dir.join("refused.toml");
    std::fs::write(
        &p,
        format!(
            r#"base = "{}"
[set.plant]
kind = "analytic"
[set.timing]
duration_s = 0.012
[set.output]
record_every_s = 4e-3
[[axis]]
field = "timing.period_s"
values = [1e-3, 4e-3, 2e-3]
[[axis]]
field = "timing.duration_s"
values = [0.012, 0.006, 0.008]
"#,
            shipped("openloop_sine")
        ),
    )
    .unwrap();
    sweep_ok(&out, &p);
    let csv = std::fs::read_to_string(out.join("refused/results.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 1 + 9);
    for (k, r) in rows[1..].iter().enumerate() {
        let st = if k == 4 { ",error," } else { ",ok," };
        assert!(r.contains(st), "case {k}: {r}");
    }
    assert!(
        rows[5].contains("timing.duration_s") && rows[5].contains("whole multiple"),
        "{}",
        rows[5]
    );
}

fn layout(toml_text: &str) -> Layout {
    let spec: SweepSpec = toml::from_str(toml_text).unwrap();
    Layout::new(&spec, "test.toml").unwrap()
}

/// Sample mean and variance (n − 1) of `v`.
fn moments(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0),
    )
}

/// The draws of 20 000 cases against their distributions. Tolerances are 5 standard errors
/// of the estimate at n = 20 000 (a correct generator fails one with probability ~6e-7):
/// mean: 5σ/√n; variance: 5·√((μ4 − σ⁴)/n), μ4 the fourth central moment (uniform on a width
/// w: σ² = w²/12, μ4 = w⁴/80; normal: μ4 = 3σ⁴). The log-uniform is checked on ln X, uniform on
/// [ln 0.2, ln 2). The truncated normal keeps every draw in its window.
#[test]
fn draws_match_their_distributions() {
    let l = layout(
        r#"
base = "x.toml"
samples = 20000
seed = 42
[[axis]]
field = "a"
draw = { dist = "uniform", low = 0.8, high = 1.2 }
[[axis]]
field = "b"
draw = { dist = "normal", mean = 0.35, std = 0.1 }
[[axis]]
field = "c"
draw = { dist = "log_uniform", low = 0.2, high = 2.0 }
[[axis]]
field = "d"
draw = { dist = "normal", mean = 0.0, std = 1.0, min = -0.5, max = 2.0 }
"#,
    );
    let n = l.cases();
    assert_eq!(n, 20000);
    let mut cols = vec![Vec::new(); 4];
    for k in 0..n {
        for (i, v) in l.values(k).unwrap().iter().enumerate() {
            cols[i].push(v.as_float().unwrap());
        }
    }
    let nf = n as f64;
    let check = |name: &str, v: &[f64], mean: f64, var: f64, mu4: f64| {
        let (m, s2) = moments(v);
        let tm = 5.0 * (var / nf).sqrt();
        let tv = 5.0 * ((mu4 - var * var) / nf).sqrt();
        assert!((m - mean).abs() < tm, "{name}: mean {m} vs {mean} (±{tm})");
        assert!(
            (s2 - var).abs() < tv,
            "{name}: variance {s2} vs {var} (±{tv})"
        );
    };
    let w: f64 = 0.4;
    check("uniform", &cols[0], 1.0, w * w / 12.0, w.powi(4) / 80.0);
    assert!(cols[0].iter().all(|&x| (0.8..1.2).contains(&x)));
    check("normal", &cols[1], 0.35, 0.01, 3e-4);
    let ln: Vec<f64> = cols[2].iter().map(|x| x.ln()).collect();
    let wl = 10f64.ln();
    check(
        "log_uniform (ln)",
        &ln,
        (0.2f64.ln() + 2f64.ln()) / 2.0,
        wl * wl / 12.0,
        wl.powi(4) / 80.0,
    );
    assert!(cols[3].iter().all(|&x| (-0.5..=2.0).contains(&x)));
    // Deterministic and per case: case 12345 alone draws what it drew in the loop.
    assert_eq!(
        l.values(12345).unwrap()[1].as_float().unwrap(),
        cols[1][12345]
    );
}

/// The grid's case count and order: 2 × 4 × 4 grid points × 2 draws = 64 cases, k = g·2 + s
/// with g row-major (the last grid axis fastest), checked against nested loops; a log range
/// gives exact decades; `paired` gives every grid point the same draws, unpaired different.
#[test]
fn grid_case_count_and_order() {
    let text = r#"
base = "x.toml"
samples = 2
[[axis]]
field = "a"
values = [1, 2]
[[axis]]
field = "b"
range = { from = 1e-5, to = 1e-2, steps = 4, scale = "log" }
[[axis]]
field = "z"
draw = { dist = "uniform", low = 0.0, high = 1.0 }
[[axis]]
field = "c"
values = ["x", "y", "z", "w"]
"#;
    let l = layout(text);
    assert_eq!((l.grid_points, l.samples, l.cases()), (32, 2, 64));
    let mut k = 0;
    for a in 0..2 {
        for b in 0..4 {
            for c in 0..4 {
                for s in 0..2 {
                    assert_eq!(l.grid_indices(k), vec![a, b, c], "case {k}");
                    let v = l.values(k).unwrap();
                    assert_eq!(v[0].as_integer(), Some(a as i64 + 1));
                    assert_eq!(v[3].as_str(), Some(["x", "y", "z", "w"][c]));
                    assert_eq!(k % 2, s);
                    k += 1;
                }
            }
        }
    }
    let b: Vec<f64> = (0..4)
        .map(|i| l.values(i * 8).unwrap()[1].as_float().unwrap())
        .collect();
    assert_eq!(b, vec![1e-5, 1e-4, 1e-3, 1e-2]);
    // Unpaired: grid points 0 and 1 draw differently; paired: the same, sample by sample.
    assert_ne!(l.values(0).unwrap()[2], l.values(2).unwrap()[2]);
    let p = layout(&text.replace("samples = 2", "samples = 2\npaired = true"));
    assert_eq!(p.values(0).unwrap()[2], p.values(2).unwrap()[2]);
    assert_eq!(p.values(1).unwrap()[2], p.values(63).unwrap()[2]);
    assert_ne!(p.values(0).unwrap()[2], p.values(1).unwrap()[2]);
}

/// The ```sh blocks of docs/SWEEPS.md's Slurm section, in order (before the one-node set-up).
fn doc_slurm_blocks() -> Vec<String> {
    let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/SWEEPS.md"))
        .unwrap();
    let section = &doc[doc.find("### Slurm").expect("a Slurm section")..];
    let section = &section[..section.find("**On a single Debian machine**").unwrap()];
    section
        .split("```sh\n")
        .skip(1)
        .map(|b| b[..b.find("```").unwrap()].to_string())
        .collect()
}

/// `text` with each (from, to) replaced; every `from` must occur (so the doc cannot drift
/// away from what this test runs).
fn put_in(text: &str, subs: &[(&str, &str)]) -> String {
    subs.iter().fold(text.to_string(), |t, (from, to)| {
        assert!(
            t.contains(from),
            "docs/SWEEPS.md no longer has '{from}' in:\n{t}"
        );
        t.replace(from, to)
    })
}

/// Runs `script` with bash in `dir` (errexit), which must succeed.
fn bash(dir: &Path, script: &str) {
    let o = Command::new("bash")
        .args(["-euo", "pipefail", "-c", script])
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{script}\n{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Waits (up to 5 min) until `p` exists.
fn wait_for(p: &Path) {
    let t0 = std::time::Instant::now();
    while !p.exists() {
        assert!(
            t0.elapsed().as_secs() < 300,
            "{} did not appear",
            p.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(200));
    }
}

/// Opt-in (`FLEXARM_SLURM_TEST=1`, with `sbatch` on PATH and a running cluster; a one-node
/// cluster is set up in docs/SWEEPS.md): the Slurm section's commands as written there, with
/// only the sweep file, its name and N = 3 put in. Shard 2/3 is killed mid-run (as a
/// preempted task is) and submitted again by the doc's `SHARDS` line, which resumes it; then
/// the doc's job array (whose task 2 finds its shard done) and merge line: the merged
/// results.csv and summary.md equal the unsharded run's, byte for byte.
#[test]
fn slurm_commands_of_the_doc_merge_to_the_unsharded_run() {
    if std::env::var_os("FLEXARM_SLURM_TEST").is_none() {
        eprintln!("skipped: set FLEXARM_SLURM_TEST=1 to submit a job array to Slurm");
        return;
    }
    let dir = scratch("slurm");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    // The doc's relative paths: scripts/sweep.slurm and $PWD/target/release/flexarm.
    std::os::unix::fs::symlink(root.join("scripts"), dir.join("scripts")).unwrap();
    let exe = Path::new(env!("CARGO_BIN_EXE_flexarm"));
    std::fs::create_dir_all(dir.join("target")).unwrap();
    std::os::unix::fs::symlink(exe.parent().unwrap(), dir.join("target/release")).unwrap();
    std::fs::copy(shipped("paper_sine"), dir.join("paper_sine.toml")).unwrap();
    let f = dir.join("small.toml");
    let sweep = killable("2.0");
    std::fs::write(
        &f,
        format!("name = \"small\"\nbase = \"paper_sine.toml\"\n{sweep}"),
    )
    .unwrap();
    let whole = dir.join("whole");
    sweep_ok(&whole, &f);
    let blocks = doc_slurm_blocks();
    assert_eq!(blocks.len(), 2, "{blocks:?}");
    let file = [("scenarios/sweeps/monte_carlo.toml", "small.toml")];
    let array = put_in(
        &blocks[0],
        &[
            file[0],
            ("--array=0-15", "--array=0-2"),
            ("monte_carlo.shard-*-of-16", "small.shard-*-of-3"),
        ],
    );
    let export = array.lines().next().unwrap();
    assert!(export.starts_with("export FLEXARM="), "{export}");
    let again = put_in(
        blocks[1].lines().nth(1).unwrap(),
        &[
            file[0],
            ("--array=5", "--array=2"),
            ("SHARDS=16", "SHARDS=3"),
        ],
    );
    let shards = dir.join("results/shards");
    let partial = shards.join(".small.shard-2-of-3.partial");
    let rows = kill_after(1, &shards, &f, &["--shard", "2/3"], &partial)
        .expect("shard 2/3 was killed before it ended");
    bash(&dir, &format!("{export}\n{again}"));
    wait_for(&shards.join("small.shard-2-of-3"));
    let log = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("slurm-"))
        .expect("the task's slurm-*.out");
    let said = std::fs::read_to_string(&log).unwrap();
    assert!(
        said.contains(&format!("resumed: {rows} of 4 cases")),
        "{said}"
    );
    bash(&dir, &array);
    let merged = dir.join("results/small");
    wait_for(&merged.join("summary.md"));
    for file in ["results.csv", "summary.md"] {
        assert_eq!(
            std::fs::read(whole.join("small").join(file)).unwrap(),
            std::fs::read(merged.join(file)).unwrap(),
            "{file}"
        );
    }
}

/// Every shipped sweep file passes the checks that run before any case (every axis value and
/// corner resolved on its base), with the case count its comment states: 10 × 5 × 2 × 2 × 2,
/// 4 × 4 × 2, 3 controllers × 64 draws, 11 × 2 × 2 twice, 10 × 3, 2 × 2 × 6, 2,000 draws and
/// 5 × 4.
#[test]
fn shipped_sweep_files_pass_their_checks() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/sweeps");
    let mut seen = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let sw = flexarm::sweep::Sweep::from_file(&p).unwrap_or_else(|e| panic!("{e}"));
            seen.push((sw.spec.name.clone(), sw.cases()));
        }
    }
    seen.sort();
    assert_eq!(
        seen,
        vec![
            ("breaking_point".to_string(), 400),
            ("breaking_point_rapier".to_string(), 32),
            ("monte_carlo".to_string(), 192),
            ("nlink_stiffness_2dsfl".to_string(), 44),
            ("nlink_stiffness_chain4".to_string(), 44),
            ("period_controller".to_string(), 30),
            ("rig_sensors".to_string(), 44),
            ("short_cases".to_string(), 2000),
            ("stiffness_disturbance".to_string(), 20),
        ]
    );
}

/// A law registered with the group (`kind = "user"`) runs in a sweep beside the built-in laws:
/// registered as the built-in LQR built by hand (same weights, nominal model and feedforward),
/// its cases' metric columns equal the `lqr` cases' bit for bit, since the same code computes
/// them. An unregistered name is an error naming `controller.name`.
#[test]
fn a_registered_user_law_runs_in_a_sweep_beside_the_builtin_ones() {
    use flexarm::control::{Feedforward, Lqr, LqrWeights};
    use flexarm::scenario::{ArmCache, ResolveOptions, UserLaw};
    use flexarm::sweep::{self, Sweep, SweepOptions};
    use std::sync::Arc;
    let dir = scratch("user_law");
    let file = dir.join("user_law.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"user_law\"\nbase = \"{}\"\n[set.timing]\ncoupling = \"sampled\"\nduration_s = 0.3\n\
             [[axis]]\nfield = \"controller\"\nname = \"law\"\nvalues = [{{ kind = \"lqr\" }}, {{ kind = \"user\", name = \"my_lqr\" }}]\n\
             labels = [\"lqr\", \"my_lqr\"]\n\
             [[axis]]\nfield = \"plant.stiffness_scale\"\nvalues = [0.8, 1.2]\n",
            shipped("lqr_sine")
        ),
    )
    .unwrap();
    let law = UserLaw::new(|sc| {
        let nominal = sc.nominal_params().coefficients();
        Ok(Box::new(
            Lqr::new(LqrWeights::default(), nominal, Feedforward::ModelInverse)
                .map_err(|e| flexarm::Error::Failed(e.to_string()))?,
        ))
    });
    let arms = Arc::new(
        ArmCache::new(ResolveOptions::default())
            .unwrap()
            .with_law("my_lqr", law),
    );
    let sw = Sweep::from_file_in(&file, &arms).unwrap();
    let opts = SweepOptions {
        progress: false,
        plots: false,
        ..Default::default()
    };
    sweep::run::run(&sw, &dir, &opts).unwrap();
    let csv = std::fs::read_to_string(dir.join("user_law/results.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let rms = header.iter().position(|h| *h == "rms_e1_deg").unwrap();
    let law_col = header.iter().position(|h| *h == "law").unwrap();
    // Cases in order: (lqr, 0.8), (lqr, 1.2), (my_lqr, 0.8), (my_lqr, 1.2).
    assert_eq!((rows[0][law_col], rows[2][law_col]), ("lqr", "my_lqr"));
    for k in 0..2 {
        assert_eq!(rows[k][rms], rows[k + 2][rms], "case {k}");
        assert_ne!(rows[k][rms], "");
    }
    // Without the registration the same file is refused, naming the field.
    let e = Sweep::from_file(&file).err().expect("refused");
    assert!(
        e.to_string().contains("controller.name") && e.to_string().contains("my_lqr"),
        "{e}"
    );
}

/// A sweep file that is not there and `-j 0` are usage errors (exit 2) that say what to give;
/// `merge` reports what it merged, not a time (it runs nothing).
#[test]
fn missing_sweep_file_and_zero_jobs_are_usage_errors() {
    let dir = scratch("usage");
    let missing = dir.join("no_such_sweep.toml");
    let o = flexarm(&["sweep", s(&missing), "-o", s(&dir), "-q"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("no_such_sweep.toml") && err.contains("no such file"),
        "{err}"
    );
    let file = sweep_file(&dir, "tiny", "[set.timing]\nduration_s = 0.01\n[[axis]]\nfield = \"plant.stiffness_scale\"\nvalues = [1.0]\n");
    let o = flexarm(&["-j", "0", "sweep", s(&file), "-o", s(&dir), "-q"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--jobs 0"), "{err}");
    let o = flexarm(&[
        "sweep",
        s(&file),
        "--shard",
        "0/1",
        "-o",
        s(&dir.join("sh")),
        "-q",
        "--no-plots",
    ]);
    ok(&o);
    let shards: Vec<String> = std::fs::read_dir(dir.join("sh"))
        .unwrap()
        .map(|e| e.unwrap().path().display().to_string())
        .collect();
    let mut args = vec!["sweep", "-o", s(&dir), "-q", "--no-plots", "merge"];
    args.extend(shards.iter().map(String::as_str));
    let o = flexarm(&args);
    ok(&o);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("merged 1 shard folder(s): 1 cases") && !out.contains(" s;"),
        "{out}"
    );
}

/// [`MIXED`] with 4 draws and `duration_s` per case: twelve cases; at 0.5 s (about 15 ms each)
/// slow enough to be killed between two rows with `-j 1`.
fn killable(duration_s: &str) -> String {
    MIXED
        .replace("seed = 7", "seed = 3")
        .replace("samples = 3", "samples = 4")
        .replace("duration_s = 0.05", &format!("duration_s = {duration_s}"))
}

/// Whole rows (newline-terminated lines after the header) in the file at `p`; 0 if absent.
fn whole_rows(p: &Path) -> u64 {
    std::fs::read(p)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(1) as u64)
        .unwrap_or(0)
}

/// Starts `flexarm sweep -q --no-plots -j 1 -o OUT FILE EXTRA...`, waits until the partial
/// folder `partial` holds at least `k` whole rows, and kills it (SIGKILL); returns the whole
/// rows then, or None if the run ended before it could be killed.
fn kill_after(k: u64, out: &Path, file: &Path, extra: &[&str], partial: &Path) -> Option<u64> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args([
            "sweep",
            "-q",
            "--no-plots",
            "-j",
            "1",
            "-o",
            s(out),
            s(file),
        ])
        .args(extra)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let csv = partial.join("results.csv");
    loop {
        if child.try_wait().unwrap().is_some() {
            return None;
        }
        if csv.is_file() && whole_rows(&csv) >= k {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    Some(whole_rows(&csv))
}

/// `flexarm sweep -q --no-plots -j 2 -o OUT FILE --resume EXTRA...`.
fn resume(out: &Path, file: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "sweep",
        "-q",
        "--no-plots",
        "-j",
        "2",
        "-o",
        s(out),
        s(file),
    ];
    args.push("--resume");
    args.extend(extra);
    flexarm(&args)
}

/// A sweep killed (SIGKILL) after k finished cases, for several k (0: before its first row),
/// then resumed with another thread count, writes the uninterrupted run's results.csv and
/// summary.md byte for byte, keeps every whole row the killed run wrote, and leaves no
/// hidden folder behind.
#[test]
fn killed_sweeps_resume_to_the_uninterrupted_results() {
    let dir = scratch("resume");
    let f = sweep_file(&dir, "kill", &killable("0.5"));
    let whole = dir.join("whole");
    sweep_ok(&whole, &f);
    let mut killed = 0;
    for k in [0, 1, 4, 8] {
        let out = dir.join(format!("k{k}"));
        let partial = out.join(".kill.partial");
        let Some(rows) = kill_after(k, &out, &f, &[], &partial) else {
            continue; // finished before the kill: nothing to resume
        };
        killed += 1;
        assert!(
            rows >= k && !out.join("kill").exists(),
            "k = {k}: {rows} rows"
        );
        let o = resume(&out, &f, &[]);
        ok(&o);
        let said = String::from_utf8_lossy(&o.stdout);
        if rows > 0 {
            assert!(
                said.contains(&format!("resumed: {rows} of 12 cases were done")),
                "k = {k}: {said}"
            );
        }
        for file in ["results.csv", "summary.md"] {
            assert_eq!(
                std::fs::read(whole.join("kill").join(file)).unwrap(),
                std::fs::read(out.join("kill").join(file)).unwrap(),
                "k = {k}: {file}"
            );
        }
        let names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["kill"], "k = {k}");
    }
    assert!(
        killed >= 3,
        "only {killed} of 4 runs could be killed before they ended"
    );
}

/// A shard killed after 2 rows whose last row is then torn (cut mid-line, as a kill during
/// its write leaves it): the resumed shard drops the torn line, runs that case again, and
/// merges with the other shard into the unsharded results.csv byte for byte.
#[test]
fn a_torn_last_row_is_dropped_on_resume() {
    let dir = scratch("torn");
    let f = sweep_file(&dir, "torn", &killable("0.5"));
    let whole = dir.join("whole");
    sweep_ok(&whole, &f);
    let shards = dir.join("shards");
    let partial = shards.join(".torn.shard-1-of-2.partial");
    let rows = kill_after(2, &shards, &f, &["--shard", "1/2"], &partial)
        .expect("the shard was killed before it ended");
    let csv = partial.join("results.csv");
    let mut bytes = std::fs::read(&csv).unwrap();
    bytes.truncate(bytes.iter().rposition(|&b| b == b'\n').unwrap() + 1);
    let header = bytes.iter().position(|&b| b == b'\n').unwrap() + 1;
    assert!(bytes.len() > header + 20 && rows >= 2, "{rows} rows");
    // Cut the last whole row in the middle: the file ends in a torn line.
    let last = bytes[..bytes.len() - 1]
        .iter()
        .rposition(|&b| b == b'\n')
        .unwrap()
        + 1;
    let cut = last + (bytes.len() - last) / 2;
    std::fs::write(&csv, &bytes[..cut]).unwrap();
    let o = resume(&shards, &f, &["--shard", "1/2"]);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stdout)
            .contains(&format!("resumed: {} of 6 cases were done", rows - 1)),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    ok(&flexarm(&[
        "sweep",
        "-q",
        "--no-plots",
        "-o",
        s(&shards),
        "--shard",
        "0/2",
        s(&f),
    ]));
    let merged = dir.join("merged");
    ok(&merge(
        &merged,
        &[
            s(&shards.join("torn.shard-0-of-2")),
            s(&shards.join("torn.shard-1-of-2")),
        ],
    ));
    assert_eq!(
        std::fs::read(whole.join("torn/results.csv")).unwrap(),
        std::fs::read(merged.join("torn/results.csv")).unwrap()
    );
}

/// The leftovers of a killed run: a plain rerun stops (exit 2) naming the partial folder, how
/// to resume it and how to remove it, and leaves it as it was; `--resume` refuses a changed
/// sweep file, a changed base scenario and another binary (exit 2, saying which), and once
/// they are restored it resumes to the uninterrupted results.csv.
#[test]
fn resume_refuses_what_differs_and_a_plain_rerun_names_the_leftovers() {
    let dir = scratch("refuse");
    std::fs::copy(shipped("paper_sine"), dir.join("paper_sine.toml")).unwrap();
    let text = format!(
        "name = \"refuse\"\nbase = \"paper_sine.toml\"\n{}",
        killable("0.5")
    );
    let f = dir.join("refuse.toml");
    std::fs::write(&f, &text).unwrap();
    let whole = dir.join("whole");
    sweep_ok(&whole, &f);
    let out = dir.join("out");
    let partial = out.join(".refuse.partial");
    kill_after(1, &out, &f, &[], &partial).expect("the run was killed before it ended");
    let before = std::fs::read(partial.join("results.csv")).unwrap();
    let refused = |o: Output, what: &str| {
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(s(&partial)), "{what}: {err}");
        err
    };
    let err = refused(
        flexarm(&["sweep", "-q", "--no-plots", "-o", s(&out), s(&f)]),
        "rerun",
    );
    assert!(
        err.contains("interrupted run") && err.contains("--resume") && err.contains("rm -r"),
        "{err}"
    );
    assert_eq!(std::fs::read(partial.join("results.csv")).unwrap(), before);
    // Each file edited in turn, then restored: --resume says what differs.
    let edited_refused = |file: &Path, edited: String, what: &str, words: &[&str]| {
        let orig = std::fs::read(file).unwrap();
        std::fs::write(file, edited).unwrap();
        let err = refused(resume(&out, &f, &[]), what);
        assert!(words.iter().all(|w| err.contains(w)), "{what}: {err}");
        std::fs::write(file, orig).unwrap();
    };
    let seed = text.replace("seed = 3", "seed = 4");
    edited_refused(&f, seed, "seed", &["sweep file", "differs"]);
    let base = dir.join("paper_sine.toml");
    let base_text = std::fs::read_to_string(&base)
        .unwrap()
        .replace("Scenario I:", "Scenario I (edited):");
    edited_refused(&base, base_text, "base", &["base scenario", "differs"]);
    // Another build: the manifest names a build this binary is not.
    let m = partial.join("resume.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    json["build"] = "0123456789abcdef".into();
    edited_refused(&m, json.to_string(), "binary", &["not the binary"]);
    ok(&resume(&out, &f, &[]));
    assert_eq!(
        std::fs::read(whole.join("refuse/results.csv")).unwrap(),
        std::fs::read(out.join("refuse/results.csv")).unwrap()
    );
}
