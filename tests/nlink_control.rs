//! The N-stage controllers: the vector barrier ISMC against the paper's single-stage law and
//! against a hand-derived two-link model, and every N-stage law closing the loop on the
//! nominal 2-stage arm.

use flexarm::control::{
    eval_single, init_single, BarrierIsmc, BarrierIsmcGains, Controller, Eval, SmdStart, VectorIsmc,
};
use flexarm::dynamics::{ChainModel, ControlModel};
use flexarm::model::generate::Preset;
use flexarm::model::{ArmDescription, ArmParams};
use flexarm::plant::State;
use flexarm::reference::RefSample;

mod common;
use common::Rng;

fn reduced(preset: Preset) -> (ArmDescription, std::sync::Arc<ControlModel>) {
    let desc = preset.description().unwrap();
    let m = ControlModel::new(&ChainModel::new(&desc).unwrap());
    (desc, m)
}

fn random_ref(rng: &mut Rng) -> RefSample {
    RefSample {
        xd: rng.sym(0.6),
        xd_dot: rng.sym(0.5),
        xd_ddot: rng.sym(2.0),
        xd_dddot: rng.sym(5.0),
        xd_ddddot: rng.sym(10.0),
    }
}

/// For N = 1 the vector law is the paper's law: on 1000 seeded random states, references and
/// internal states (|s| ≤ 0.9 ε so that the barrier's gain 1/(ε − |s|) amplifies round-off at
/// most tenfold), its input, surfaces and internal-state rates equal `BarrierIsmc`'s on the
/// paper's nominal model to 1e-9 relative. The two compute a1, b1, F1, F2 along different
/// paths (RNEA and ABA of the URDF's bodies against the lumped formulas), which differ by a
/// few ulp; the law multiplies them by gains up to 1e5 (ko γo) and the barrier up to 10×, so
/// agreement is round-off times ~1e6 at worst. A sign or a missing term gives O(1).
#[test]
fn vector_law_for_one_stage_equals_the_papers_law() {
    let (_, model) = reduced(Preset::Srv02);
    let g = BarrierIsmcGains::default();
    let paper = BarrierIsmc::new(g, ArmParams::paper().coefficients(), SmdStart::Zero);
    let vector = VectorIsmc::new(model, vec![g]);
    let mut rng = Rng::new(7);
    let mut ev = Eval::for_controller(&vector);
    for case in 0..1000 {
        let x = State::new(rng.sym(0.7), rng.sym(2.0), rng.sym(0.7), rng.sym(3.0));
        let r = random_ref(&mut rng);
        // z so that s1 = e2 + z1 and s2 = e4 + z2 fall within 0.9 ε.
        let e2 = x[1] - r.xd_dot;
        let vo = rng.sym(5.0);
        let e4 = (x[1] - x[3]) - vo;
        let z = [
            -e2 + rng.sym(0.9 * g.eps1),
            -e4 + rng.sym(0.9 * g.eps2),
            rng.sym(0.5),
            vo,
        ];
        let want = eval_single(&paper, 0.0, &x, &r, &z);
        vector.eval(0.0, x.as_slice(), std::slice::from_ref(&r), &z, &mut ev);
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
        let (w, got) = (&want.stages[0], &ev.stages[0]);
        assert!(close(got.u, w.u), "case {case}: u {} vs {}", got.u, w.u);
        for i in 0..2 {
            assert!(
                close(got.s[i], w.s[i]),
                "case {case}: s{} {} vs {}",
                i + 1,
                got.s[i],
                w.s[i]
            );
            assert_eq!(got.escaped[i], w.escaped[i], "case {case}: escape flags");
        }
        for i in 0..4 {
            assert!(
                close(ev.zdot[i], want.zdot[i]),
                "case {case}: ż[{i}] {} vs {}",
                ev.zdot[i],
                want.zdot[i]
            );
        }
    }
    // The same start: z1(0) = −e2(0), z2(0) = −e4(0), η = vo = 0.
    let x = State::new(0.1, 0.2, 0.05, -0.3);
    let r = random_ref(&mut rng);
    let mut z = vec![0.0; 4];
    vector.init(0.0, x.as_slice(), std::slice::from_ref(&r), &mut z);
    assert_eq!(z, init_single(&paper, 0.0, &x, &r));
}

