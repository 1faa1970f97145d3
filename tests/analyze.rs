//! The linear analysis of a scenario's closed loop (`src/analysis/`, `docs/ANALYSIS.md`) and the
//! band rule of the barrier laws (`src/analysis/bands.rs`, `docs/NLINK.md` §3) against analytic
//! values, closed forms and independent constructions, and against what the simulator does with
//! them.

use std::path::Path;

use flexarm::analysis::{analyze, bands, e3_gain, linearize, Axis, BandRule, Form, Options, Vary};
use flexarm::control::Lqr;
use flexarm::model::State;
use flexarm::scenario::{ControllerSpec, Scenario};
use nalgebra::{DMatrix, Matrix4};

fn scenario(rel: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(rel);
    Scenario::from_file(&p).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn set(sc: Scenario, field: &str, v: impl Into<toml::Value>) -> Scenario {
    sc.set(field, v.into())
        .unwrap_or_else(|e| panic!("{field}: {e}"))
}

/// The paper's scenario (Table 2 gains, continuous coupling) at rest: the least stable pair is
/// +1.01 ± 29.4i s⁻¹ (`docs/CONTROLLER.md` §8, pinned independently by
/// `tests/nlink_control.rs` with its own difference quotient; 1 %: the digits the finding is
/// stated to), and the SMD's η lives alone at −ko·γo = −1e5 s⁻¹ (paper Table 2: ko = 1000,
/// γo = 100; to 1e-5 relative: its coupling to the rest of the loop moves it by ~1e-3 s⁻¹).
#[test]
fn paper_gains_unstable_pair_and_the_smd_eigenvalue() {
    let a = analyze(&scenario("paper_sine.toml"), &Options::default()).unwrap();
    assert_eq!(a.form, Form::Continuous);
    assert!(!a.stable());
    let p = &a.points[0];
    let c = p.critical(Form::Continuous).value;
    assert!(
        (c.re - 1.01).abs() < 0.0101 && (c.im.abs() - 29.4).abs() < 0.294,
        "least stable: {c}"
    );
    let smd = p
        .continuous
        .iter()
        .min_by(|x, y| x.value.re.total_cmp(&y.value.re))
        .unwrap();
    assert!(
        (smd.value.re + 1e5).abs() < 1.0 && smd.value.im == 0.0,
        "fastest: {}",
        smd.value
    );
    // The fastest mode is the SMD's η: participation ≥ 0.99 (the rows of the other states
    // reach η only through u, 1e-5 of its own rate).
    let eta = a.states.iter().position(|s| s == "η").unwrap();
    assert!(smd.participation[eta] > 0.99, "{:?}", smd.participation);
    // The barrier is linearized inside its band, and the report says so.
    assert!(a.notes.iter().any(|n| n.contains("inside its band")));
}

/// The sampled map with forward-Euler controller states: the SMD's eigenvalue is
/// μ = 1 − T·ko·γo (η̇ = ko atan(γo (u − η)), ∂η̇/∂η = −ko γo), so it leaves the unit circle
/// through −1 at T = 2/(ko γo) = 2e-5 s (`docs/CONTROLLER.md`, the SMD's stability limit).
/// λ2 = 1 so that the slow loop is stable and the SMD is what crosses.
#[test]
fn forward_euler_smd_leaves_the_unit_circle_at_2e5_s() {
    let mut sc = scenario("paper_sine.toml");
    for (f, v) in [
        ("timing.coupling", toml::Value::from("sampled")),
        ("timing.controller_integrator", "euler".into()),
        ("timing.allow_unstable_step", true.into()),
        ("controller.gains.lambda2", 1.0.into()),
        ("timing.duration_s", 0.03.into()),
        ("output.record_every_s", 3e-4.into()),
    ] {
        sc = set(sc, f, v);
    }
    let vary = Vary::parse("timing.period_s=1e-5..3e-5:5").unwrap();
    let a = analyze(
        &sc,
        &Options {
            vary: Some(vary),
            along: None,
        },
    )
    .unwrap();
    assert_eq!(a.form, Form::Sampled);
    assert_eq!(a.axis, Axis::Field("timing.period_s".into()));
    // At each T, one μ is 1 − T·1e5 (to 1e-4: the plant's coupling into η's row is O(T)·1e-3).
    for p in &a.points {
        let want = 1.0 - p.at * 1e5;
        let best = p
            .sampled
            .iter()
            .map(|m| (m.value.re - want).hypot(m.value.im))
            .fold(f64::INFINITY, f64::min);
        assert!(best < 1e-4, "T = {}: nearest μ is {best} from {want}", p.at);
    }
    let c = a.first_crossing().expect("a crossing");
    assert!(c.to_unstable);
    // The margin |1 − T·1e5| − 1 is linear in T on either side of 2e-5 s, so the interpolated
    // crossing is exact up to the other modes' O(1e-8) share of the margin: 1e-3 relative.
    assert!((c.at - 2e-5).abs() < 2e-8, "crossing at {}", c.at);
    let m = a.points[c.point].critical(Form::Sampled);
    let eta = a.states.iter().position(|s| s == "η").unwrap();
    assert!(m.value.re < -0.99 && m.participation[eta] > 0.99, "{m:?}");
}

/// LQR on the 4-state model: the continuous loop's eigenvalues are those of A − B K, with A and
/// B built here from the plant's own derivative (an affine map in x and u, so unit
/// differences are exact) and K the law's CARE gain; 1e-6 relative: the central difference's
/// round-off on a Jacobian whose entries reach 1e3 s⁻¹.
#[test]
fn lqr_eigenvalues_are_those_of_a_minus_bk() {
    let sc = scenario("lqr_sine.toml");
    let lin = linearize(&sc, 0.0, false).unwrap();
    assert_eq!(lin.jacobian.nrows(), 4, "the LQR has no internal states");
    let ControllerSpec::Lqr(spec) = &sc.spec.controller else {
        panic!("lqr_sine's law is the LQR")
    };
    let k = Lqr::new(
        spec.weights,
        sc.nominal_params().coefficients(),
        spec.feedforward,
    )
    .unwrap()
    .gain();
    let plant = sc.analytic_plant();
    let f = |x: [f64; 4], u: f64| plant.derivative_with_tl(&State::from(x), u, 0.0);
    let f0 = f([0.0; 4], 0.0);
    let mut a = Matrix4::zeros();
    for j in 0..4 {
        let mut x = [0.0; 4];
        x[j] = 1.0;
        let d = f(x, 0.0) - f0;
        for i in 0..4 {
            a[(i, j)] = d[i];
        }
    }
    let bcol = f([0.0; 4], 1.0) - f0;
    let mut acl = DMatrix::<f64>::zeros(4, 4);
    for i in 0..4 {
        for j in 0..4 {
            acl[(i, j)] = a[(i, j)] - bcol[i] * k[j];
        }
    }
    let mut want: Vec<_> = acl.complex_eigenvalues().iter().copied().collect();
    let mut got: Vec<_> = lin.jacobian.complex_eigenvalues().iter().copied().collect();
    let key = |c: &nalgebra::Complex<f64>| (c.re, c.im);
    want.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
    got.sort_by(|x, y| key(x).partial_cmp(&key(y)).unwrap());
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).norm() < 1e-6 * w.norm().max(1.0), "{g} vs {w}");
    }
    let a = analyze(&sc, &Options::default()).unwrap();
    assert!(a.stable());
}

