//! The rapier multibody plant against the analytic 4-state model. Each test names
//! what it pins; every tolerance says where it comes from.

use std::path::Path;

use flexarm::model::{ArmDescription, Disturbance};
use flexarm::plant::rapier::{RapierOptions, SpringModel};
use flexarm::plant::{AnalyticPlant, Plant, RapierPlant, State};
use flexarm::scenario::{PlantKind, Scenario};
use flexarm::sim::{Coupling, Trajectory};
use flexarm::validate::compare;

const OPEN_LOOP: &str = include_str!("../scenarios/openloop_sine.toml");
const OPEN_LOOP_TL: &str = include_str!("../scenarios/openloop_sine_tl.toml");
const PAPER_SINE: &str = include_str!("../scenarios/paper_sine.toml");

fn scenario(text: &str, name: &str) -> Scenario {
    Scenario::from_str(text, name, Path::new("scenarios"), name).expect("shipped scenario parses")
}

/// The open-loop file on `kind`, with the voltage held and rapier stepping every `h`, the
/// analytic plant at an RK4 step ≤ 1e-4 s, recorded every 1 ms (as `flexarm validate`).
fn open_loop_run(text: &str, kind: PlantKind, h: f64, duration: f64) -> Trajectory {
    let sc = scenario(text, "open_loop");
    let mut spec = sc.spec.clone();
    spec.plant.kind = kind;
    spec.timing.period_s = h;
    spec.timing.substeps = ((h / 1e-4).ceil() as u32).max(1);
    spec.timing.duration_s = duration;
    spec.output.record_every_s = 1e-3;
    let sc = Scenario::resolve(spec, "open_loop", Path::new("scenarios")).expect("resolves");
    let out = sc.run(&mut |_| {}).expect("runs");
    assert!(out.stopped.is_none(), "{:?}", out.stopped);
    out.trajectory
}

/// max |Δy|, |Δα|, |Δθ| in degrees between rapier and analytic on an open-loop file at h.
fn open_loop_errors(text: &str, h: f64) -> [f64; 3] {
    let a = open_loop_run(text, PlantKind::Analytic, h, 5.0);
    let r = open_loop_run(text, PlantKind::Rapier, h, 5.0);
    let (dy, da, dt, _, n) = compare(&a, &r).unwrap();
    assert_eq!(n, 5001, "both runs cover 5 s at 1 ms");
    [dy.to_degrees(), da.to_degrees(), dt.to_degrees()]
}

/// `openloop_sine.toml` (Vm = 1 + 3 sin(π t) V, 5 s) at h = 1e-4 s: measured max|Δy| =
/// 4.13e-3°, max|Δα| = 1.67e-3°, max|Δθ| = 2.69e-3° (`flexarm validate`). The bounds are the
/// measured values + 20 %: the error is deterministic, so the margin only absorbs harmless
/// changes (rapier's round-off order), while a wrong variant fails it (implicit spring:
/// Δy = 7.7e-3°, explicit damping: 3.4e-2°), as does any modelling error (a torque off by
/// 1 % moves y by ≫ 0.01° over the 10 rad the arm turns). 2.8 times tighter than the 0.014°
/// an earlier rapier prototype of this plant reached at the same step.
#[test]
fn open_loop_sine_agrees_with_analytic_within_measured_bound_at_1e_4() {
    let [dy, da, dt] = open_loop_errors(OPEN_LOOP, 1e-4);
    eprintln!("open loop 1e-4: Δy {dy:.4e}°, Δα {da:.4e}°, Δθ {dt:.4e}°");
    assert!(dy < 5.0e-3, "max|Δy| = {dy:.4e}° (bound 5.0e-3°)");
    assert!(da < 2.0e-3, "max|Δα| = {da:.4e}° (bound 2.0e-3°)");
    assert!(dt < 3.3e-3, "max|Δθ| = {dt:.4e}° (bound 3.3e-3°)");
    // Not vacuous: rapier is a different integrator, so the difference is not zero.
    assert!(
        dy > 1e-4,
        "max|Δy| = {dy:.4e}° is suspiciously small (same integrator on both sides?)"
    );
}