/// The textbook planar two-link arm (M. W. Spong, S. Hutchinson, M. Vidyasagar, *Robot
/// Modeling and Control*, Wiley 2006, §7.4, with general COM offsets): body 1 (link 1 with hub
/// 2's mass at joint 2) and body 2 about parallel z axes, joint 2 at l1 in body 1's frame, COMs
/// c1, c2, masses m1, m2, inertias I1, I2 about the COMs; β(y2) = l1 · R(y2) c2:
/// M11 = I1 + m1|c1|² + I2 + m2(|l1|² + |c2|² + 2β), M12 = I2 + m2(|c2|² + β), M22 = I2 + m2|c2|²,
/// h1 = m2 β′ (2 ẏ1 ẏ2 + ẏ2²), h2 = −m2 β′ ẏ1², no gravity torque (axes along g). Hub 2 (its
/// COM on joint 2's axis) spins with link 2 when the springs are held, so it adds Jh2 (ÿ1 + ÿ2)
/// to the torque on joint 1 and nothing to joint 2's (it sits inboard of spring 2).
struct TwoLink {
    m1: f64,
    c1: [f64; 2],
    i1: f64,
    l1: [f64; 2],
    m2: f64,
    c2: [f64; 2],
    i2: f64,
    jh2: f64,
}

impl TwoLink {
    /// From the 2DSFL's description: every joint about +z with no rotation in its origin (the
    /// preset writes it so; asserted), hub 2 merged into link 1 at its joint origin.
    fn from(desc: &ArmDescription) -> TwoLink {
        let [s1, s2] = desc.stages.as_slice() else {
            panic!("two stages")
        };
        for j in [
            &s1.motor_joint,
            &s1.flex_joint,
            &s2.motor_joint,
            &s2.flex_joint,
        ] {
            assert!(
                (j.axis.normalize() - nalgebra::Vector3::z()).norm() < 1e-12,
                "{}: axis",
                j.name
            );
            assert!(
                (j.origin_rot.matrix() - nalgebra::Matrix3::identity()).norm() < 1e-12,
                "{}: rpy",
                j.name
            );
            if std::ptr::eq(j, &s1.flex_joint) || std::ptr::eq(j, &s2.flex_joint) {
                assert!(j.origin_xyz.xy().norm() < 1e-12, "{}: coaxial", j.name);
            }
        }
        let (l, h, o) = (&s1.link, &s2.hub, s2.motor_joint.origin_xyz);
        assert!(h.com.xy().norm() < 1e-12, "hub 2's COM on its axis");
        let hub_com = o + h.com;
        let m1 = l.mass + h.mass;
        let c1 = (l.com * l.mass + hub_com * h.mass) / m1;
        let d_l = l.com - c1;
        let d_h = hub_com - c1;
        let i1 =
            l.inertia[(2, 2)] + l.mass * d_l.xy().norm_squared() + h.mass * d_h.xy().norm_squared();
        let o2 = s2.flex_joint.origin_xyz;
        let c2 = s2.link.com + o2;
        TwoLink {
            m1,
            c1: [c1.x, c1.y],
            i1,
            l1: [o.x, o.y],
            m2: s2.link.mass,
            c2: [c2.x, c2.y],
            i2: s2.link.inertia[(2, 2)],
            jh2: h.inertia[(2, 2)],
        }
    }

