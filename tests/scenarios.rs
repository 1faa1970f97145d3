//! Scenario files end to end: every shipped file resolves and runs, bad files fail with exit
//! code 2 and a message naming the file and the field, and runs are deterministic.

use std::path::{Path, PathBuf};
use std::process::Command;

use flexarm::app::{run_batch, Animate, BatchOptions};
use flexarm::scenario::{collect_files, Scenario};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Every `scenarios/*.toml` resolves and runs on a 0.3 s horizon (long enough to pass the
/// onset and the first controller transients) with every value it reports finite.
#[test]
fn every_shipped_scenario_runs() {
    let files = collect_files(&[root().join("scenarios")]).unwrap();
    assert!(
        files.len() >= 8,
        "the paper's eight scenario files at least: {files:?}"
    );
    for f in files {
        let s = Scenario::from_file(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let short = s.modified(|sp| sp.timing.duration_s = 0.3).unwrap();
        let out = short.run(&mut |_| {}).unwrap();
        let m = &out.metrics;
        // 3·10⁴ ticks of 1e-5 s: t = k·T carries only round-off (~1e-16 relative).
        assert!(
            (m.duration - 0.3).abs() < 1e-9,
            "{}: ran {} s",
            f.display(),
            m.duration
        );
        // Every metric is a finite number; only the documented optional ones may be null
        // (NaN would also come out as null, so null is checked against that list).
        let may_be_null = [
            "max_abs_e1_deg_after_",
            "max_abs_alpha_deg_after_",
            "max_abs_s1_ratio",
            "max_abs_s2_ratio",
            "first_barrier_escape_s",
        ];
        for (k, v) in m.entries() {
            match v.as_f64() {
                Some(x) => assert!(x.is_finite(), "{}: {k} = {x}", f.display()),
                None => assert!(
                    v.is_null() && may_be_null.iter().any(|p| k.starts_with(p)),
                    "{}: {k} = {v}",
                    f.display()
                ),
            }
        }
        assert!(
            m.max_abs_e1_deg.is_finite()
                && m.rms_e1_deg.is_finite()
                && m.max_abs_vm.is_finite()
                && m.vm_energy.is_finite()
        );
    }
}

/// Each file in `tests/bad_scenarios/` makes the real binary exit with code 2, print no panic,
/// and name the file and the offending field (`expected.txt`: `stem|text the message must hold`).
#[test]
fn bad_scenario_files_exit_2_naming_the_field() {
    let dir = root().join("tests/bad_scenarios");
    let expected = std::fs::read_to_string(dir.join("expected.txt")).unwrap();
    let out = tmp("bad");
    let mut n = 0;
    for line in expected.lines().filter(|l| !l.trim().is_empty()) {
        let (stem, want) = line.split_once('|').unwrap();
        let file = dir.join(format!("{stem}.toml"));
        let r = Command::new(env!("CARGO_BIN_EXE_flexarm"))
            .arg("run")
            .arg(&file)
            .arg("-q")
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "{stem}: {err}");
        assert!(
            err.contains(&format!("{stem}.toml")),
            "{stem}: message does not name the file: {err}"
        );
        assert!(err.contains(want), "{stem}: message lacks '{want}': {err}");
        assert!(!err.contains("panicked"), "{stem}: {err}");
        n += 1;
    }
    assert_eq!(
        n,
        std::fs::read_dir(&dir)
            .unwrap()
            .filter(|e| e
                .as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "toml"))
            .count()
    );
    assert!(!out.exists(), "nothing is written when an input is bad");
}

fn files_of(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = walk(dir)
        .into_iter()
        .map(|p| {
            (
                p.strip_prefix(dir).unwrap().display().to_string(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p);
        }
    }
    out
}

/// The same scenarios give byte-identical outputs (CSV, JSON, TOML, PNG and GIF), whether run
/// in parallel or one at a time.
#[test]
fn runs_are_deterministic_in_parallel() {
    let scen: Vec<Scenario> = Scenario::embedded()
        .iter()
        .map(|s| s.modified(|sp| sp.timing.duration_s = 0.2).unwrap())
        .collect();
    let opts = BatchOptions {
        progress: false,
        plots: Some(true),
        animate: Animate::All,
    };
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    run_batch(&scen, &a, &opts).unwrap();
    rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run_batch(&scen, &b, &opts).unwrap());
    let (fa, fb) = (files_of(&a), files_of(&b));
    assert_eq!(fa.len(), fb.len());
    assert!(fa.iter().any(|(n, _)| n.ends_with("tracking.png")));
    assert!(fa.iter().any(|(n, _)| n.ends_with("arm.gif")));
    for ((na, ba), (nb, bb)) in fa.iter().zip(&fb) {
        assert_eq!(na, nb);
        assert!(ba == bb, "{na} differs between a parallel and a serial run");
    }
}