/// rapier's symplectic Euler is first order: from h = 1e-3 to 1e-4 s the max|Δy| and max|Δα|
/// against the analytic model fall by 10 (accepted 10 ± 3, the project's criterion for first
/// order; measured 9.98 and 9.84 on
/// `openloop_sine_tl.toml`, which also exercises the disturbance torque Jarm·TL on the link).
#[test]
fn open_loop_error_is_first_order_in_the_physics_step() {
    let coarse = open_loop_errors(OPEN_LOOP_TL, 1e-3);
    let fine = open_loop_errors(OPEN_LOOP_TL, 1e-4);
    for (i, what) in [(0, "y"), (1, "α")] {
        let ratio = coarse[i] / fine[i];
        eprintln!("Δ{what}: ratio {ratio:.4}");
        assert!(
            (7.0..=13.0).contains(&ratio),
            "Δ{what}: {:.4e}° → {:.4e}°, ratio {ratio:.3} per decade (want 10 ± 3)",
            coarse[i],
            fine[i]
        );
    }
}

/// Period and energy of a free vibration with the motor off, all damping off (Beq = Bf = 0,
/// Km = 0 so no back-EMF, Vm = 0): the link plucked to α = 5° with everything at rest swings
/// at ω = sqrt(Ks (1/Jeq + 1/Jarm)) = 33.41 rad/s (T = 0.1881 s) about the centre of mass of
/// the pair.
fn pluck(spring: SpringModel, h: f64, duration: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut desc = ArmDescription::srv02();
    let s = &mut desc.stages[0];
    (s.beq, s.motor.km, s.flex_damping) = (0.0, 0.0, 0.0);
    let opts = RapierOptions {
        spring,
        ..RapierOptions::default()
    };
    let mut p = RapierPlant::new(&desc, &[Disturbance::NONE], opts).unwrap();
    p.reset(&[5f64.to_radians(), 0.0, 0.0, 0.0]).unwrap();
    let n = (duration / h).round() as usize;
    let (mut t, mut alpha, mut energy) = (vec![0.0], vec![5f64.to_radians()], vec![p.energy()]);
    for k in 0..n {
        p.advance(k as f64 * h, h, &[0.0]).unwrap();
        let x = p.state();
        t.push((k + 1) as f64 * h);
        alpha.push(x[0] - x[2]);
        energy.push(p.energy());
    }
    (t, alpha, energy)
}

/// Mean period from the upward zero crossings of α (linear interpolation between samples).
fn mean_period(t: &[f64], a: &[f64]) -> (f64, usize) {
    let mut crossings = Vec::new();
    for i in 1..a.len() {
        if a[i - 1] < 0.0 && a[i] >= 0.0 {
            crossings.push(t[i - 1] + (t[i] - t[i - 1]) * (-a[i - 1]) / (a[i] - a[i - 1]));
        }
    }
    let n = crossings.len() - 1;
    ((crossings[n] - crossings[0]) / n as f64, n)
}

/// The default (explicit, symplectic) spring at h = 1e-4 s over 2 s (10 periods): the period
/// matches 2π/ω to 0.5 % (symplectic Euler's frequency error is (ωh)²/24 ≈ 5e-7 and
/// the crossing interpolation error ~1e-6, so anything near 0.5 % is a modelling error: a 1 %
/// inertia error already shifts T by 0.5 %). Energy never grows: symplectic Euler conserves a
/// modified energy, so E_n oscillates within ±ωh/2 of E_0 (ωh = 3.3e-3) without drift; we check
/// E_n ≤ E_0 (1 + ωh) at every step and that the largest energy of the last period exceeds that
/// of the first by less than 1e-9 E_0 (no secular growth).
#[test]
fn plucked_link_vibrates_at_analytic_frequency_and_energy_never_grows() {
    let p = ArmDescription::srv02().lumped().unwrap();
    let omega = (p.ks * (1.0 / p.jeq + 1.0 / p.jarm)).sqrt();
    let h = 1e-4;
    let (t, a, e) = pluck(SpringModel::Explicit, h, 2.0);
    let (period, n) = mean_period(&t, &a);
    let want = 2.0 * std::f64::consts::PI / omega;
    eprintln!("pluck: period {period:.7} s vs {want:.7} s over {n} periods");
    assert!(n >= 9, "{n} periods seen");
    assert!(
        ((period - want) / want).abs() < 5e-3,
        "period {period:.6} s vs 2π/ω = {want:.6} s"
    );
    let e0 = e[0];
    let worst = e
        .iter()
        .map(|v| v / e0 - 1.0)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        worst <= omega * h,
        "energy rose to E0·(1 + {worst:.3e}) > E0·(1 + ωh = {:.3e})",
        omega * h
    );
    let per = (want / h).round() as usize;
    let first = e[..per].iter().cloned().fold(0.0, f64::max);
    let last = e[e.len() - per..].iter().cloned().fold(0.0, f64::max);
    eprintln!("pluck energy: worst rise {worst:.3e} (bound ωh = {:.3e}); max first period {first:e}, last {last:e}", omega * h);
    assert!(
        last <= first + 1e-9 * e0,
        "energy drifts up: max over the first period {first:e} J, over the last {last:e} J"
    );
}