    /// M(y) a + h(y, ẏ).
    fn inverse(&self, y: [f64; 2], yd: [f64; 2], a: [f64; 2]) -> [f64; 2] {
        let (s, c) = y[1].sin_cos();
        let rc2 = [
            c * self.c2[0] - s * self.c2[1],
            s * self.c2[0] + c * self.c2[1],
        ];
        let drc2 = [
            -s * self.c2[0] - c * self.c2[1],
            c * self.c2[0] - s * self.c2[1],
        ];
        let beta = self.l1[0] * rc2[0] + self.l1[1] * rc2[1];
        let dbeta = self.l1[0] * drc2[0] + self.l1[1] * drc2[1];
        let n2 = |v: [f64; 2]| v[0] * v[0] + v[1] * v[1];
        let m11 = self.i1
            + self.m1 * n2(self.c1)
            + self.i2
            + self.m2 * (n2(self.l1) + n2(self.c2) + 2.0 * beta);
        let m12 = self.i2 + self.m2 * (n2(self.c2) + beta);
        let m22 = self.i2 + self.m2 * n2(self.c2);
        let h1 = self.m2 * dbeta * (2.0 * yd[0] * yd[1] + yd[1] * yd[1]);
        let h2 = -self.m2 * dbeta * yd[0] * yd[0];
        [
            m11 * a[0] + m12 * a[1] + h1 + self.jh2 * (a[0] + a[1]),
            m12 * a[0] + m22 * a[1] + h2,
        ]
    }
}

/// For N = 2 (Quanser's 2-DOF serial flexible link, horizontal) the vector law's virtual
/// control is αd = α0 − K⁻¹[M(y)(uo + us) + h(y, ẏ)] with M and h of the rigid arm from
/// the textbook two-link formulas above, not from the chain algorithms: 200 seeded random states
/// agree to 1e-10 relative (both are exact; the difference is round-off in sums of terms of
/// order 0.1–10 N m).
#[test]
fn vector_virtual_control_is_the_dense_two_link_model() {
    let (desc, model) = reduced(Preset::Quanser2dsfl);
    let arm = TwoLink::from(&desc);
    let g = BarrierIsmcGains::default();
    let law = VectorIsmc::new(model.clone(), vec![g; 2]);
    let mut rng = Rng::new(11);
    for case in 0..200 {
        let x: Vec<f64> = (0..8)
            .map(|i| rng.sym(if i % 2 == 0 { 1.5 } else { 3.0 }))
            .collect();
        let r = [random_ref(&mut rng), random_ref(&mut rng)];
        // z1 so that s1 = e2 + z1 stays inside its band (the barrier's formula holds there).
        let mut z: Vec<f64> = (0..8).map(|_| rng.sym(0.5)).collect();
        for j in 0..2 {
            z[4 * j] = -(x[4 * j + 1] - r[j].xd_dot) + rng.sym(0.9 * g.eps1);
        }
        let got = law.virtual_control(&x, &r, &z);
        // uo + us per joint, by the paper's formulas.
        let mut v = [0.0; 2];
        for j in 0..2 {
            let e1 = x[4 * j] - r[j].xd;
            let e2 = x[4 * j + 1] - r[j].xd_dot;
            let s1 = e2 + z[4 * j];
            let us = -g.lambda1 * s1 / (g.eps1 - s1.abs());
            v[j] = r[j].xd_ddot - g.c1 * e1 - g.c2 * e2 + us;
        }
        let tau = arm.inverse([x[0], x[4]], [x[1], x[5]], v);
        for j in 0..2 {
            let st = model.stage(j);
            let want = st.rest_angle - tau[j] / st.stiffness;
            assert!(
                (got[j] - want).abs() <= 1e-10 * (1.0 + want.abs()),
                "case {case}, joint {}: αd {} vs {want}",
                j + 1,
                got[j]
            );
        }
    }
}

