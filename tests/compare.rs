//! `flexarm compare` end to end on a tiny horizon: the report, the CSV tables and the overlay
//! plots are written, the output is deterministic, the embedded default set names the files
//! on disk, and the command line reports bad input with exit code 2.

use std::path::{Path, PathBuf};
use std::process::Command;

use flexarm::compare::{self, CompareOptions, CompareSet, CompareSetSpec};
use flexarm::scenario::PlantKind;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The default set on a 0.02 s horizon (7 controllers × 6 scenarios, 2000 ticks each) writes
/// report.md with one section per scenario, the claim's verdict, metrics.csv with one row per
/// run, one CSV and one PNG per scenario, and each run's resolved scenario and metrics. A
/// second run (without plots, for speed) reproduces report.md's tables and every CSV byte for
/// byte: the output does not depend on thread scheduling.
#[test]
fn compare_on_a_tiny_horizon_writes_report_csv_and_plots() {
    let set = CompareSet::embedded().unwrap();
    assert_eq!(set.controllers.len(), 7);
    assert_eq!(set.scenarios.len(), 6);
    let opts = CompareOptions {
        plants: vec![PlantKind::Analytic],
        duration: Some(0.02),
        progress: false,
        plots: true,
    };
    let out = tmp("compare");
    let (results, files) = compare::compare(&set, &out, &opts).unwrap();
    assert_eq!(results.len(), 42);
    let dir = out.join("compare");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for s in &set.scenarios {
        let key = format!("{}-analytic", s.spec.name);
        assert!(
            report.contains(&format!("### {} (analytic plant)", s.spec.name)),
            "section for {key}"
        );
        let csv = std::fs::read_to_string(dir.join(format!("{key}.csv"))).unwrap();
        assert_eq!(
            csv.lines().count(),
            1 + 7,
            "{key}.csv: header + one row per controller"
        );
        let png = std::fs::read(dir.join(format!("{key}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG") && png.len() > 10_000,
            "{key}.png"
        );
        assert!(dir
            .join("runs")
            .join(&key)
            .join("lqr")
            .join("scenario.toml")
            .is_file());
        assert!(dir
            .join("runs")
            .join(&key)
            .join("barrier_ismc")
            .join("metrics.json")
            .is_file());
    }
    for needle in [
        "## What was compared",
        "## On what",
        "## What won",
        "## The paper's claim",
        "Newton–Kleinman",
        "Tyreus–Luyben",
        "**On the analytic plant",
    ] {
        assert!(report.contains(needle), "report.md lacks '{needle}'");
    }
    let all = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert_eq!(all.lines().count(), 43);
    assert!(all
        .lines()
        .next()
        .unwrap()
        .contains("max_abs_alpha_residual_deg_after_1s"));
    assert!(
        !all.contains("NaN") && !report.contains("NaN"),
        "never NaN in outputs"
    );
    assert!(files.iter().all(|f| f.exists()));

    let out2 = tmp("compare2");
    let opts2 = CompareOptions {
        plots: false,
        ..opts
    };
    compare::compare(&set, &out2, &opts2).unwrap();
    let dir2 = out2.join("compare");
    for s in &set.scenarios {
        let key = format!("{}-analytic.csv", s.spec.name);
        assert_eq!(
            std::fs::read(dir.join(&key)).unwrap(),
            std::fs::read(dir2.join(&key)).unwrap(),
            "{key} differs between runs"
        );
    }
    let strip = |r: &str| {
        r.lines()
            .filter(|l| !l.starts_with("![") && !l.is_empty())
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        strip(&report),
        strip(&std::fs::read_to_string(dir2.join("report.md")).unwrap()),
        "report.md differs between runs"
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&out2);
}

/// The embedded default set names exactly the paper's sine and square scenarios without
/// `_raw` (nominal and ±20 % stiffness), and resolves as the set file on disk does.
#[test]
fn embedded_default_set_is_the_paper_scenarios() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut want: Vec<String> = std::fs::read_dir(root.join("scenarios"))
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| {
            (n.starts_with("paper_sine") || n.starts_with("paper_square"))
                && n.ends_with(".toml")
                && !n.contains("_raw")
        })
        .collect();
    want.sort();
    let spec: CompareSetSpec = toml::from_str(compare::DEFAULT_SET).unwrap();
    let mut got: Vec<String> = spec
        .scenarios
        .iter()
        .map(|p| p.trim_start_matches("../").to_string())
        .collect();
    got.sort();
    assert_eq!(got, want);
    // And the set from disk resolves to the same thing as the embedded one.
    let disk = CompareSet::from_file(&root.join("scenarios/compare/compare_paper.toml")).unwrap();
    let emb = CompareSet::embedded().unwrap();
    assert_eq!(disk.controllers, emb.controllers);
    assert_eq!(
        disk.scenarios
            .iter()
            .map(|s| s.spec.clone())
            .collect::<Vec<_>>(),
        emb.scenarios
            .iter()
            .map(|s| s.spec.clone())
            .collect::<Vec<_>>()
    );
}

