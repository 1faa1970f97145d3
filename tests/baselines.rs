//! End-to-end tests of the baseline controllers: each stabilises the nominal plant
//! and tracks the paper's sine with a bounded error, the PID's anti-windup works under
//! saturation, and every baseline scenario file runs. Horizons are short (≤ 3 s at the paper's
//! 1e-5 s) to keep the suite fast; tolerances and their reasons sit next to each assertion.

use std::path::Path;

use flexarm::control::{BarrierIsmcGains, ClassicalIsmcGains, PidGains, SmdStart, Switching};
use flexarm::scenario::{
    BarrierIsmcSpec, ClassicalIsmcSpec, ControllerSpec, LqrSpec, PerStage, PidSpec,
    PolePlacementSpec, ReferenceSpec, Scenario, SuperTwistingSpec,
};

/// Every controller of the comparison, with its default gains.
fn all_controllers() -> Vec<ControllerSpec> {
    vec![
        ControllerSpec::BarrierIsmc(BarrierIsmcSpec {
            smd_start: SmdStart::Zero,
            barrier_clamp: 0.999,
            gains: BarrierIsmcGains::default(),
        }),
        ControllerSpec::Lqr(LqrSpec::default()),
        ControllerSpec::PolePlacement(PolePlacementSpec::default()),
        ControllerSpec::Pid(PidSpec::default()),
        ControllerSpec::ClassicalIsmc(ClassicalIsmcSpec {
            switching: Switching::Sign,
            gains: ClassicalIsmcGains::default(),
        }),
        ControllerSpec::ClassicalIsmc(ClassicalIsmcSpec {
            switching: Switching::BoundaryLayer,
            gains: ClassicalIsmcGains::default(),
        }),
        ControllerSpec::SuperTwisting(SuperTwistingSpec::default()),
    ]
}

fn name(c: &ControllerSpec) -> String {
    match c {
        ControllerSpec::ClassicalIsmc(s) => format!("classical_ismc/{:?}", s.switching),
        other => format!("{other:?}")
            .split('(')
            .next()
            .unwrap_or("?")
            .to_string(),
    }
}

fn paper_sine() -> Scenario {
    Scenario::from_file(Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/paper_sine.toml"
    )))
    .unwrap()
}

/// Runs `c` on the nominal plant without disturbance, xd ≡ 0, from `x0_deg`, for `t` s;
/// returns (y, α) at the end in degrees, or why the run failed.
fn regulate(c: &ControllerSpec, x0_deg: [f64; 4], t: f64) -> Result<(f64, f64), String> {
    let sc = paper_sine()
        .modified(|s| {
            s.controller = c.clone();
            s.reference = Some(PerStage::One(ReferenceSpec::Sine {
                amplitude_deg: 0.0,
                frequency_hz: 0.1,
                phase_deg: 0.0,
                onset_s: 0.0,
            }));
            s.plant.disturbance = Default::default();
            s.plant.initial_state_deg = x0_deg.to_vec();
            s.timing.duration_s = t;
        })
        .map_err(|e| e.to_string())?;
    let out = sc.run(&mut |_| {}).map_err(|e| e.to_string())?;
    if let Some(e) = out.stopped {
        return Err(format!("stopped: {e}"));
    }
    let tr = &out.trajectory.stages[0];
    if !tr
        .u
        .iter()
        .chain(&tr.y)
        .chain(&tr.alpha)
        .all(|v| v.is_finite())
    {
        return Err("non-finite sample".into());
    }
    let n = tr.y.len() - 1;
    Ok((tr.y[n].to_degrees(), tr.alpha[n].to_degrees()))
}