/// The vector law's internal states are stable at the period in use: the limit it states is
/// RK4's real-axis limit 2.785 over the SMD's fastest rate ko·γo = 1e5 s⁻¹ (paper gains), the
/// same as the single-stage law's, so the paper's 1e-5 s period is inside it.
#[test]
fn vector_law_states_its_stability_limit() {
    let (_, model) = reduced(Preset::Quanser2dsfl);
    let law = VectorIsmc::new(model, vec![BarrierIsmcGains::default(); 2]);
    let h = law.max_stable_step().unwrap();
    assert!((h - 2.785e-5).abs() < 1e-8, "{h}");
}

/// The hybrid-dynamics pass inverts the chain exactly: on the 2DSFL (current drive,
/// horizontal) and the 4-stage vertical chain (voltage drive, gravity), for 100 seeded random
/// states and demanded deflection accelerations w each, the inputs it returns make the analytic
/// chain plant's own derivative (the articulated-body algorithm, an independent code path)
/// give α̈ = w to 1e-9 relative (round-off of two O(N) recursions on terms up to ~1e3 rad/s²).
#[test]
fn hybrid_inputs_give_the_demanded_deflection_accelerations() {
    use flexarm::model::generate::Plane;
    use flexarm::model::Disturbance;
    use flexarm::plant::AnalyticChainPlant;
    for preset in [
        Preset::Quanser2dsfl,
        Preset::Chain {
            stages: 4,
            plane: Plane::Vertical,
        },
    ] {
        let desc = preset.description().unwrap();
        let n = desc.stages.len();
        let full = std::sync::Arc::new(ChainModel::new(&desc).unwrap());
        let model = ControlModel::new(&full);
        let mut plant = AnalyticChainPlant::new(full, vec![Disturbance::NONE; n], 1).unwrap();
        let mut rng = Rng::new(3);
        let mut dx = vec![0.0; 4 * n];
        for case in 0..100 {
            let x: Vec<f64> = (0..4 * n)
                .map(|i| rng.sym(if i % 2 == 0 { 1.0 } else { 2.0 }))
                .collect();
            let w: Vec<f64> = (0..n).map(|_| rng.sym(50.0)).collect();
            let u = model.inputs_for_deflection_accelerations(&x, &w);
            plant.derivative(0.0, &x, &u, &mut dx);
            for j in 0..n {
                let got = dx[4 * j + 1] - dx[4 * j + 3];
                assert!(
                    (got - w[j]).abs() <= 1e-9 * (1.0 + w[j].abs()),
                    "{preset:?} case {case} joint {}: α̈ {got} vs demanded {}",
                    j + 1,
                    w[j]
                );
            }
        }
    }
}