/// A run writes the documented files; the trajectory has the documented header, one row per
/// millisecond plus t = 0, and the resolved scenario parses back to the same scenario.
#[test]
fn run_writes_documented_outputs() {
    let s = Scenario::embedded()
        .remove(0)
        .modified(|sp| sp.timing.duration_s = 0.05)
        .unwrap();
    let out = tmp("outputs");
    run_batch(
        std::slice::from_ref(&s),
        &out,
        &BatchOptions {
            progress: false,
            plots: Some(true),
            animate: Animate::No,
        },
    )
    .unwrap();
    let dir = out.join(&s.spec.name);
    for f in [
        "scenario.toml",
        "trajectory.csv",
        "metrics.json",
        "tracking.png",
        "error.png",
        "voltage.png",
        "sliding.png",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,xd,y,alpha,theta,y_dot,theta_dot,vm,s1,s2"
    );
    assert_eq!(lines.count(), 51, "0..=50 ms every 1 ms");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap();
    for k in [
        "max_abs_e1_deg",
        "max_abs_e1_deg_after_0p5s",
        "rms_e1_deg",
        "iae_e1",
        "ise_e1",
        "itae_e1",
        "max_abs_alpha_deg",
        "max_abs_alpha_deg_after_1s",
        "max_abs_vm",
        "vm_total_variation_per_s",
        "vm_energy",
        "max_abs_s1_ratio",
        "max_abs_s2_ratio",
        "barrier_escapes",
        "first_barrier_escape_s",
    ] {
        assert!(json.get(k).is_some(), "metrics.json lacks {k}");
    }
    let back = Scenario::from_str(
        &std::fs::read_to_string(dir.join("scenario.toml")).unwrap(),
        "resolved",
        &root().join("scenarios"),
        "x",
    )
    .unwrap();
    assert_eq!(
        back.spec, s.spec,
        "the resolved scenario is the same scenario"
    );
    // No temporary files are left behind.
    assert!(walk(&out)
        .iter()
        .all(|p| !p.file_name().unwrap().to_string_lossy().contains(".tmp")));
}

/// `--max-steps` replaces every file's `timing.max_steps`: it raises the limit of a file that
/// sets a low one (the run then goes, and its resolved scenario.toml records the value), lowers
/// it below a run's 2e6 steps (refused before it starts, exit 2, the count and the flag in the
/// message), and is itself checked.
#[test]
fn max_steps_flag_raises_and_lowers_the_work_limit() {
    let dir = std::env::temp_dir().join(format!("flexarm_max_steps_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("low_limit.toml");
    std::fs::write(
        &file,
        "[controller]\nkind = \"open_loop\"\n\n[controller.profile]\nkind = \"constant\"\nvalue = 0.0\n\n\
         [timing]\ncoupling = \"sampled\"\nperiod_s = 1e-5\nduration_s = 0.1\nmax_steps = 1e3\n",
    )
    .unwrap();
    let bin = env!("CARGO_BIN_EXE_flexarm");
    let run = |extra: &[&str], scenario: &std::path::Path| {
        let out = std::process::Command::new(bin)
            .args(["-q", "--no-plots", "-o"])
            .arg(dir.join("out"))
            .args(extra)
            .arg("run")
            .arg(scenario)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, err) = run(&[], &file);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("1.000e4 integration steps, above timing.max_steps = 1.000e3")
            && err.contains("--max-steps"),
        "{err}"
    );
    let (code, err) = run(&["--max-steps", "1e5"], &file);
    assert_eq!(code, Some(0), "{err}");
    let resolved = std::fs::read_to_string(dir.join("out/low_limit/scenario.toml")).unwrap();
    assert!(resolved.contains("max_steps = 100000.0"), "{resolved}");
    let paper = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/paper_sine.toml");
    let (code, err) = run(&["--max-steps", "1e6"], &paper);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("2.000e6 integration steps"), "{err}");
    let (code, err) = run(&["--max-steps", "0"], &file);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--max-steps 0"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
