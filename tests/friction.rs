//! Coulomb friction on the motor joints (`[plant.friction]`, −Fc tanh(θ̇/ωs)), checked against
//! known answers: the steady speed under a held voltage solves the motor's torque balance, the
//! 4-state and the articulated-body plants agree to round-off, the rapier plant converges to
//! the analytic one, and bad input is refused with the field.

use std::path::Path;

use flexarm::model::ArmDescription;
use flexarm::scenario::{FrictionSpec, PlantKind, Scenario};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn friction(fc: f64, ws: f64) -> FrictionSpec {
    FrictionSpec {
        coulomb_nm: Some(fc),
        velocity_scale_rad_s: ws,
        extra_viscous_nms: 0.0,
        stages: Vec::new(),
    }
}

/// The SRV02 open loop at a constant `volts`, from TOML text.
fn constant_voltage(
    plant: &str,
    fric: &str,
    volts: f64,
    t: f64,
    period: f64,
) -> Result<Scenario, String> {
    let text = format!(
        "name = \"friction\"\n[plant]\nkind = \"{plant}\"\n{fric}\n\
         [controller]\nkind = \"open_loop\"\n[controller.profile]\nkind = \"constant\"\nvalue = {volts}\n\
         [timing]\ncoupling = \"sampled\"\nperiod_s = {period}\nduration_s = {t}\n\
         [output]\nrecord_every_s = {period}\n"
    );
    Scenario::from_str(&text, "friction.toml", root(), "friction").map_err(|e| e.to_string())
}

/// The steady motor rate w under a held voltage V solves the torque balance
/// τm(V, w) − Beq w − Fc tanh(w/ωs) = 0 (the spring is relaxed at constant speed), with
/// τm = ηm ηg Kt Kg (V − Kg Km w)/Rm (paper Eq. 3). Solved here by bisection (the left side is
/// strictly decreasing in w), independently of the plants. Two voltages: 0.3 V, whose stall
/// torque 0.038 N m is below Fc = 0.05 N m (the shaft creeps at w ≈ ωs atanh(τ/Fc)), and 2 V
/// (it runs at 80 % of the frictionless speed). The plants' mean rate over [3, 4] s,
/// (θ(4) − θ(3))/1 s, must match within 0.5 %: the start-up transient (time constant
/// (Jeq + Jarm)/(Beq + back-EMF) ≈ 0.06 s) is gone by then and what is left of the flexible mode's
/// ring moves θ by far less than 0.5 % of a second's travel (measured on both plants: 3e-4 in
/// the creep case, whose friction slope leaves the link's ring nearly undamped, 2e-12 at 2 V).
#[test]
fn coulomb_friction_sets_the_steady_speed_on_both_plants() {
    let (fc, ws) = (0.05, 0.01);
    let arm = ArmDescription::srv02();
    let s = &arm.stages[0];
    for volts in [0.3, 2.0] {
        let balance = |w: f64| s.motor.torque(volts, w) - s.beq * w - fc * (w / ws).tanh();
        let (mut lo, mut hi) = (0.0, 100.0);
        assert!(balance(lo) > 0.0 && balance(hi) < 0.0);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if balance(mid) > 0.0 {
                lo = mid
            } else {
                hi = mid
            }
        }
        let want = 0.5 * (lo + hi);
        for plant in ["analytic", "rapier"] {
            let fric =
                format!("[plant.friction]\ncoulomb_nm = {fc}\nvelocity_scale_rad_s = {ws}\n");
            let sc = constant_voltage(plant, &fric, volts, 4.0, 1e-4).unwrap();
            let out = sc.run(&mut |_| {}).unwrap();
            let (t, th) = (&out.trajectory.t, &out.trajectory.stages[0].theta);
            let at = |time: f64| th[t.iter().position(|&x| x >= time - 1e-9).unwrap()];
            let got = (at(4.0) - at(3.0)) / 1.0;
            assert!(
                (got / want - 1.0).abs() < 5e-3,
                "{plant} at {volts} V: mean rate {got} rad/s, the torque balance gives {want} rad/s"
            );
        }
        if volts < 1.0 {
            // The creep regime really is one: far below the frictionless speed.
            let free = s.motor.torque(volts, 0.0) / (s.beq + s.motor.back_emf_damping());
            assert!(want < 0.1 * free, "creep {want} vs free {free}");
        }
    }
}