/// The eigenvalues of the vector law's closed loop with the analytic chain, linearised at rest
/// (plant and controller states, continuous time; central differences with h = 1e-7, exact to
/// ~1e-6 s⁻¹ on this smooth vector field: the barrier's slope at s = 0 is −λ/ε).
fn closed_loop_eigenvalues(preset: Preset, lambda2: f64) -> Vec<(f64, f64)> {
    use flexarm::model::Disturbance;
    use flexarm::plant::AnalyticChainPlant;
    let desc = preset.description().unwrap();
    let n = desc.stages.len();
    let full = std::sync::Arc::new(ChainModel::new(&desc).unwrap());
    let g = BarrierIsmcGains {
        lambda2,
        ..Default::default()
    };
    let law = VectorIsmc::new(ControlModel::new(&full), vec![g; n]);
    let mut plant = AnalyticChainPlant::new(full, vec![Disturbance::NONE; n], 1).unwrap();
    let r = vec![RefSample::default(); n];
    let m = 8 * n;
    let mut ev = Eval::for_controller(&law);
    let mut f = |w: &[f64]| -> Vec<f64> {
        let (x, z) = w.split_at(4 * n);
        law.eval(0.0, x, &r, z, &mut ev);
        let u: Vec<f64> = ev.stages.iter().map(|s| s.u).collect();
        let mut dx = vec![0.0; 4 * n];
        plant.derivative(0.0, x, &u, &mut dx);
        dx.extend_from_slice(&ev.zdot[..4 * n]);
        dx
    };
    let h = 1e-7;
    let mut jac = nalgebra::DMatrix::<f64>::zeros(m, m);
    for k in 0..m {
        let (mut wp, mut wm) = (vec![0.0; m], vec![0.0; m]);
        wp[k] = h;
        wm[k] = -h;
        let (fp, fm) = (f(&wp), f(&wm));
        for i in 0..m {
            jac[(i, k)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    let mut e: Vec<(f64, f64)> = jac
        .complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect();
    e.sort_by(|a, b| b.0.total_cmp(&a.0));
    e
}

/// Pins the finding of `docs/CONTROLLER.md` §8: with the paper's λ2 = 0.01 the closed loop is
/// linearly unstable at rest, already on the SRV02 (least stable pair +1.01 ± 29.4i s⁻¹, to
/// 1 %: the barrier's nonlinearity, not the linear loop, holds s2), and on the chains; with
/// λ2 = 1 it is stable on the SRV02, the 2DSFL and the chains (every real part below −2.5 s⁻¹;
/// the least stable pair is −3.17 ± 0.40i on the SRV02 and the 2DSFL, −2.76 ± 0.59i on the
/// vertical 4-stage chain).
#[test]
fn papers_motor_loop_gain_leaves_the_loop_unstable_at_rest() {
    use flexarm::model::generate::Plane;
    let e = closed_loop_eigenvalues(Preset::Srv02, 0.01);
    assert!(
        (e[0].0 - 1.01).abs() < 0.0101 && (e[0].1.abs() - 29.4).abs() < 0.3,
        "SRV02, λ2 = 0.01: {:?}",
        &e[..2]
    );
    for n in [2, 4] {
        let e = closed_loop_eigenvalues(
            Preset::Chain {
                stages: n,
                plane: Plane::Horizontal,
            },
            0.01,
        );
        assert!(e[0].0 > 0.9, "chain of {n}, λ2 = 0.01: {:?}", &e[..2]);
    }
    for preset in [
        Preset::Srv02,
        Preset::Quanser2dsfl,
        Preset::Chain {
            stages: 2,
            plane: Plane::Horizontal,
        },
        Preset::Chain {
            stages: 4,
            plane: Plane::Vertical,
        },
    ] {
        let e = closed_loop_eigenvalues(preset, 1.0);
        assert!(e[0].0 < -2.5, "{preset:?}, λ2 = 1: {:?}", &e[..2]);
    }
}

fn nlink(name: &str) -> flexarm::scenario::Scenario {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(format!("scenarios/nlink/{name}.toml"));
    flexarm::scenario::Scenario::from_file(&p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// For N = 1 the vector law reproduces the paper's results: on `paper_sine` and `paper_square`
/// (continuous coupling, RK4 at 1e-5 s as shipped) over their first 6 s the vector law and
/// `BarrierIsmc` give the same headline metrics to 1e-6 relative and no escape. 6 s, not the
/// files' 20 s (each vector-law run of 20 s costs ~6 s of CPU, the most of any test): the window
/// holds every kind of motion of the 20 s runs, the start-up transient of the differentiator, the
/// sine's fastest stretch and its first turn (0.1 Hz: turns at 2.5 s) and the square's first
/// switch at 5 s with its transient (as in `tests/stiff.rs`, whose 6 s window is chosen the same
/// way); later seconds repeat them. The two laws differ by round-off at every evaluation
/// (`vector_law_for_one_stage_equals_the_papers_law`: 1e-9 relative at worst); the loop is
/// linearly unstable at rest (held by the barrier, `papers_motor_loop_gain_leaves_the_loop_unstable_at_rest`),
/// so round-off grows, but the barrier keeps it from growing at the linear rate: the 20 s runs
/// agree to the same 1e-6, and over 6 s the largest difference is 1.0e-12 relative (measured,
/// `max_abs_e1_deg` on the square). A wrong term gives O(1) differences within the first second.
#[test]
fn vector_law_reproduces_the_papers_results_for_one_stage() {
    for name in ["paper_sine", "paper_square"] {
        let p =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenarios/{name}.toml"));
        let paper = flexarm::scenario::Scenario::from_file(&p)
            .unwrap()
            .modified(|s| s.timing.duration_s = 6.0)
            .unwrap();
        let vector = paper
            .modified(|s| {
                s.controller = flexarm::scenario::ControllerSpec::VectorIsmc(Default::default())
            })
            .unwrap();
        let (a, b) = (
            paper.run(&mut |_| {}).unwrap(),
            vector.run(&mut |_| {}).unwrap(),
        );
        assert!(a.stopped.is_none() && b.stopped.is_none());
        let (ma, mb) = (&a.metrics, &b.metrics);
        assert_eq!(
            (ma.barrier_escapes, mb.barrier_escapes),
            (0, 0),
            "{name}: escapes"
        );
        for (what, x, y) in [
            ("max_abs_e1_deg", ma.max_abs_e1_deg, mb.max_abs_e1_deg),
            ("rms_e1_deg", ma.rms_e1_deg, mb.rms_e1_deg),
            (
                "max_abs_alpha_deg",
                ma.max_abs_alpha_deg,
                mb.max_abs_alpha_deg,
            ),
            ("max_abs_vm", ma.max_abs_vm, mb.max_abs_vm),
            (
                "max_abs_s2_ratio",
                ma.max_abs_s2_ratio.unwrap(),
                mb.max_abs_s2_ratio.unwrap(),
            ),
        ] {
            assert!(
                ((x - y) / x).abs() < 1e-6,
                "{name}: {what} {x} (paper's law) vs {y} (vector law)"
            );
        }
    }
}

/// Every N-stage law closes the loop on the nominal 2-stage arm (the 2DSFL, `track_sine_2dsfl`,
/// 4 s) and tracks with a bounded error. The bounds, each well above what the law measures and
/// well below what an unstable or non-tracking loop gives (the reference's 20° amplitude):
/// - the vector law (λ2 = 1, as shipped): no escape, max |e1| after 0.5 s < 0.05° (half the
///   paper's 0.1° claim for the SRV02);
/// - the decentralized law with the paper's gains: finite and within 1°, escapes allowed (its
///   couplings drive s2 through the band: what `docs/NLINK.md` reports);
/// - motor PD with gravity compensation: within 5° (a PD lags a moving reference);
/// - Quanser's decoupled LQRs: within 3°.
///
/// The two sliding-mode laws run at the file's 1e-5 s, which their differentiators need
/// (RK4's limit 2.785e-5 s); motor PD and the LQRs have no fast internal states and run at
/// 1e-4 s, still 20 times the 2DSFL rig's 500 Hz sampling (`openloop_2dsfl`), for a tenth of
/// the cost: their max |e1| moves by less than 0.1 % from 1e-5 s (measured 2.648° → 2.650° and
/// 1.4147° → 1.4150°), against bounds 2× above and an unstable loop's ≥ 20°.
#[test]
fn every_n_stage_law_stabilises_the_2dsfl_and_tracks() {
    use flexarm::scenario::ControllerSpec as C;
    let base = nlink("track_sine_2dsfl")
        .modified(|s| s.timing.duration_s = 4.0)
        .unwrap();
    // (law, controller (None: the file's), bound on max |e1| (°), no escape, period (s)).
    let cases: Vec<(&str, Option<C>, f64, bool, f64)> = vec![
        ("vector_ismc", None, 0.05, true, 1e-5),
        (
            "decentralized_ismc",
            Some(C::DecentralizedIsmc(Default::default())),
            1.0,
            false,
            1e-5,
        ),
        (
            "motor_pd",
            Some(C::MotorPd(Default::default())),
            5.0,
            true,
            1e-4,
        ),
        (
            "decoupled_lqr",
            Some(C::DecoupledLqr(Default::default())),
            3.0,
            true,
            1e-4,
        ),
    ];
    // The four closed loops are independent (4e5 steps of the 2-stage chain each, nearly all of
    // this file's cost): each on its own thread, checked in order afterwards.
    let outs: Vec<_> = std::thread::scope(|sc| {
        let handles: Vec<_> = cases
            .iter()
            .map(|(_, spec, _, _, period)| {
                let base = &base;
                sc.spawn(move || {
                    base.modified(|s| {
                        if let Some(c) = spec {
                            s.controller = c.clone();
                        }
                        s.timing.period_s = *period;
                    })
                    .unwrap()
                    .run(&mut |_| {})
                    .unwrap()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for ((name, _, bound, no_escape, _), out) in cases.into_iter().zip(outs) {
        assert!(out.stopped.is_none(), "{name}: {:?}", out.stopped);
        let e = out
            .metrics
            .max_abs_e1_deg_after
            .unwrap_or(out.metrics.max_abs_e1_deg);
        assert!(
            e.is_finite() && e < bound,
            "{name}: max |e1| after the transient {e}° ≥ {bound}°"
        );
        if no_escape {
            assert_eq!(out.metrics.barrier_escapes, 0, "{name}: escapes");
        }
    }
}

/// Motor PD's gravity compensation holds the arm where the reference puts it: on the 4-stage
/// vertical chain at 50 seeded random poses yd (within ±20° per joint) with the motors at the
/// law's own θd = yd − α0 + K⁻¹g(yd) and at rest, the law's inputs make the analytic chain
/// plant's derivative zero (every acceleration below 1e-9 rad/s²: round-off of the RNEA the law
/// uses against the plant's ABA, on gravity torques up to ~1 N m). A wrong sign or a missing
/// stage in g(yd), or a θd off the static deflection, leaves accelerations of order 1–100 rad/s².
#[test]
fn motor_pd_gravity_compensation_holds_a_static_pose() {
    use flexarm::control::MotorPd;
    use flexarm::model::generate::Plane;
    use flexarm::model::Disturbance;
    use flexarm::plant::AnalyticChainPlant;
    let desc = Preset::Chain {
        stages: 4,
        plane: Plane::Vertical,
    }
    .description()
    .unwrap();
    let full = std::sync::Arc::new(ChainModel::new(&desc).unwrap());
    let model = ControlModel::new(&full);
    let law = MotorPd::tuned(model.clone(), &[0.0; 4]);
    let mut plant = AnalyticChainPlant::new(full, vec![Disturbance::NONE; 4], 1).unwrap();
    let mut rng = Rng::new(5);
    let mut ev = Eval::for_controller(&law);
    let mut dx = vec![0.0; 16];
    for case in 0..50 {
        let yd: Vec<f64> = (0..4).map(|_| rng.sym(20f64.to_radians())).collect();
        let g = model.gravity_torques(&yd);
        let mut x = vec![0.0; 16];
        let r: Vec<RefSample> = yd
            .iter()
            .map(|&y| RefSample {
                xd: y,
                ..Default::default()
            })
            .collect();
        for j in 0..4 {
            let s = model.stage(j);
            x[4 * j] = yd[j];
            x[4 * j + 2] = yd[j] - s.rest_angle + g[j] / s.stiffness;
        }
        law.eval(0.0, &x, &r, &[], &mut ev);
        let u: Vec<f64> = ev.stages.iter().map(|s| s.u).collect();
        plant.derivative(0.0, &x, &u, &mut dx);
        let worst = dx
            .iter()
            .skip(1)
            .step_by(2)
            .fold(0.0f64, |m, a| m.max(a.abs()));
        assert!(worst < 1e-9, "case {case}: accelerations {dx:?}");
    }
}