/// The implicit spring variant is backward Euler for the vibration: its energy decreases at
/// every step (to 1e-12 relative round-off) and its period is still right to 0.5 %.
#[test]
fn implicit_spring_pluck_energy_decreases_monotonically() {
    let p = ArmDescription::srv02().lumped().unwrap();
    let omega = (p.ks * (1.0 / p.jeq + 1.0 / p.jarm)).sqrt();
    let (t, a, e) = pluck(SpringModel::Implicit, 1e-4, 1.0);
    for w in e.windows(2) {
        assert!(
            w[1] <= w[0] * (1.0 + 1e-12),
            "energy grew: {} → {}",
            w[0],
            w[1]
        );
    }
    let (period, _) = mean_period(&t, &a);
    let want = 2.0 * std::f64::consts::PI / omega;
    assert!(
        ((period - want) / want).abs() < 5e-3,
        "period {period:.6} s vs {want:.6} s"
    );
    // Backward Euler damps the amplitude as e^{−ω²h t/2}: energy ratio e^{−ω²h t} = 0.894 after
    // 1 s at 1e-4 s (accepted ±1 %: the discrete rate differs from the asymptotic one by O((ωh)²)).
    let ratio = e.last().unwrap() / e[0];
    let want_ratio = (-omega * omega * 1e-4 * 1.0).exp();
    eprintln!("implicit pluck: energy ratio {ratio:.6} vs {want_ratio:.6}");
    assert!(
        (ratio / want_ratio - 1.0).abs() < 1e-2,
        "energy ratio {ratio:.5} vs e^(−ω²h t) = {want_ratio:.5}"
    );
}

/// Runs `plant` from rest under Vm = 1 + 3 sin(π t) for `steps` steps of `h`; returns the states.
fn drive(plant: &mut dyn Plant, h: f64, steps: usize) -> Vec<State> {
    plant.reset(&[0.0; 4]).unwrap();
    let x = |p: &dyn Plant| State::from_column_slice(&p.state()[..4]);
    let mut xs = vec![x(plant)];
    for k in 0..steps {
        let t = k as f64 * h;
        plant
            .advance(t, h, &[1.0 + 3.0 * (std::f64::consts::PI * t).sin()])
            .unwrap();
        xs.push(x(plant));
    }
    xs
}

fn max_diff(a: &[State], b: &[State]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).amax())
        .fold(0.0, f64::max)
}

/// The plant built from the URDF (link COM 0.149 m off the axis, I_cm + m r² = Jarm) and the
/// plant built in code from the same lumped numbers (`ArmDescription::from_params`: COMs on
/// the axis, isotropic inertias Jeq and Jarm) move identically: 1 s of driven motion with the
/// disturbance at h = 1e-4 s agrees to 1e-12 in every state (rad, rad/s). The two mass
/// matrices agree to a few ulps (measured state difference 3.6e-15 on states of size 10; the
/// bound leaves a factor 300 for round-off growth on other platforms), while a real modelling
/// difference (the COM term m r² missing from the parallel axis, 43 % of Jarm) would show at
/// the 1e-1 level.
#[test]
fn urdf_built_plant_and_in_code_plant_agree_to_round_off() {
    let urdf = ArmDescription::srv02();
    let code = ArmDescription::from_params(urdf.lumped().unwrap());
    assert_ne!(
        urdf.stages[0].link.com, code.stages[0].link.com,
        "the URDF's link COM is off the axis, the in-code one on it"
    );
    let d = Disturbance {
        amplitude: 0.35,
        omega: 0.63,
        phase: 0.0,
    };
    let mut a = RapierPlant::new(&urdf, &[d], RapierOptions::default()).unwrap();
    let mut b = RapierPlant::new(&code, &[d], RapierOptions::default()).unwrap();
    let (xa, xb) = (drive(&mut a, 1e-4, 10_000), drive(&mut b, 1e-4, 10_000));
    let diff = max_diff(&xa, &xb);
    eprintln!("URDF vs in-code: {diff:e}");
    assert!(diff < 1e-12, "URDF vs in-code plant differ by {diff:e}");
    assert!(
        xa.last().unwrap()[0].abs() > 1.0,
        "the arm moved (y = {})",
        xa.last().unwrap()[0]
    );
}