/// The same friction through two independent implementations: the 4-state plant's
/// −(Fc/Jeq) tanh(x4/ωs) and the articulated-body chain's generalized force −Fc tanh(θ̇/ωs)
/// on the motor DoF, on the SRV02 (for which the chain is the 4-state model exactly), driven by
/// the same held voltage Vm = 1 + 3 sin(2π·0.5 t) V (through zero speed, where tanh is
/// steepest) at the same RK4 step. They agree to the round-off accumulated over 5e4 steps
/// (1e-10 rad; measured 3e-14), and friction moves θ(5 s) by far more (> 1e-2 rad).
#[test]
fn four_state_and_chain_plants_agree_on_coulomb_friction() {
    let base = Scenario::from_file(&root().join("scenarios/openloop_sine.toml")).unwrap();
    let with = |f: Option<FrictionSpec>| {
        base.modified(|sp| {
            sp.plant.kind = PlantKind::Analytic;
            sp.plant.friction = f;
            sp.timing.period_s = 1e-4;
        })
        .unwrap()
    };
    let sc = with(Some(friction(0.05, 0.01)));
    let model = std::sync::Arc::new(flexarm::dynamics::ChainModel::new(&sc.true_arm).unwrap());
    let mut four = sc.analytic_plant();
    let mut chain =
        flexarm::plant::AnalyticChainPlant::new(model, sc.disturbances.clone(), 1).unwrap();
    let a = drive(&mut four, &sc.sim.x0, 1e-4, 5.0);
    let b = drive(&mut chain, &sc.sim.x0, 1e-4, 5.0);
    let err = a
        .iter()
        .zip(&b)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max);
    assert!(err < 1e-10, "4-state vs chain at 5 s: {err:e} (x = {a:?})");
    let free = drive(&mut with(None).analytic_plant(), &sc.sim.x0, 1e-4, 5.0);
    assert!(
        (free[2] - a[2]).abs() > 1e-2,
        "friction moved θ(5 s) by only {} rad",
        (free[2] - a[2]).abs()
    );
}

/// Drives `plant` from `x0` with Vm = 1 + 3 sin(2π·0.5 t) V held over each step h up to `t`.
fn drive(plant: &mut dyn flexarm::plant::Plant, x0: &[f64], h: f64, t: f64) -> Vec<f64> {
    plant.reset(x0).unwrap();
    let n = (t / h).round() as u64;
    for k in 0..n {
        let tk = k as f64 * h;
        let vm = 1.0 + 3.0 * (2.0 * std::f64::consts::PI * 0.5 * tk).sin();
        plant.advance(tk, h, &[vm]).unwrap();
    }
    plant.state().to_vec()
}