/// A −20 % stiffness run that diverges in simulation is linearly unstable, and one that tracks
/// is not: the vertical 4-stage chain with stiffness ×0.8 under the vector barrier ISMC with
/// the paper's λ2 = 0.01 diverges within 2 s (`docs/NLINK.md` §3: at 1.6 s) and has an
/// eigenvalue outside the unit circle at rest; motor PD on the same arm tracks the 2 s and has
/// none. 2 s runs: about a second each.
#[test]
fn a_diverging_stiffness_run_is_linearly_unstable_and_a_tracking_one_is_not() {
    let base = set(
        scenario("nlink/track_sine_chain4_vertical_ks0.8.toml"),
        "timing.duration_s",
        2.0,
    );
    let paper = set(base.clone(), "controller.gains.lambda2", 0.01);
    let mut pd_table = toml::Table::new();
    pd_table.insert("kind".into(), "motor_pd".into());
    let pd = set(base, "controller", toml::Value::Table(pd_table));
    for (sc, law, diverges) in [(paper, "vector, λ2 = 0.01", true), (pd, "motor PD", false)] {
        let run = sc.run(&mut |_| {}).unwrap();
        assert_eq!(run.stopped.is_some(), diverges, "{law}: {:?}", run.stopped);
        let a = analyze(&sc, &Options::default()).unwrap();
        assert_eq!(
            a.stable(),
            !diverges,
            "{law}: margin {}",
            a.points[0].margin(a.form)
        );
    }
}