/// The same arm with its whole kinematic tree rolled by 90° (motor joint `rpy="π/2 0 0"`: the
/// axis is −y in the world) moves exactly as the shipped one: the joint frames, the world axis
/// of the torques and the gravity direction (along the axis) are built from the description,
/// not assumed to be z. Gravity is rolled with the tree (−9.81 m/s² along the rolled axis, as
/// it is along the shipped one). Tolerance as in the URDF-vs-code test.
#[test]
fn rolled_urdf_frames_give_the_same_motion() {
    let text = flexarm::model::SRV02_URDF.replacen(
        "<origin xyz=\"0 0 0.1\" rpy=\"0 0 0\"/>",
        "<origin xyz=\"0 0 0.1\" rpy=\"1.5707963267948966 0 0\"/>",
        1,
    );
    assert_ne!(text, flexarm::model::SRV02_URDF);
    let mut rolled = ArmDescription::from_urdf_str(&text, "rolled").unwrap();
    let shipped = ArmDescription::srv02();
    rolled.gravity = rolled.stages[0].motor_joint.origin_rot * shipped.gravity;
    let mut a = RapierPlant::new(&shipped, &[Disturbance::NONE], RapierOptions::default()).unwrap();
    let mut b = RapierPlant::new(&rolled, &[Disturbance::NONE], RapierOptions::default()).unwrap();
    let diff = max_diff(&drive(&mut a, 1e-4, 10_000), &drive(&mut b, 1e-4, 10_000));
    eprintln!("rolled vs shipped: {diff:e}");
    assert!(diff < 1e-12, "rolled vs shipped arm differ by {diff:e}");
}

/// The paper's scenario I (barrier ISMC + SMD, smoothed sine, TL) on rapier stays close to the
/// analytic plant in the same sampled loop (T = 1e-5 s, rapier one physics step per period)
/// over the first 1 s (the onset, where |Vm| and α peak). Measured (discrete-time controller,
/// the sampled default): max|Δy| = 1.64e-4°, max|Δα| = 2.9e-5°, max|ΔVm| = 5.5e-4 V (rapier's
/// first-order error at h = 1e-5 s, fed back through the controller, whose inner barrier rides
/// at 0.99 ε2 and so amplifies small differences); bounds ≈ measured × 1.5–2. All are two
/// orders below the loop's own tracking error (0.02°): the plants
/// are interchangeable for the paper's metrics, and a modelling error (e.g. a missing
/// back-EMF term, 4.6 times Beq) would show at the degree level.
#[test]
fn closed_loop_paper_sine_on_rapier_stays_near_analytic() {
    let base = scenario(PAPER_SINE, "paper_sine");
    let run = |kind| {
        let mut spec = base.spec.clone();
        spec.plant.kind = kind;
        spec.timing.coupling = Coupling::Sampled;
        spec.timing.duration_s = 1.0;
        spec.output.record_every_s = 1e-5;
        let sc = Scenario::resolve(spec, "paper_sine", Path::new("scenarios")).unwrap();
        let out = sc.run(&mut |_| {}).unwrap();
        assert!(out.stopped.is_none());
        out.trajectory
    };
    let (a, r) = (run(PlantKind::Analytic), run(PlantKind::Rapier));
    let (dy, da, _, dvm, n) = compare(&a, &r).unwrap();
    assert_eq!(n, 100_001);
    let (dy, da) = (dy.to_degrees(), da.to_degrees());
    eprintln!("closed loop 1 s: max|Δy| = {dy:.4e}°, max|Δα| = {da:.4e}°, max|ΔVm| = {dvm:.4e} V");
    assert!(dy < 3.3e-4, "max|Δy| = {dy:.3e}° (bound 3.3e-4°)");
    assert!(da < 4.5e-5, "max|Δα| = {da:.3e}° (bound 4.5e-5°)");
    assert!(dvm < 8.3e-4, "max|ΔVm| = {dvm:.3e} V (bound 8.3e-4 V)");
}