/// The rapier plant converges to the analytic one with friction on, on the SRV02 (the sine
/// voltage through zero speed, where tanh is steepest) and on the 2-stage 2DSFL (current
/// drives, friction on both motor joints): halving the step halves rapier's difference
/// (first order, as without friction: ratio in 1.6…2.6; measured 2.008 and 2.000), and at
/// 1e-5 s the difference is below 2e-3° (measured 5.0e-4° on the SRV02, 4.7e-5° on the 2DSFL
/// over 2 s): both plants integrate the same friction. Both plants hold the input over the same
/// period h, and the analytic plant takes one RK4 step per period (`substeps = 1`; the 2DSFL's
/// file ships 20 for its 2 ms period, which here made the reference twenty times dearer than
/// rapier): at h ≤ 2e-5 s the analytic trajectory is converged far below rapier's first-order
/// difference (measured: 20 substeps instead of 1 move it by < 1e-9°, against rapier's
/// ≥ 4.7e-5°), so the difference measured is rapier's own.
#[test]
fn rapier_converges_to_the_analytic_plant_with_coulomb_friction() {
    for (file, fc) in [
        ("scenarios/openloop_sine.toml", 0.05),
        ("scenarios/nlink/openloop_2dsfl.toml", 0.02),
    ] {
        let base = Scenario::from_file(&root().join(file)).unwrap();
        let diff = |h: f64| {
            let run = |kind| {
                base.modified(|sp| {
                    sp.plant.kind = kind;
                    sp.plant.friction = Some(friction(fc, 0.01));
                    sp.timing.period_s = h;
                    sp.timing.substeps = 1;
                    sp.timing.duration_s = 2.0;
                    sp.output.record_every_s = 1e-3;
                })
                .unwrap()
                .run(&mut |_| {})
                .unwrap()
            };
            let (a, r) = (run(PlantKind::Analytic), run(PlantKind::Rapier));
            let mut m: f64 = 0.0;
            for (sa, sr) in a.trajectory.stages.iter().zip(&r.trajectory.stages) {
                for (p, q) in sa.theta.iter().zip(&sr.theta).chain(sa.y.iter().zip(&sr.y)) {
                    m = m.max((p - q).abs());
                }
            }
            m.to_degrees()
        };
        // The two steps' runs are independent: each pair on its own thread.
        let (d1, d2) = std::thread::scope(|sc| {
            let coarse = sc.spawn(|| diff(2e-5));
            let fine = sc.spawn(|| diff(1e-5));
            (coarse.join().unwrap(), fine.join().unwrap())
        });
        let ratio = d1 / d2;
        assert!(
            (1.6..2.6).contains(&ratio) && d2 < 2e-3,
            "{file}: max |Δ| {d1:e}° at 2e-5 s, {d2:e}° at 1e-5 s (ratio {ratio})"
        );
    }
}

/// Bad friction input names its field: a negative Fc, an ωs the step cannot resolve, a stage
/// the arm does not have, and Coulomb friction on a flexible joint in a URDF.
#[test]
fn bad_friction_is_refused_with_the_field() {
    let cases = [
        (
            "[plant.friction]\ncoulomb_nm = -1\n",
            "plant.friction.coulomb_nm",
        ),
        (
            "[plant.friction]\ncoulomb_nm = 0.05\nvelocity_scale_rad_s = 1e-6\n",
            "plant.friction.velocity_scale_rad_s",
        ),
        (
            "[plant.friction]\ncoulomb_nm = 0.05\nstages = [2]\n",
            "plant.friction.stages",
        ),
    ];
    for (fric, field) in cases {
        let e = constant_voltage("analytic", fric, 1.0, 0.1, 1e-4)
            .err()
            .expect(field);
        assert!(e.contains(field), "{e}");
    }
    // rapier's step is its physics step (one per period by default), not period_s /
    // substeps: at a 1 ms period it steps at 1 ms (h λ = 2.8 > 2, refused); with
    // physics_step_s = 1e-5 at 10 µs (h λ = 0.028, accepted).
    let fric = "[plant.friction]\ncoulomb_nm = 0.05\n";
    let coarse = constant_voltage("rapier", fric, 1.0, 0.1, 1e-3);
    let e = coarse.err().expect("a 1 ms rapier step is refused");
    assert!(e.contains("rapier's physics step"), "{e}");
    let fine = format!("{fric}[plant.rapier]\nphysics_step_s = 1e-5\n");
    assert!(constant_voltage("rapier", &fine, 1.0, 0.1, 1e-3).is_ok());
    let urdf = std::fs::read_to_string(root().join("urdf/srv02_rotflex.urdf")).unwrap();
    let flex = urdf
        .find("<joint name=\"flex\"")
        .expect("the SRV02 URDF has a flex joint");
    let at = flex + urdf[flex..].find("friction=\"0\"").unwrap();
    let mut bad = urdf.clone();
    bad.replace_range(at..at + "friction=\"0\"".len(), "friction=\"0.1\"");
    let dir = std::env::temp_dir().join(format!("flexarm-friction-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("flex_friction.urdf");
    std::fs::write(&path, bad).unwrap();
    let e = ArmDescription::from_file(&path).unwrap_err().to_string();
    assert!(
        e.contains("friction") && e.contains("motor joints only"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