/// The vector law with λ2 = 1 on the 2DSFL at stiffness ×0.8 diverges in simulation
/// (`docs/NLINK.md` §3) yet is linearly stable at rest and at frozen points along its
/// reference: its divergence is the barrier's band (s2 driven to ε2), not a mode of the loop
/// linearized inside the band. Pinned so that the finding stays true: margin below −2 s⁻¹ in
/// the map's continuous equivalent (it is −2.37 s⁻¹).
#[test]
fn the_2dsfl_stiffness_divergence_is_not_a_linear_mode() {
    let sc = scenario("nlink/track_sine_2dsfl_ks0.8.toml");
    for along in [None, Some(3)] {
        let a = analyze(&sc, &Options { vary: None, along }).unwrap();
        for p in &a.points {
            let m = p.critical(Form::Sampled);
            let rate = m.rate.unwrap();
            assert!(rate.re < -2.0, "{along:?} at {}: {rate}", p.at);
        }
    }
}

/// The outputs: three files, the CSV with one row per eigenvalue and form, no NaN.
#[test]
fn writes_the_three_files() {
    let dir = std::env::temp_dir().join(format!("flexarm-analyze-{}", std::process::id()));
    let sc = scenario("paper_sine.toml");
    let a = analyze(
        &sc,
        &Options {
            vary: Some(Vary::parse("controller.gains.lambda2=0.01..1:4").unwrap()),
            along: None,
        },
    )
    .unwrap();
    let files = a.write(&dir).unwrap();
    assert_eq!(files, ["eigenvalues.csv", "locus.png", "analysis.md"]);
    let csv = std::fs::read_to_string(dir.join("eigenvalues.csv")).unwrap();
    // 4 points × 2 forms × 8 eigenvalues (4 plant + 4 law states), and the header.
    assert_eq!(csv.lines().count(), 1 + 4 * 2 * 8);
    assert!(!csv.to_lowercase().contains("nan"));
    let md = std::fs::read_to_string(dir.join("analysis.md")).unwrap();
    // λ2 = 0.01 unstable, λ2 = 1 stable (tests/nlink_control.rs): a crossing to stable.
    assert!(md.contains("becomes **stable**"), "{md}");
    let c = a.first_crossing().unwrap();
    assert!(!c.to_unstable && c.at > 0.01 && c.at < 1.0);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bad input: a clear error, no panic.
#[test]
fn refuses_bad_input() {
    let sc = scenario("paper_sine.toml");
    let e = analyze(
        &sc,
        &Options {
            vary: Some(Vary::parse("plant.no_such_field=0..1:3").unwrap()),
            along: None,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("no_such_field"), "{e}");
    let e = analyze(
        &sc,
        &Options {
            vary: Some(Vary::parse("plant.stiffness_scale=0.8..1.2:3").unwrap()),
            along: Some(2),
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("--along"), "{e}");
}

/// An open loop's rigid-body mode sits on the boundary (μ = 1 up to round-off, 1e-15): the
/// verdict is marginal, not unstable; a law that switches by sign(s) has no linearization and
/// is refused with the fix.
#[test]
fn open_loop_is_marginal_and_a_sign_law_is_refused() {
    use flexarm::analysis::Verdict;
    let a = analyze(&scenario("openloop_sine.toml"), &Options::default()).unwrap();
    assert_eq!(
        a.overall(),
        Verdict::Marginal,
        "{}",
        a.points[0].margin(a.form)
    );
    let e = analyze(&scenario("ismc_sign_sine.toml"), &Options::default()).unwrap_err();
    assert!(e.to_string().contains("boundary_layer"), "{e}");
}

/// The command: `flexarm analyze` writes the folder and exits 0 on an unstable loop (a
/// result); a bad `--vary` exits 2 with the fix and writes nothing.
#[test]
fn the_command_writes_the_folder_and_refuses_bad_input() {
    let dir = std::env::temp_dir().join(format!("flexarm-analyze-cli-{}", std::process::id()));
    let run = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_flexarm"))
            .args(args)
            .arg("-o")
            .arg(&dir)
            .output()
            .unwrap()
    };
    let o = run(&["analyze", "paper_sine"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("unstable"));
    for f in ["eigenvalues.csv", "locus.png", "analysis.md"] {
        assert!(dir.join("paper_sine").join(f).is_file(), "{f}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
    let o = run(&[
        "analyze",
        "paper_sine",
        "--vary",
        "controller.gains.lambda2",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("FIELD=FROM..TO"));
    assert!(!dir.exists());
}

// The band rule.

/// ‖h‖₁ of s/(s² + 7s + 12) (paper Table 2: c3 = 12, c4 = 7; poles −3, −4): h(t) = 4e^{−4t} −
/// 3e^{−3t} changes sign once, at e^{−t} = 3/4, and integrates to 0, so ‖h‖₁ = 2[(3/4)³ −
/// (3/4)⁴] = 0.2109375 s (1e-7: the rule's trapezoid sum, 2e5 steps). A complex pair (c3 = 25,
/// c4 = 2: h = e^{−t}(cos 4.9t − sin 4.9t/4.9)) is checked against a direct sum of |h| on a
/// 1e-6 s grid (1e-5: that sum's own error, dt·|h(0)|/2 and its kinks).
#[test]
fn e3_gain_is_the_l1_norm_of_the_motor_loops_response() {
    let exact = 2.0 * (0.75f64.powi(3) - 0.75f64.powi(4));
    assert!(
        (e3_gain(12.0, 7.0) - exact).abs() < 1e-7,
        "{}",
        e3_gain(12.0, 7.0)
    );
    let w = 24f64.sqrt();
    let dt = 1e-6;
    let direct: f64 = (0..40_000_000)
        .map(|i| {
            let t = i as f64 * dt;
            ((-t).exp() * ((w * t).cos() - (w * t).sin() / w)).abs() * dt
        })
        .sum();
    assert!(
        (e3_gain(25.0, 2.0) - direct).abs() < 1e-5,
        "{} vs {direct}",
        e3_gain(25.0, 2.0)
    );
}

/// On the SRV02 (one stage, no gravity, no flex damping in the paper's model) the deflection
/// the reference needs is α = Jarm ẍd/K, so a spring error δ adds Δÿ = δ K α/Jarm = δ ẍd to the
/// link and Δα̈ = δ K α (1/Jarm + 1/Jeq) to the deflection: D1 = δ max|ẍd| and D2 =
/// D1 (1 + Jarm/Jeq). Checked against the reference's own samples and the lumped parameters
/// (1e-9 relative: the plant's derivative and the RNEA round-off).
#[test]
fn srv02_perturbations_are_the_reference_acceleration_times_delta() {
    let sc = set(scenario("paper_sine.toml"), "timing.duration_s", 5.0);
    let rule = BandRule::default();
    let b = bands(&sc, &rule).unwrap();
    let points = b.points;
    let max_acc = (0..points)
        .map(|i| {
            let t = 5.0 * i as f64 / (points - 1) as f64;
            sc.references[0].sample(t).xd_ddot.abs()
        })
        .fold(0.0, f64::max);
    let s = &b.stages[0];
    let d1 = rule.delta * max_acc;
    assert!(
        (s.d1_spring - d1).abs() < 1e-9 * d1,
        "{} vs {d1}",
        s.d1_spring
    );
    let p = sc.true_params();
    let d2 = d1 * (1.0 + p.jarm / p.jeq);
    assert!((s.d2 - d2).abs() < 1e-9 * d2, "{} vs {d2}", s.d2);
    // The rule only widens: λ = max(λ°, D) at ρ = ½, with the slope λ/ε of the scenario's law;
    // D2 the closed form above, D1 = D1,spring + G ‖h‖₁ ρ ε2 with ‖h‖₁ = 0.2109375 s (Table 2's
    // c3, c4; 1e-7 relative: the rule's quadrature of ‖h‖₁).
    let d1_total = d1 + b.g * exact_h1() * rule.fill * s.gains.eps2;
    for (lam, eps, lam0, eps0, d) in [
        (
            s.gains.lambda1,
            s.gains.eps1,
            s.given.lambda1,
            s.given.eps1,
            d1_total,
        ),
        (
            s.gains.lambda2,
            s.gains.eps2,
            s.given.lambda2,
            s.given.eps2,
            d2,
        ),
    ] {
        let want = lam0.max(d);
        assert!((lam - want).abs() < 1e-7 * want, "λ {lam} vs {want}");
        assert!((lam / eps - lam0 / eps0).abs() < 1e-9 * lam0 / eps0);
    }
}

/// ‖h‖₁ of s/(s² + 7s + 12), in closed form (`e3_gain_is_the_l1_norm_of_the_motor_loops_response`).
fn exact_h1() -> f64 {
    2.0 * (0.75f64.powi(3) - 0.75f64.powi(4))
}

/// The rule's gains hold what the λ2 = 1 law cannot: on the 2DSFL with the true springs ×0.8
/// the λ2 = 1 law's s2 escapes its band at 0.38 s (`docs/NLINK.md` §3), where the rule's
/// motor-loop perturbation D2 peaks; the gains `--bands 0.2` gives for the nominal scenario
/// keep every |s| inside its band over the first second and track (max |e1| after 0.5 s below
/// 0.2°: the rule's bands cost accuracy, 0.07° over 10 s). 1 s runs, about a second each.
#[test]
fn band_rule_holds_the_2dsfl_at_0p8_where_lambda2_1_escapes() {
    let nominal = scenario("nlink/track_sine_2dsfl.toml");
    let b = bands(&nominal, &BandRule::default()).unwrap();
    let peak = &b.stages[0];
    assert!(
        (peak.d2_t - 0.38).abs() < 0.01,
        "stage 1's D2 peaks at {} s",
        peak.d2_t
    );
    let g = b.envelope();
    let soft = set(
        scenario("nlink/track_sine_2dsfl_ks0.8.toml"),
        "timing.duration_s",
        1.0,
    );
    let run = soft.run(&mut |_| {}).unwrap();
    assert!(run.metrics.barrier_escapes > 0, "λ2 = 1 no longer escapes");
    let mut ruled = soft;
    for (k, v) in [
        ("lambda1", g.lambda1),
        ("eps1", g.eps1),
        ("lambda2", g.lambda2),
        ("eps2", g.eps2),
    ] {
        ruled = set(ruled, &format!("controller.gains.{k}"), v);
    }
    let run = ruled.run(&mut |_| {}).unwrap();
    let m = &run.metrics;
    assert!(run.stopped.is_none(), "{:?}", run.stopped);
    assert_eq!(m.barrier_escapes, 0);
    assert!(m.max_abs_s2_ratio.unwrap() < 1.0 && m.max_abs_s1_ratio.unwrap() < 1.0);
    let e = m.max_abs_e1_deg_after.unwrap();
    assert!(e < 0.2, "max |e1| after 0.5 s: {e}°");
}

/// Bad input is refused with the fix: a law without bands, and δ outside (0, 1).
#[test]
fn band_rule_refuses_a_law_without_bands_and_a_bad_delta() {
    let lqr = scenario("lqr_sine.toml");
    let e = bands(&lqr, &BandRule::default()).unwrap_err().to_string();
    assert!(
        e.contains("barrier law") && e.contains("controller.kind"),
        "{e}"
    );
    let sc = scenario("nlink/track_sine_2dsfl.toml");
    for delta in [0.0, 1.0, -0.2, f64::NAN] {
        let e = bands(
            &sc,
            &BandRule {
                delta,
                ..BandRule::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("(0, 1)"), "{delta}: {e}");
    }
}

/// `vector_ismc_bands` of `scenarios/compare/compare_nlink.toml` is the rule's output, not a
/// tuning: each of its λ1, ε1, λ2, ε2 is the largest the rule gives over the set's nominal
/// scenarios (2DSFL sine and square, vertical chain), rounded up to four significant digits
/// (so at most 1e-3 above it).
#[test]
fn compare_nlink_bands_entry_is_the_rule_over_its_arms() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("scenarios/compare/compare_nlink.toml")).unwrap();
    let set: toml::Table = toml::from_str(&text).unwrap();
    let entry = set["controllers"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c.get("label").and_then(|l| l.as_str()) == Some("vector_ismc_bands"))
        .expect("the entry")
        .get("gains")
        .unwrap()
        .clone();
    let mut want = [0.0f64; 4];
    for rel in [
        "nlink/track_sine_2dsfl.toml",
        "nlink/track_square_2dsfl.toml",
        "nlink/track_sine_chain4_vertical.toml",
    ] {
        let g = bands(&scenario(rel), &BandRule::default())
            .unwrap()
            .envelope();
        for (w, v) in want.iter_mut().zip([g.lambda1, g.eps1, g.lambda2, g.eps2]) {
            *w = w.max(v);
        }
    }
    for (k, w) in ["lambda1", "eps1", "lambda2", "eps2"].iter().zip(want) {
        let v = entry[*k].as_float().unwrap();
        assert!(v >= w && v <= w * (1.0 + 1e-3), "{k}: entry {v}, rule {w}");
    }
}

/// `flexarm analyze --bands 0.2` writes bands.md beside the analysis and prints the gains; a
/// δ outside (0, 1) exits 2 with the fix and writes nothing.
#[test]
fn the_command_writes_bands_md_and_refuses_a_bad_delta() {
    let dir = std::env::temp_dir().join(format!("flexarm-bands-cli-{}", std::process::id()));
    let run = |delta: &str| {
        std::process::Command::new(env!("CARGO_BIN_EXE_flexarm"))
            .args(["analyze", "nlink/track_sine_2dsfl", "--bands", delta, "-o"])
            .arg(&dir)
            .output()
            .unwrap()
    };
    let o = run("0.2");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("lambda2 = "));
    let md = std::fs::read_to_string(dir.join("track_sine_2dsfl/bands.md")).unwrap();
    assert!(
        md.contains("[controller.gains]") && !md.contains("NaN"),
        "{md}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
    let o = run("1.5");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("(0, 1)"));
    assert!(!dir.exists());
}