mod common;
use common::Rng;

/// A random state (angles ±π rad, rates ±10 rad/s), voltage (±10 V) and time (0–20 s).
fn random_case(rng: &mut Rng) -> (State, f64, f64) {
    (
        State::new(
            rng.sym(std::f64::consts::PI),
            rng.sym(10.0),
            rng.sym(std::f64::consts::PI),
            rng.sym(10.0),
        ),
        rng.sym(10.0),
        20.0 * rng.next(),
    )
}

/// RigidBodyDynamics.jl style, part 1: over 300 seeded random states and inputs (with the
/// paper's disturbance and a 0.8× stiffness), the acceleration rapier realises in one tiny
/// step, (v⁺ − v)/h at h = 1e-7 s, equals the analytic model's ẋ2, ẋ4 = f(t, x, Vm) to
/// 1e-5 relative. The only differences are O(h): rapier's implicit damping, h·dθ/Jeq =
/// 4.67e-6 relative (exactly the measured worst case), and the time of TL (≤ h·ω); round-off of v (1e-15) over Δv = h·a (≥ 1e-7 rad/s
/// for |a| ≥ 1 rad/s²) adds ≤ 1e-8, so 1e-5 (+ 1e-5 rad/s² absolute for accelerations near
/// zero) is met by a correct model and failed by any wrong coefficient (a 0.01 % error shows).
#[test]
fn one_step_acceleration_matches_analytic_model_over_random_states() {
    let desc = ArmDescription::srv02().with_stiffness_scale(0.8);
    let params = desc.lumped().unwrap();
    let d = Disturbance {
        amplitude: 0.35,
        omega: 0.63,
        phase: 0.0,
    };
    let mut plant = RapierPlant::new(&desc, &[d], RapierOptions::default()).unwrap();
    let analytic = AnalyticPlant::new(params.coefficients(), d, 1);
    let mut rng = Rng::new(0x5EED_F1E7_A12A_0003);
    let h = 1e-7;
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let (x, vm, t) = random_case(&mut rng);
        plant.reset(x.as_slice()).unwrap();
        plant.advance(t, h, &[vm]).unwrap();
        let x1 = plant.state();
        let f = analytic.derivative(t, &x, vm);
        for (i, name) in [(1, "ÿ"), (3, "θ̈")] {
            let a = (x1[i] - x[i]) / h;
            let err = (a - f[i]).abs() / (f[i].abs() + 1.0);
            worst = worst.max(err);
            assert!(
                err < 1e-5,
                "{name}: rapier {a} vs analytic {} at x = {x:?}, Vm = {vm}, t = {t}",
                f[i]
            );
        }
    }
    eprintln!("one-step acceleration: worst relative error {worst:e}");
    assert!(
        worst > 0.0,
        "rapier matched bit for bit: the test would not see an O(h) difference"
    );
}

