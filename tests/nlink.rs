//! End to end on the N-stage scenarios (`scenarios/nlink/`): what a run writes for a chain, and
//! that the recorded inputs are exactly the held ones.

use std::path::{Path, PathBuf};

use flexarm::scenario::{PlantKind, Scenario};

fn nlink(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/nlink/{name}.toml"));
    Scenario::from_file(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-nlink-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Recorded every tick (`record_every_s = period_s`), the CSV's u_j are the held inputs: fed
/// back to a fresh plant of the same kind, tick by tick with zero-order hold, they reproduce
/// every recorded state bit for bit (the CSV numbers are shortest round-trip decimals). A
/// recorder that wrote the input of the next tick, or a rounded one, fails this at once.
#[test]
fn recorded_inputs_replay_the_run_bit_for_bit() {
    for (name, kind) in [
        ("openloop_2dsfl", PlantKind::Analytic),
        ("openloop_2dsfl", PlantKind::Rapier),
        ("openloop_chain4_vertical", PlantKind::Analytic),
        ("openloop_chain4_vertical", PlantKind::Rapier),
    ] {
        let sc = nlink(name)
            .with_plant_and(kind, |s| {
                s.timing.duration_s = 0.2;
                s.output.record_every_s = s.timing.period_s;
            })
            .unwrap();
        let out = sc.run(&mut |_| {}).unwrap();
        let csv = flexarm::report::trajectory_csv(&out.trajectory, false);
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .skip(1)
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        let n = sc.n_stages();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (u_cols, x_cols): (Vec<usize>, Vec<[usize; 4]>) = (
            (1..=n).map(|j| col(&format!("u_{j}"))).collect(),
            (1..=n)
                .map(|j| ["y", "y_dot", "theta", "theta_dot"].map(|s| col(&format!("{s}_{j}"))))
                .collect(),
        );
        assert_eq!(
            rows.len() as u64,
            sc.sim.ticks + 1,
            "{name}: every tick recorded"
        );
        let mut plant = sc.plant().unwrap();
        plant.reset(&sc.sim.x0).unwrap();
        for k in 0..rows.len() {
            let x: Vec<f64> = x_cols.iter().flat_map(|c| c.map(|i| rows[k][i])).collect();
            let got = &plant.state()[..];
            // The plant's state is 4N numbers stage-major [y, ẏ, θ, θ̇]; the CSV has them all.
            assert_eq!(got, &x[..], "{name} on {kind:?}: state at tick {k}");
            if k + 1 < rows.len() {
                let u: Vec<f64> = u_cols.iter().map(|&i| rows[k][i]).collect();
                plant
                    .advance(k as f64 * sc.sim.period, sc.sim.period, &u)
                    .unwrap();
            }
        }
    }
}

/// A chain's outputs: the CSV has `t`, nine columns per stage with the stage suffix and the
/// tip; metrics.json has every metric per stage (`_j`) and under the plain key its maximum over
/// the stages; the plots are one figure per quantity with a panel per stage, and the tip path.
#[test]
fn a_chain_run_writes_per_stage_columns_metrics_and_figures() {
    let dir = scratch("outputs");
    let sc = nlink("openloop_2dsfl")
        .modified(|s| s.timing.duration_s = 0.5)
        .unwrap();
    let out = sc.run(&mut |_| {}).unwrap();
    let files = flexarm::report::write_run(&dir.join("r"), &sc, "analytic", &out, true).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for f in [
        "tracking.png",
        "deflection.png",
        "input.png",
        "tip_path.png",
        "trajectory.csv",
    ] {
        assert!(names.iter().any(|n| n == f), "{f} missing from {names:?}");
    }
    let csv = std::fs::read_to_string(dir.join("r/trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    let want: Vec<String> = std::iter::once("t".to_string())
        .chain((1..=2).flat_map(|j| {
            [
                "xd",
                "y",
                "alpha",
                "theta",
                "y_dot",
                "theta_dot",
                "u",
                "s1",
                "s2",
            ]
            .map(|s| format!("{s}_{j}"))
        }))
        .chain(["tip_x", "tip_y", "tip_z"].map(String::from))
        .collect();
    assert_eq!(header, want.join(","));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r/metrics.json")).unwrap())
            .unwrap();
    for key in ["max_abs_alpha_deg", "rms_e1_deg", "max_abs_vm"] {
        let (a, b) = (
            m[format!("{key}_1")].as_f64().unwrap(),
            m[format!("{key}_2")].as_f64().unwrap(),
        );
        assert_eq!(m[key].as_f64().unwrap(), a.max(b), "{key}");
    }
    assert!(
        m.get("max_tip_position_error_mm").is_none(),
        "open loop has no reference"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The tip columns are the planar forward kinematics of the 2DSFL (both axes +z, links of
/// 0.202 m along their frames' x): tip = L1 (cos y1, sin y1) + L2 (cos(y1 + y2), sin(y1 + y2)),
/// to 1e-12 m (a few roundings of O(1) numbers).
#[test]
fn tip_columns_are_the_planar_kinematics() {
    let sc = nlink("openloop_2dsfl")
        .modified(|s| s.timing.duration_s = 1.0)
        .unwrap();
    let out = sc.run(&mut |_| {}).unwrap();
    let tr = &out.trajectory;
    let tip = tr.tip.as_ref().expect("a chain records its tip");
    let l = 0.202;
    for i in 0..tr.len() {
        let (y1, y2) = (tr.stages[0].y[i], tr.stages[1].y[i]);
        let want = [
            l * y1.cos() + l * (y1 + y2).cos(),
            l * y1.sin() + l * (y1 + y2).sin(),
        ];
        for c in 0..2 {
            assert!((tip[c][i] - want[c]).abs() < 1e-12, "t = {}: {c}", tr.t[i]);
        }
        assert!(tip[2][i].abs() < 1e-12);
    }
}

/// With a reference, the tip-position error is measured at every tick: for xd ≡ 0 on both
/// stages it is the distance between the tip and the straight arm's tip (0.404, 0, 0) m, whose
/// maximum over the recorded ticks (every tick recorded) the test computes from the CSV's tip
/// columns.
#[test]
fn tip_position_error_is_measured_against_the_reference_configuration() {
    let sc = nlink("openloop_2dsfl")
        .modified(|s| {
            s.timing.duration_s = 0.5;
            s.output.record_every_s = s.timing.period_s;
            s.reference = Some(flexarm::scenario::PerStage::One(
                flexarm::scenario::ReferenceSpec::Sine {
                    amplitude_deg: 0.0,
                    frequency_hz: 0.0,
                    phase_deg: 0.0,
                    onset_s: 0.0,
                },
            ));
        })
        .unwrap();
    let out = sc.run(&mut |_| {}).unwrap();
    let tip = out.trajectory.tip.as_ref().unwrap();
    let want = (0..out.trajectory.len())
        .map(|i| ((tip[0][i] - 0.404).powi(2) + tip[1][i].powi(2) + tip[2][i].powi(2)).sqrt())
        .fold(0.0, f64::max);
    let got = out.max_tip_error.expect("measured with a reference");
    assert!(want > 1e-3, "the arm moves: {want} m");
    assert!((got - want).abs() <= 1e-12 * want, "{got} vs {want}");
}
