//! The leaderboard: published rows stay true, and a row is what `flexarm compare` measures.

use flexarm::compare::{self, CompareOptions, CompareSet};
use flexarm::leaderboard::{self, Contender, Law, Suite};
use flexarm::scenario::{ControllerSpec, PlantKind};
use flexarm::task::{Task, TaskOptions};

fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-leaderboard-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Relative tolerance of a recomputed baseline number against its committed reference: the
/// runs are deterministic and the CSV holds every number in full (shortest round-trip)
/// precision, so on this machine they agree exactly; 1e-9 leaves room for another CPU's libm
/// (a last-bit difference in sin grows by at most a few orders over a 20 s run) and still
/// fails for any change of a law, a plant, a task or the reward.
const DRIFT: f64 = 1e-9;

/// Every published suite's baselines, recomputed, equal the rows of its reference file: a
/// published table stays true.
#[test]
fn published_baseline_rows_do_not_drift() {
    let names = Suite::builtin_names();
    assert_eq!(names, ["paper-v1", "rig-v1", "nlink-v1", "robustness-v1"]);
    for name in names {
        let suite = Suite::builtin(&name).unwrap();
        let reference = leaderboard::reference_rows(&suite).unwrap();
        let now = leaderboard::evaluate_rows(&suite, &leaderboard::baselines(&suite), &|_, _| {})
            .unwrap();
        assert_eq!(reference.len(), now.len(), "{name}: baseline count");
        for r in &reference {
            let n = now
                .iter()
                .find(|n| n.label == r.label)
                .unwrap_or_else(|| panic!("{name}: baseline {} is gone", r.label));
            assert_eq!(r.cells.len(), n.cells.len());
            for (a, b) in r.cells.iter().zip(&n.cells) {
                assert_eq!((&a.task, a.plant), (&b.task, b.plant));
                assert_eq!((a.failures, a.escapes), (b.failures, b.escapes));
                let pairs = [
                    ("reward", a.reward, b.reward),
                    ("rms_e1_deg", a.rms_e1_deg, b.rms_e1_deg),
                    ("max_e1_after_deg", a.max_e1_after_deg, b.max_e1_after_deg),
                    (
                        "alpha_residual_deg",
                        a.alpha_residual_deg,
                        b.alpha_residual_deg,
                    ),
                    ("tv_u_per_s", a.tv_u_per_s, b.tv_u_per_s),
                    ("violation_s", a.violation_s, b.violation_s),
                ];
                for (what, x, y) in pairs {
                    assert!(
                        (x - y).abs() <= DRIFT * x.abs().max(1e-12),
                        "{name}: {} on {} {}: {what} {x} published, {y} now",
                        r.label,
                        a.task,
                        a.plant.name()
                    );
                }
            }
        }
    }
}

/// A leaderboard row of a built-in law (pole placement on paper-v1) holds the numbers
/// `flexarm compare` measures on the tasks' scenarios: rms e1, max |e1| after 0.5 s and the
/// input's total variation equal bit for bit (the same runs).
#[test]
fn a_leaderboard_row_equals_compare_on_the_same_scenarios() {
    let suite = Suite::builtin("paper-v1").unwrap();
    let mut table = toml::Table::new();
    table.insert("kind".into(), "pole_placement".into());
    let law = toml::Value::Table(table.clone());
    let rows = leaderboard::evaluate_rows(
        &suite,
        &[Contender {
            label: "pp".into(),
            law: Law::Table(law),
        }],
        &|_, _| {},
    )
    .unwrap();
    let scenarios = suite
        .spec
        .tasks
        .iter()
        .map(|id| Task::new(id, &TaskOptions::default()).unwrap().scenario)
        .collect();
    let spec: ControllerSpec = toml::Value::Table(table).try_into().unwrap();
    let set = CompareSet::new("test", vec![(None, spec)], scenarios).unwrap();
    let dir = scratch("compare");
    let opts = CompareOptions {
        plants: vec![PlantKind::Analytic, PlantKind::Rapier],
        duration: None,
        progress: false,
        plots: false,
    };
    let (results, _) = compare::compare(&set, &dir, &opts).unwrap();
    assert_eq!(results.len(), rows[0].cells.len());
    for cell in &rows[0].cells {
        let task = Task::new(&cell.task, &TaskOptions::default()).unwrap();
        let r = results
            .iter()
            .find(|r| {
                r.planned.scenario == task.scenario.spec.name
                    && r.planned.plant == cell.plant.name()
            })
            .unwrap_or_else(|| {
                panic!(
                    "compare has no run of {} on {}",
                    cell.task,
                    cell.plant.name()
                )
            });
        let m = &r.output.metrics;
        assert_eq!(cell.rms_e1_deg, m.rms_e1_deg, "{}", cell.task);
        assert_eq!(cell.max_e1_after_deg, m.max_abs_e1_deg_after.unwrap());
        assert_eq!(cell.tv_u_per_s, m.vm_total_variation_per_s);
        assert_eq!(cell.failures, r.output.stopped.is_some() as u64);
    }
}

/// The CSV a leaderboard writes reads back as the same rows (the reference files depend on it).
#[test]
fn leaderboard_csv_round_trips() {
    let suite = Suite::builtin("nlink-v1").unwrap();
    let rows = leaderboard::reference_rows(&suite).unwrap();
    let ranked = leaderboard::ranked(rows.clone());
    let back = leaderboard::parse_csv(&leaderboard::csv(&ranked), "x").unwrap();
    for r in &rows {
        let b = back.iter().find(|b| b.label == r.label).unwrap();
        assert_eq!(b.cells, r.cells);
    }
}

/// Bad input names what to fix: an unknown suite lists the suites, a contender may not take a
/// baseline's label.
#[test]
fn bad_suite_and_label_are_clear_errors() {
    let e = Suite::builtin("paper-v0").unwrap_err().to_string();
    assert!(e.contains("paper-v1") && e.contains("nlink-v1"), "{e}");
    let suite = Suite::builtin("paper-v1").unwrap();
    let mut t = toml::Table::new();
    t.insert("kind".into(), "lqr".into());
    let dir = scratch("label");
    let e = leaderboard::evaluate(
        &suite,
        &[Contender {
            label: "lqr".into(),
            law: Law::Table(toml::Value::Table(t)),
        }],
        false,
        &dir,
        &|_, _| {},
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("baseline") && e.contains("label"), "{e}");
}