/// RigidBodyDynamics.jl style, part 2: over 300 seeded random states and inputs at h = 1e-3 s
/// (large rates: rapier's Coriolis energy guard is active), one rapier step is exactly the
/// hand-derived semi-implicit Euler step of the 2-DoF model with the mass matrix
/// M = [[Jeq + Jarm, Jarm], [Jarm, Jarm]] (from the bodies), implicit damping
/// D = diag(Beq + ηmηgKtKmKg²/Rm, Bf) and explicit forces Q = [cv·Vm + Jarm TL(t),
/// −Ks(α − α0) + Jarm TL(t)]: (M + hD) v⁺ = M v + h Q, q⁺ = q + h v⁺. Tolerance 1e-11 per
/// state (rad, rad/s) for states of size ≤ 10: rapier builds M from 3-D Jacobians, body inertia
/// rotations and a 0.149 m COM offset, i.e. a few hundred floating-point operations at 1e-16
/// (measured worst 1.0e-13).
#[test]
fn one_step_response_is_exactly_semi_implicit_euler_of_the_analytic_model() {
    let mut desc = ArmDescription::srv02();
    (desc.stages[0].flex_damping, desc.stages[0].rest_angle) = (0.004, 0.02);
    let params = desc.lumped().unwrap();
    let d = Disturbance {
        amplitude: 0.35,
        omega: 0.63,
        phase: 0.1,
    };
    let mut plant = RapierPlant::new(&desc, &[d], RapierOptions::default()).unwrap();
    let (jeq, jarm) = (
        desc.stages[0]
            .hub
            .inertia_about_axis(&desc.stages[0].motor_joint.axis),
        desc.stages[0]
            .link
            .inertia_about_axis(&desc.stages[0].flex_joint.axis),
    );
    let dth = params.beq + desc.stages[0].motor.back_emf_damping();
    let dal = params.flex_damping;
    let mut rng = Rng::new(0x0123_4567_89AB_CDEF);
    let h = 1e-3;
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let (x, vm, t) = random_case(&mut rng);
        plant.reset(x.as_slice()).unwrap();
        plant.advance(t, h, &[vm]).unwrap();
        let got = State::from_column_slice(plant.state());
        let (q, v) = ([x[2], x[0] - x[2]], [x[3], x[1] - x[3]]);
        let tl = jarm * d.accel(t);
        let qf = [
            params.motor_torque(vm, 0.0) + tl,
            -params.ks * (q[1] - params.spring_rest) + tl,
        ];
        // (M + hD) v⁺ = M v + h Q, solved by Cramer's rule.
        let (a11, a12, a21, a22) = (jeq + jarm + h * dth, jarm, jarm, jarm + h * dal);
        let b1 = (jeq + jarm) * v[0] + jarm * v[1] + h * qf[0];
        let b2 = jarm * v[0] + jarm * v[1] + h * qf[1];
        let det = a11 * a22 - a12 * a21;
        let v1 = [(b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det];
        let q1 = [q[0] + h * v1[0], q[1] + h * v1[1]];
        let want = State::new(q1[0] + q1[1], v1[0] + v1[1], q1[0], v1[0]);
        let err = (got - want).amax();
        worst = worst.max(err);
        assert!(err < 1e-11, "one step differs by {err:e}: rapier {got:?} vs hand-derived {want:?} (x = {x:?}, Vm = {vm}, t = {t})");
    }
    eprintln!("one step vs semi-implicit Euler: worst {worst:e}");
}

/// Runs are deterministic: the same scenario twice gives byte-identical trajectory.csv.
#[test]
fn rapier_runs_are_byte_identical() {
    let csv = || {
        let sc = scenario(OPEN_LOOP_TL, "openloop_sine_tl");
        let mut spec = sc.spec.clone();
        spec.timing.duration_s = 0.2;
        let sc = Scenario::resolve(spec, "x", Path::new("scenarios")).unwrap();
        let out = sc.run(&mut |_| {}).unwrap();
        flexarm::report::trajectory_csv(&out.trajectory, out.bands.is_some())
    };
    assert_eq!(csv(), csv());
}

/// rapier puts bodies to sleep after about 0.5 s at rest, and a sleeping body ignores torques
/// added without waking it (a rapier 0.36 behaviour, `src/plant/rapier/build.rs`). Sleeping is off: after 2 s at rest (Vm = 0), a 1 V
/// step moves the arm as the analytic model does (within rapier's first-order error at
/// h = 1e-3 s: measured 3.1e-4 rad in y and 1.2e-4 rad in θ after 0.2 s, bound 5e-4 rad; a
/// sleeping arm would stay at 0 while the analytic one turns 0.2 rad).
#[test]
fn arm_left_at_rest_still_responds_to_the_motor() {
    let desc = ArmDescription::srv02();
    let mut r = RapierPlant::new(&desc, &[Disturbance::NONE], RapierOptions::default()).unwrap();
    let mut a = AnalyticPlant::new(desc.lumped().unwrap().coefficients(), Disturbance::NONE, 10);
    r.reset(&[0.0; 4]).unwrap();
    a.reset(&[0.0; 4]).unwrap();
    let h = 1e-3;
    for k in 0..2200 {
        let vm = if k < 2000 { 0.0 } else { 1.0 };
        r.advance(k as f64 * h, h, &[vm]).unwrap();
        a.advance(k as f64 * h, h, &[vm]).unwrap();
    }
    let (xr, xa) = (
        State::from_column_slice(r.state()),
        State::from_column_slice(a.state()),
    );
    assert!(xa[2] > 0.15, "the analytic arm turned {} rad", xa[2]);
    for i in [0, 2] {
        assert!(
            (xr[i] - xa[i]).abs() < 5e-4,
            "rapier {xr:?} vs analytic {xa:?}"
        );
    }
}