/// Regulation on the nominal plant without disturbance to xd ≡ 0, from two initial states at
/// rest: a rigid offset (y = θ = 2°, α = 0; 3 s) and a deflected link (y = 2°, θ = 0, α = 2°;
/// 8 s). At the end the tip and the deflection are within 0.02° of zero (the super-twisting
/// cascade keeps a limit cycle of ~0.01° in α, its residual vibration in the comparison; the
/// others are far below). The rigid offset settles in < 3 s for every design (the slowest, the
/// PID's integral mode ~1/Ti = 1.4 s⁻¹). The deflected link is harder: the sliding-mode
/// baselines share the paper's differentiator started at zero, whose start-up transient kicks
/// s1 to ~5 rad/s, and with switching gains from the perturbation bound (k1 = 1.9 rad/s²) the
/// reaching phase takes ~5 s — hence 8 s. The paper's barrier ISMC is held to the rigid offset
/// only: from a deflected link s2 leaves its band in the first RK4 stage (|s2| ≈ 700 ε2) and
/// the clamped law diverges — a property of the paper's controller as written, not of the
/// baselines (`docs/COMPARE.md`).
#[test]
fn every_controller_stabilises_the_nominal_plant() {
    let mut runs = Vec::new();
    for c in all_controllers() {
        let mut cases = vec![([2.0, 0.0, 2.0, 0.0], 3.0)];
        if !matches!(c, ControllerSpec::BarrierIsmc(_)) {
            cases.push(([2.0, 0.0, 0.0, 0.0], 8.0));
        }
        for (x0, t) in cases {
            runs.push((c.clone(), x0, t));
        }
    }
    // The 13 runs are independent: two threads share them (this test is most of the file's
    // cost), and the results are checked in order afterwards.
    let results: Vec<_> = std::thread::scope(|sc| {
        let half = runs.len().div_ceil(2);
        let handles: Vec<_> = runs
            .chunks(half)
            .map(|chunk| {
                sc.spawn(move || {
                    chunk
                        .iter()
                        .map(|(c, x0, t)| regulate(c, *x0, *t))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let mut failures = Vec::new();
    for ((c, x0, t), result) in runs.iter().zip(results) {
        match result {
            Ok((y, alpha)) if y.abs() < 0.02 && alpha.abs() < 0.02 => {}
            Ok((y, alpha)) => failures.push(format!(
                "{} from {x0:?}: at {t} s y = {y}°, α = {alpha}°",
                name(c)
            )),
            Err(e) => failures.push(format!("{} from {x0:?}: {e}", name(c))),
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Tracking the paper's scenario I (smoothed sine, TL = 0.35 sin(0.63 t), nominal stiffness)
/// for 3 s: max|e1| after 0.5 s below a per-controller bound, about twice what the 20 s
/// comparison measures (barrier 0.0195°, LQR 0.086°, pole placement 0.121°, PID 4.37° at the
/// onset — it has no feedforward and Tyreus–Luyben's bandwidth, so it lags by ~1.3° in steady
/// state —, sign ISMC 1.4e-4°, boundary layer 0.0040°, super-twisting 0.0010°). The bounds pin
/// the ordering of magnitudes without flaking on the last digit.
#[test]
fn every_controller_tracks_the_paper_sine_with_a_bounded_error() {
    let base = paper_sine();
    let bounds = [0.04, 0.2, 0.25, 6.0, 1e-3, 0.01, 0.003];
    for (c, bound) in all_controllers().into_iter().zip(bounds) {
        let sc = base
            .modified(|s| {
                s.controller = c.clone();
                s.timing.duration_s = 3.0;
            })
            .unwrap();
        let out = sc.run(&mut |_| {}).unwrap();
        assert!(
            out.stopped.is_none(),
            "{}: stopped: {:?}",
            name(&c),
            out.stopped
        );
        let e = out
            .metrics
            .max_abs_e1_deg_after
            .expect("the run covers the window");
        assert!(
            e < bound && e.is_finite(),
            "{}: max|e1| after 0.5 s = {e}° (bound {bound}°)",
            name(&c)
        );
    }
}

/// The PID's back-calculation anti-windup under saturation: a raw 35° step with |Vm| ≤ 1 V
/// keeps the loop saturated for a few tenths of a second (> 2 % of the 5 s run). Without
/// anti-windup the integrator winds up and the tip overshoots by 10.5°; with it by 1.1°
/// (measured); the test asks for at most half, and the tip settled within 0.5° after 4 s.
#[test]
fn pid_anti_windup_limits_overshoot_under_saturation() {
    let base = paper_sine();
    let run = |anti_windup: bool| {
        let sc = base
            .modified(|s| {
                s.controller = ControllerSpec::Pid(PidSpec {
                    gains: PidGains {
                        anti_windup,
                        ..Default::default()
                    },
                });
                s.reference = Some(PerStage::One(ReferenceSpec::Square {
                    amplitude_deg: 35.0,
                    period_s: 20.0,
                }));
                s.plant.disturbance = Default::default();
                s.saturation.enabled = true;
                s.saturation.limit_v = 1.0;
                s.timing.period_s = 1e-4;
                s.timing.duration_s = 5.0;
            })
            .unwrap();
        let out = sc.run(&mut |_| {}).unwrap();
        assert!(out.stopped.is_none());
        let t = out.trajectory.t;
        let tr = &out.trajectory.stages[0];
        let overshoot =
            tr.y.iter()
                .map(|y| y.to_degrees() - 35.0)
                .fold(f64::NEG_INFINITY, f64::max);
        let late = t
            .iter()
            .zip(&tr.y)
            .filter(|(t, _)| **t >= 4.0)
            .map(|(_, y)| (y.to_degrees() - 35.0).abs())
            .fold(0.0, f64::max);
        let saturated =
            tr.u.iter().filter(|v| v.abs() >= 1.0 - 1e-12).count() as f64 / tr.u.len() as f64;
        (overshoot, late, saturated, out.metrics.max_abs_vm)
    };
    let (os_aw, late_aw, sat_aw, vmax) = run(true);
    let (os_free, _, sat_free, _) = run(false);
    assert!(
        vmax <= 1.0 + 1e-12,
        "the applied voltage respects the limit: {vmax}"
    );
    assert!(
        sat_aw > 0.02 && sat_free > 0.02,
        "the step saturates the loop ({sat_aw}, {sat_free} of the samples)"
    );
    assert!(
        os_aw < 0.5 * os_free,
        "overshoot with anti-windup {os_aw}° vs without {os_free}°"
    );
    assert!(
        late_aw < 0.5,
        "with anti-windup settled within 0.5° after 4 s: {late_aw}°"
    );
}

/// Every scenario file directly in scenarios/ (the paper's and the baselines') resolves and
/// runs 0.05 s without stopping: the files are valid against the strict schema.
#[test]
fn every_scenario_file_resolves_and_runs_briefly() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios"));
    let files = flexarm::scenario::collect_files(&[dir.to_path_buf()]).unwrap();
    let baselines = [
        "lqr",
        "pole_placement",
        "pid",
        "ismc_sign",
        "ismc_boundary_layer",
        "super_twisting",
    ];
    for b in baselines {
        for r in ["sine", "square"] {
            assert!(
                files.iter().any(|f| f.ends_with(format!("{b}_{r}.toml"))),
                "scenarios/{b}_{r}.toml is missing"
            );
        }
    }
    for f in &files {
        let sc = Scenario::from_file(f).unwrap();
        let sc = sc.modified(|s| s.timing.duration_s = 0.05).unwrap();
        let out = sc.run(&mut |_| {}).unwrap();
        assert!(
            out.stopped.is_none() || f.to_string_lossy().contains("_raw"),
            "{}: {:?}",
            f.display(),
            out.stopped
        );
    }
}

/// The baselines' scenario files hold the controllers' defaults (so the files and the
/// compare set run the same tuned controllers).
#[test]
fn baseline_scenario_files_hold_the_default_gains() {
    let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios"));
    let want = all_controllers();
    for (file, expect) in [
        ("lqr", &want[1]),
        ("pole_placement", &want[2]),
        ("pid", &want[3]),
        ("ismc_sign", &want[4]),
        ("ismc_boundary_layer", &want[5]),
        ("super_twisting", &want[6]),
    ] {
        for r in ["sine", "square"] {
            let sc = Scenario::from_file(&dir.join(format!("{file}_{r}.toml"))).unwrap();
            assert_eq!(&sc.spec.controller, expect, "{file}_{r}.toml");
        }
    }
}

/// A surface gain written in the law's flat `[controller.gains]` table lands in the flattened
/// `SurfaceGains`; the keys not written keep their defaults (paper Table 2), on both laws.
#[test]
fn flat_surface_gains_reach_the_flattened_struct() {
    use flexarm::control::{ClassicalIsmcGains, SuperTwistingGains, SurfaceGains};
    let c: ClassicalIsmcGains = toml::from_str("c1 = 20\nk1 = 2.5\n").unwrap();
    let want = SurfaceGains {
        c1: 20.0,
        ..SurfaceGains::default()
    };
    assert_eq!(
        c,
        ClassicalIsmcGains {
            surface: want,
            k1: 2.5,
            ..Default::default()
        }
    );
    let t: SuperTwistingGains = toml::from_str("ko = 500.0\nb2 = 900.0\n").unwrap();
    let want = SurfaceGains {
        ko: 500.0,
        ..SurfaceGains::default()
    };
    assert_eq!(
        t,
        SuperTwistingGains {
            surface: want,
            b2: 900.0,
            ..Default::default()
        }
    );
    // and they are written back flat, in the order of the table
    let text = toml::to_string(&ClassicalIsmcGains::default()).unwrap();
    let keys: Vec<&str> = text
        .lines()
        .map(|l| l.split(" =").next().unwrap())
        .collect();
    assert_eq!(
        keys,
        ["c1", "c2", "c3", "c4", "ko", "gamma_o", "tau_o", "k1", "k2", "phi1", "phi2"]
    );
}

/// Bad controller input is an error naming the file and the field, never a panic.
#[test]
fn bad_baseline_input_names_the_field() {
    let base = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/pid_sine.toml"
    ))
    .unwrap();
    // The file with its [controller] section (up to [timing]) replaced.
    let with = |controller: &str| {
        let (head, rest) = base.split_once("[controller]").unwrap();
        let (_, tail) = rest.split_once("[timing]").unwrap();
        format!("{head}{controller}\n[timing]{tail}")
    };
    let cases = [
        (with("[controller]\nkind = \"pid\"\n[controller.gains]\nkp = -1.0\n"), "controller.gains.kp"),
        (with("[controller]\nkind = \"pid\"\n[controller.gains]\nkd = 3.0\n"), "kd"),
        (with("[controller]\nkind = \"lqr\"\nfeedforward = \"sideways\"\n"), "sideways"),
        (with("[controller]\nkind = \"lqr\"\n[controller.weights]\nq = [0.0, 0.0, 0.0, 1.0]\n"), "q[0]"),
        (with("[controller]\nkind = \"pole_placement\"\n[controller.poles]\nextra_poles = [-30.0, 2.0]\n"), "controller.poles.extra_poles[1]"),
        (with("[controller]\nkind = \"super_twisting\"\n[controller.gains]\nb2 = 0.0\n"), "controller.gains.b2"),
        (with("[controller]\nkind = \"classical_ismc\"\nswitching = \"tanh\"\n"), "tanh"),
        // The surface gains are flattened into the law's table, which still refuses a typo
        // (on either side of the flattening) and a bad surface gain.
        (with("[controller]\nkind = \"classical_ismc\"\n[controller.gains]\nc5 = 1.0\n"), "unknown field `c5`"),
        (with("[controller]\nkind = \"super_twisting\"\n[controller.gains]\nbb2 = 1.0\n"), "unknown field `bb2`"),
        (with("[controller]\nkind = \"super_twisting\"\n[controller.gains]\ntau_o = 0.0\n"), "controller.gains.tau_o"),
    ];
    for (text, want) in cases {
        let e = Scenario::from_str(&text, "pid_sine.toml", Path::new("scenarios"), "pid_sine")
            .err()
            .unwrap_or_else(|| panic!("accepted: {want}"));
        let msg = e.to_string();
        assert!(msg.contains("pid_sine.toml") && msg.contains(want), "{msg}");
        assert_eq!(e.exit_code(), 2);
    }
}
