//! The command line's plant selection and `flexarm validate`, through the real binary.

use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-cli-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn flexarm(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .output()
        .unwrap()
}

/// A shipped scenario with a 10 ms horizon, written to `dir`.
fn short_copy(name: &str, dir: &Path) -> PathBuf {
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(format!("{name}.toml"));
    let text = std::fs::read_to_string(src).unwrap();
    let text = text
        .replace("duration_s = 20.0", "duration_s = 0.01")
        .replace("duration_s = 5.0", "duration_s = 0.01");
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

/// `--plant both`: the file's own plant writes `<out>/<name>/`, the other `<out>/<name>-<plant>/`;
/// the summary has one row per (scenario, plant); a continuous-coupled file on rapier runs
/// sampled and its resolved scenario.toml says so.
#[test]
fn plant_both_writes_one_folder_per_plant_and_one_row_each() {
    let dir = scratch("both");
    let (paper, ol) = (
        short_copy("paper_sine", &dir),
        short_copy("openloop_sine", &dir),
    );
    let out = dir.join("out");
    let o = flexarm(&[
        "run",
        "-q",
        "--no-plots",
        "--plant",
        "both",
        "-o",
        out.to_str().unwrap(),
        paper.to_str().unwrap(),
        ol.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (folder, plant) in [
        ("paper_sine", "analytic"),
        ("paper_sine-rapier", "rapier"),
        ("openloop_sine", "rapier"),
        ("openloop_sine-analytic", "analytic"),
    ] {
        let m = std::fs::read_to_string(out.join(folder).join("metrics.json"))
            .unwrap_or_else(|e| panic!("{folder}: {e}"));
        assert!(
            m.contains(&format!("\"plant\": \"{plant}\"")),
            "{folder}: {m}"
        );
        let csv = std::fs::read_to_string(out.join(folder).join("trajectory.csv")).unwrap();
        assert!(
            csv.starts_with("t,xd,y,alpha,theta,y_dot,theta_dot,vm"),
            "{folder}"
        );
    }
    let resolved = std::fs::read_to_string(out.join("paper_sine-rapier/scenario.toml")).unwrap();
    assert!(
        resolved.contains("kind = \"rapier\"") && resolved.contains("coupling = \"sampled\""),
        "{resolved}"
    );
    assert!(
        resolved.contains(
            "# Note: timing.coupling: continuous coupling exists only for the analytic plant"
        ),
        "{resolved}"
    );
    let own = std::fs::read_to_string(out.join("paper_sine/scenario.toml")).unwrap();
    assert!(
        own.contains("coupling = \"continuous\""),
        "the analytic run keeps the paper's coupling"
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let rows = stdout
        .lines()
        .filter(|l| l.starts_with("| paper_sine |") || l.starts_with("| openloop_sine |"))
        .count();
    assert_eq!(rows, 4, "{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `flexarm validate` with a two-step open-loop sweep writes its report, CSV and plot, and
/// observes first order (10 ± 3 per decade, i.e. an order of log10(7)..log10(13) = 0.845–1.114).
#[test]
fn validate_writes_report_csv_and_plot() {
    let dir = scratch("validate");
    let o = flexarm(&[
        "validate",
        "-q",
        "--steps",
        "1e-3,5e-4",
        "--no-closed-loop",
        "--no-chains",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = std::fs::read_to_string(dir.join("validate/report.md")).unwrap();
    assert!(
        report.contains("| openloop_sine | open | 1e-3 | 1e-3 |")
            && report.contains("| openloop_sine_tl | open | 5e-4 | 5e-4 |"),
        "{report}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("max abs Δy (deg)"));
    let csv = std::fs::read_to_string(dir.join("validate/validate.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "header + 2 cases × 2 steps: {csv}");
    for line in csv.lines().skip(1).filter(|l| l.contains(",0.0005,")) {
        let order: f64 = line.split(',').nth(10).unwrap().parse().unwrap();
        assert!((0.845..=1.114).contains(&order), "order {order} in {line}");
    }
    assert!(
        std::fs::metadata(dir.join("validate/convergence.png"))
            .unwrap()
            .len()
            > 1000
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `validate --help` explains every option.
#[test]
fn validate_help_lists_every_option() {
    let o = flexarm(&["validate", "--help"]);
    let help = String::from_utf8_lossy(&o.stdout);
    for opt in [
        "--steps",
        "--closed-steps",
        "--closed-duration",
        "--no-closed-loop",
        "--variants",
        "--out",
        "--no-plots",
        "--quiet",
    ] {
        assert!(help.contains(opt), "{opt} missing from:\n{help}");
    }
    assert!(help.contains("report.md") && help.contains("convergence.png"));
}

/// A bad `--steps` value is a usage error (exit 2), not a panic.
#[test]
fn validate_rejects_a_step_that_does_not_divide_the_comparison_interval() {
    let o = flexarm(&[
        "validate",
        "-q",
        "--steps",
        "3e-4",
        "--no-closed-loop",
        "-o",
        scratch("bad").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--steps 0.0003"));
}

/// `flexarm validate` covers chains: the rapier chain converges to the analytic chain at first
/// order on the 2DSFL (N = 2) and the vertical 4-stage chain (N = 4): max|Δy| falls by 10 ± 3
/// per decade of h (order log10(7)..log10(13) = 0.845–1.114, as for the SRV02), over a 0.2 s
/// horizon to keep the test short.
#[test]
fn validate_covers_chains_at_first_order() {
    let dir = scratch("validate-chains");
    let o = flexarm(&[
        "validate",
        "-q",
        "--no-plots",
        "--steps",
        "1e-3",
        "--no-closed-loop",
        "--chain-steps",
        "1e-3,1e-4",
        "--chain-duration",
        "0.2",
        "-o",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.join("validate/validate.csv")).unwrap();
    let chains: Vec<&str> = csv.lines().filter(|l| l.contains(",chain,")).collect();
    assert_eq!(chains.len(), 4, "2 chains × 2 steps: {csv}");
    for name in ["openloop_2dsfl", "openloop_chain4_vertical"] {
        let fine = chains
            .iter()
            .find(|l| l.starts_with(name) && l.contains(",0.0001,"))
            .unwrap_or_else(|| panic!("{name} at 1e-4 s: {csv}"));
        let order: f64 = fine.split(',').nth(10).unwrap().parse().unwrap();
        assert!((0.845..=1.114).contains(&order), "{name}: order {order}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A URDF whose link inertial is twice its `<collision>` box's: `flexarm run` warns (naming the
/// link) and runs; `flexarm --strict run` refuses it with exit code 2 and writes nothing.
#[test]
fn strict_refuses_a_geometry_that_disagrees_with_the_inertial() {
    let dir = scratch("strict");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let urdf = std::fs::read_to_string(root.join("urdf/srv02_rotflex.urdf")).unwrap();
    // The shipped arm's box, with the inertial's izz (and iyy) doubled.
    let bad = urdf.replace(
        "iyy=\"0.001879136\" iyz=\"0\" izz=\"0.001879136\"",
        "iyy=\"0.003758272\" iyz=\"0\" izz=\"0.003758272\"",
    );
    assert_ne!(bad, urdf);
    std::fs::write(dir.join("bad.urdf"), bad).unwrap();
    std::fs::write(
        dir.join("s.toml"),
        "name = \"s\"\n[plant]\nurdf = \"bad.urdf\"\n[controller]\nkind = \"open_loop\"\n[controller.profile]\nkind = \"constant\"\nvalue = 0.0\n[timing]\ncoupling = \"sampled\"\nperiod_s = 1e-3\nduration_s = 0.01\n",
    )
    .unwrap();
    let s = dir.join("s.toml");
    let s = s.to_str().unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let warned = flexarm(&["run", s, "-o", o, "--no-plots", "-q"]);
    assert!(warned.status.success(), "{warned:?}");
    let text = String::from_utf8_lossy(&warned.stderr) + String::from_utf8_lossy(&warned.stdout);
    assert!(
        text.contains("link 'arm'") && text.contains("warning"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&out);
    let refused = flexarm(&["--strict", "run", s, "-o", o, "--no-plots", "-q"]);
    assert_eq!(refused.status.code(), Some(2), "{refused:?}");
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(
        err.contains("link 'arm'") && err.contains("--strict"),
        "{err}"
    );
    assert!(!out.join("s").exists());
}