/// The command line: a quick compare succeeds (exit 0) and writes the report, identical with
/// one worker thread; `--plant rapier`
/// (not in this build), a bad duration and a malformed set file are input errors (exit 2)
/// whose message names the problem.
#[test]
fn compare_command_line_and_its_errors() {
    let exe = env!("CARGO_BIN_EXE_flexarm");
    let out = tmp("cli");
    let ok = Command::new(exe)
        .args(["compare", "--duration", "0.01", "--no-plots", "-q", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert!(out.join("compare/report.md").is_file());
    // One worker thread gives the same tables as the default pool: the output does not depend
    // on the number of threads.
    let out1 = tmp("cli-j1");
    let one = Command::new(exe)
        .args([
            "compare",
            "--duration",
            "0.01",
            "--no-plots",
            "-q",
            "-j",
            "1",
            "-o",
        ])
        .arg(&out1)
        .output()
        .unwrap();
    assert!(one.status.success());
    assert_eq!(
        std::fs::read(out.join("compare/metrics.csv")).unwrap(),
        std::fs::read(out1.join("compare/metrics.csv")).unwrap()
    );
    assert_eq!(
        std::fs::read(out.join("compare/report.md")).unwrap(),
        std::fs::read(out1.join("compare/report.md")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&out1);

    // Both plants: every run also on rapier, and the report covers both.
    let both = tmp("cli-both");
    let r = Command::new(exe)
        .args([
            "compare",
            "--plant",
            "both",
            "--duration",
            "0.01",
            "--no-plots",
            "-q",
            "-o",
        ])
        .arg(&both)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let csv = std::fs::read_to_string(both.join("compare/metrics.csv")).unwrap();
    assert!(
        csv.contains(",rapier,") && csv.contains(",analytic,"),
        "{csv}"
    );
    let _ = std::fs::remove_dir_all(&both);

    let bad = Command::new(exe)
        .args(["compare", "--duration", "-1", "-q", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        bad.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );

    // A bad set file: exit code 2 and the error text.
    let set = out.join("bad_set.toml");
    let run_bad_set = |text: &str| {
        std::fs::write(&set, text).unwrap();
        let bad = Command::new(exe)
            .args(["compare", "-q", "--set"])
            .arg(&set)
            .arg("-o")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(bad.status.code(), Some(2));
        String::from_utf8_lossy(&bad.stderr).into_owned()
    };
    let msg = run_bad_set("scenarios = [\"nope.toml\"]\n[[controllers]]\nkind = \"lqr\"\n");
    assert!(
        msg.contains("bad_set.toml") && msg.contains("scenarios[0]") && msg.contains("nope.toml"),
        "{msg}"
    );
    let msg = run_bad_set("scenarios = []\ncontrollers = []\nextra = 1\n");
    assert!(msg.contains("extra"), "{msg}");
    let _ = std::fs::remove_dir_all(&out);
}

/// `flexarm compare scenarios/compare/compare_nlink.toml` (a set file as the only argument) runs
/// the N-stage set: every controller on every chain scenario, the labels the file gives
/// (`vector_ismc_table2` and `vector_ismc_bands` next to `vector_ismc`), one run folder per label, and no NaN in the
/// tables (0.02 s horizon, no plots).
#[test]
fn compare_takes_the_n_stage_set_file_as_its_argument() {
    let out = tmp("compare-nlink");
    let st = Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "compare",
            "scenarios/compare/compare_nlink.toml",
            "--duration",
            "0.02",
            "--no-plots",
            "-q",
            "--out",
        ])
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success(), "exit {st:?}");
    let dir = out.join("compare");
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    for label in [
        "vector_ismc_table2",
        "vector_ismc",
        "vector_ismc_bands",
        "decentralized_ismc",
        "motor_pd",
        "decoupled_lqr",
    ] {
        assert!(
            report.contains(&format!("| {label} |")),
            "report lacks {label}"
        );
        assert!(
            dir.join("runs/track_sine_2dsfl-analytic")
                .join(label)
                .join("metrics.json")
                .is_file(),
            "{label}"
        );
    }
    let all = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
    assert_eq!(
        all.lines().count(),
        1 + 9 * 6,
        "one row per scenario and controller"
    );
    assert!(!all.contains("NaN"));
}
