//! The N-stage chain's rigid-body algorithms (`flexarm::dynamics`) and its RK4 plant
//! (`flexarm::plant::AnalyticChainPlant`) against independent references: a dense solve of
//! the CRBA mass matrix, the gradient of the potential energy, energy conservation at RK4's
//! order, the paper's 4-state model, a hand-computed static deflection and planar kinematics.

use std::f64::consts::PI;
use std::sync::Arc;

use nalgebra::{DVector, Matrix3, Rotation3, Vector3};

use flexarm::dynamics::{
    aba, crba, forward_kinematics, generalized_forces, kinetic_energy, potential_energy, rnea,
    state_derivative, state_to_qv, tip_position, ChainData, ChainModel,
};
use flexarm::model::arm::STANDARD_GRAVITY;
use flexarm::model::{
    ArmDescription, BodyDesc, Disturbance, Drive, JointDesc, MotorDesc, StageDesc,
};
use flexarm::plant::{AnalyticChainPlant, AnalyticPlant, Plant, State};
use flexarm::Error;

// ---------------------------------------------------------------------------------------------
// Test chains, built in code.

/// A seeded generator, so every random case is reproducible from its seed: the crate's
/// SplitMix64 (`flexarm::numerics::rng`), seeded with its state.
struct Rng(flexarm::numerics::rng::SplitMix64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(flexarm::numerics::rng::SplitMix64::from_state(seed))
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.0.uniform()
    }
    fn vec3(&mut self, r: f64) -> Vector3<f64> {
        Vector3::new(
            self.uniform(-r, r),
            self.uniform(-r, r),
            self.uniform(-r, r),
        )
    }
    fn unit(&mut self) -> Vector3<f64> {
        loop {
            let v = self.vec3(1.0);
            let n = v.norm();
            if n > 0.1 && n <= 1.0 {
                return v / n;
            }
        }
    }
    fn rotation(&mut self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(
            self.uniform(-PI, PI),
            self.uniform(-PI, PI),
            self.uniform(-PI, PI),
        )
    }
    /// A single stage's [y, ẏ, θ, θ̇]: angles within ±2 rad, rates within ±5 rad/s.
    fn stage_state(&mut self) -> [f64; 4] {
        let mut x = [0.0; 4];
        for (i, v) in x.iter_mut().enumerate() {
            *v = if i % 2 == 0 {
                self.uniform(-2.0, 2.0)
            } else {
                self.uniform(-5.0, 5.0)
            };
        }
        x
    }
    fn vec(&mut self, n: usize, r: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(-r, r)).collect()
    }
}

/// The plane a uniform chain moves in: `Horizontal` = every axis +z with gravity along it (the
/// SRV02's case: gravity does no work); `Vertical` = every axis +y, gravity −z.
#[derive(Clone, Copy, Debug)]
enum Plane {
    Horizontal,
    Vertical,
}

/// One stage of a uniform chain: a rod-like link of length L along its frame's +x (COM at
/// L/2), a hub with its COM on the axis and a spherical inertia, the SRV02's motor constants.
#[derive(Clone, Debug)]
struct Spec {
    link_len: f64,
    link_mass: f64,
    hub_mass: f64,
    hub_inertia: f64,
    stiffness: f64,
    flex_damping: f64,
    beq: f64,
    drive: Drive,
    rotor_inertia: f64,
}

impl Spec {
    fn base() -> Self {
        Spec {
            link_len: 0.3,
            link_mass: 0.1,
            hub_mass: 0.2,
            hub_inertia: 2e-3,
            stiffness: 3.0,
            flex_damping: 0.0,
            beq: 0.0,
            drive: Drive::Current,
            rotor_inertia: 0.0,
        }
    }
    /// Link j's inertia about its COM (body frame): a slender rod, m L²/12 across it.
    fn link_inertia(&self) -> Matrix3<f64> {
        let across = self.link_mass * self.link_len * self.link_len / 12.0;
        Matrix3::from_diagonal(&Vector3::new(1e-6, across, across))
    }
    fn motor(&self) -> MotorDesc {
        MotorDesc {
            kt: 0.00767,
            km: 0.0077,
            rm: 2.6,
            eta_m: 0.69,
            eta_g: 0.9,
            kg: 70.0,
            rotor_inertia: self.rotor_inertia,
            drive: self.drive,
            input_limit: 10.0,
        }
    }
}

fn joint(
    name: &str,
    parent: &str,
    child: &str,
    xyz: Vector3<f64>,
    axis: Vector3<f64>,
) -> JointDesc {
    JointDesc {
        name: name.into(),
        parent: parent.into(),
        child: child.into(),
        origin_xyz: xyz,
        origin_rot: Rotation3::identity(),
        axis,
        limits: None,
    }
}

/// N identical stages in series: motor joint j at the end of link j − 1 ((L, 0, 0) in its
/// frame; (0, 0, 0.1) above the base for j = 0), the flex joint 0.02 m further along the axis.
fn uniform_chain(n: usize, plane: Plane, spec: &Spec) -> ArmDescription {
    let axis = match plane {
        Plane::Horizontal => Vector3::z(),
        Plane::Vertical => Vector3::y(),
    };
    let mut stages = vec![];
    for j in 0..n {
        let parent = if j == 0 {
            "base".to_string()
        } else {
            format!("link{}", j - 1)
        };
        let (hub, link) = (format!("hub{j}"), format!("link{j}"));
        let origin = if j == 0 {
            Vector3::new(0.0, 0.0, 0.1)
        } else {
            Vector3::x() * spec.link_len
        };
        stages.push(StageDesc {
            motor_joint: joint(&format!("motor{j}"), &parent, &hub, origin, axis),
            flex_joint: joint(&format!("flex{j}"), &hub, &link, axis * 0.02, axis),
            hub: BodyDesc {
                name: hub.clone(),
                mass: spec.hub_mass,
                com: Vector3::zeros(),
                inertia: Matrix3::from_diagonal_element(spec.hub_inertia),
                collision: Vec::new(),
            },
            link: BodyDesc {
                name: link.clone(),
                mass: spec.link_mass,
                com: Vector3::x() * (spec.link_len / 2.0),
                inertia: spec.link_inertia(),
                collision: Vec::new(),
            },
            motor: spec.motor(),
            beq: spec.beq,
            coulomb: flexarm::model::CoulombFriction::NONE,
            flex_damping: spec.flex_damping,
            stiffness: spec.stiffness,
            rest_angle: 0.0,
        });
    }
    ArmDescription {
        source: "<test chain>".into(),
        robot_name: "chain".into(),
        base: "base".into(),
        gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        stages,
        tip: None,
        warnings: Vec::new(),
    }
}

/// A chain of N stages with random geometry: every motor joint at a random origin and
/// rotation with a random axis; each flex joint with a random frame rotation whose axis is
/// the motor axis (so the stage is coaxial, as the model requires) at a random offset along
/// it; random masses, COMs and positive-definite inertias; random gear ratios and rotor
/// inertias (armatures up to ~0.1 kg m²) and force parameters.
fn random_chain(n: usize, rng: &mut Rng) -> ArmDescription {
    let body = |rng: &mut Rng, name: &str| {
        let a = Matrix3::from_fn(|_, _| rng.uniform(-0.1, 0.1));
        BodyDesc {
            name: name.into(),
            mass: rng.uniform(0.05, 2.0),
            com: rng.vec3(0.3),
            inertia: a * a.transpose() + Matrix3::from_diagonal_element(1e-3),
            collision: Vec::new(),
        }
    };
    let mut stages = vec![];
    for j in 0..n {
        let parent = if j == 0 {
            "base".to_string()
        } else {
            format!("link{j}", j = j - 1)
        };
        let (hub, link) = (format!("hub{j}"), format!("link{j}"));
        let am = rng.unit();
        let rf = rng.rotation();
        let mut motor = Spec::base().motor();
        motor.kg = rng.uniform(1.0, 100.0);
        motor.rotor_inertia = rng.uniform(0.0, 1e-5);
        motor.drive = if rng.uniform(0.0, 1.0) < 0.5 {
            Drive::Voltage
        } else {
            Drive::Current
        };
        stages.push(StageDesc {
            motor_joint: JointDesc {
                origin_rot: rng.rotation(),
                ..joint(&format!("motor{j}"), &parent, &hub, rng.vec3(0.3), am)
            },
            flex_joint: JointDesc {
                origin_rot: rf,
                ..joint(
                    &format!("flex{j}"),
                    &hub,
                    &link,
                    am * rng.uniform(-0.1, 0.1),
                    rf.inverse() * am,
                )
            },
            hub: body(rng, &hub),
            link: body(rng, &link),
            motor,
            beq: rng.uniform(0.0, 0.05),
            coulomb: flexarm::model::CoulombFriction::NONE,
            flex_damping: rng.uniform(0.0, 0.05),
            stiffness: rng.uniform(0.5, 5.0),
            rest_angle: rng.uniform(-0.2, 0.2),
        });
    }
    ArmDescription {
        source: "<random chain>".into(),
        robot_name: "random".into(),
        base: "base".into(),
        gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
        stages,
        tip: None,
        warnings: Vec::new(),
    }
}

/// A random chain from `seed` with its model and workspace, and the generator, ready for the
/// random q, v, … of the test.
fn random_setup(n: usize, seed: u64) -> (Rng, ArmDescription, ChainModel, ChainData) {
    let mut rng = Rng::new(seed);
    let desc = random_chain(n, &mut rng);
    let model = ChainModel::new(&desc).expect("random chains are valid");
    let data = ChainData::new(&model);
    (rng, desc, model, data)
}

fn amax(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

// ---------------------------------------------------------------------------------------------
// The algorithms against each other and against the energies.

/// ABA's q̈ equals the dense solve M q̈ = τ − RNEA(q, v, 0) with M from CRBA, on seeded
/// random chains N = 1…8 at random q, v, τ; RNEA(q, v, ABA(q, v, τ)) gives τ back; M is
/// symmetric positive definite and its columns are RNEA(q, 0, e_k) − RNEA(q, 0, 0); the
/// kinetic energy is ½ vᵀ M v.
///
/// Tolerance 1e-10 relative: ABA and the Cholesky solve are both backward stable, so they
/// differ by at most ~cond(M)·ε relative; the test checks cond(M) < 1e5 first, giving
/// ≤ 1e5 · 2.2e-16 ≈ 2e-11 with room for the O(N) accumulation of round-off. The other identities
/// involve no solve and hold to 1e-12 relative (a few roundings per term).
#[test]
fn aba_equals_crba_solve_and_inverts_rnea_on_random_chains() {
    for n in 1..=8 {
        for seed in 0..6u64 {
            let (mut rng, _, model, mut data) = random_setup(n, 1000 * n as u64 + seed);
            let nb = 2 * n;
            let (q, v, tau) = (rng.vec(nb, PI), rng.vec(nb, 3.0), rng.vec(nb, 2.0));
            let zeros = vec![0.0; nb];

            let m = crba(&model, &mut data, &q).clone();
            let bias = rnea(&model, &mut data, &q, &v, &zeros).to_vec();
            let gravity = rnea(&model, &mut data, &q, &zeros, &zeros).to_vec();
            let eig = m.clone().symmetric_eigen().eigenvalues;
            let (lo, hi) = (eig.min(), eig.max());
            assert!(
                lo > 0.0,
                "n={n} seed={seed}: M not positive definite (λmin {lo:e})"
            );
            assert!(
                hi / lo < 1e5,
                "n={n} seed={seed}: cond(M) = {:e} too large for the tolerance",
                hi / lo
            );
            assert_eq!(m, m.transpose(), "n={n} seed={seed}: M not symmetric");
            let scale_m = m.amax();
            for k in 0..nb {
                let mut e = zeros.clone();
                e[k] = 1.0;
                let col = rnea(&model, &mut data, &q, &zeros, &e);
                for i in 0..nb {
                    let d = (col[i] - gravity[i] - m[(i, k)]).abs();
                    assert!(
                        d < 1e-12 * scale_m.max(1.0),
                        "n={n} seed={seed}: M[{i},{k}] vs RNEA column: {d:e}"
                    );
                }
            }

            let rhs = DVector::from_iterator(nb, tau.iter().zip(&bias).map(|(t, b)| t - b));
            let want = m
                .clone()
                .cholesky()
                .expect("M is positive definite")
                .solve(&rhs);
            let got = aba(&model, &mut data, &q, &v, &tau).to_vec();
            let err = max_diff(&got, want.as_slice());
            let scale = amax(want.as_slice());
            assert!(
                err <= 1e-10 * scale,
                "n={n} seed={seed}: ABA vs CRBA solve {err:e} (|q̈| {scale:e})"
            );

            let back = rnea(&model, &mut data, &q, &v, &got);
            let err = max_diff(back, &tau);
            let scale = amax(&tau).max(amax(&bias));
            assert!(
                err <= 1e-10 * scale,
                "n={n} seed={seed}: RNEA(ABA(τ)) vs τ {err:e}"
            );

            let t = kinetic_energy(&model, &mut data, &q, &v);
            let vv = DVector::from_column_slice(&v);
            let want_t = 0.5 * vv.dot(&(&m * &vv));
            assert!(
                (t - want_t).abs() <= 1e-12 * want_t,
                "n={n} seed={seed}: T {t} vs ½vᵀMv {want_t}"
            );
        }
    }
}

/// The gravity torques g(q) = RNEA(q, 0, 0) are the gradient of the gravity potential
/// −Σ m g·c (from `potential_energy` minus the springs' ½ K (α − α0)², which uses only the COM
/// positions: no spatial algebra), by central differences on random chains. Tolerance 1e-7
/// relative to max(|g|, 1 N m): the difference quotient's truncation error is h² V'''/6 ≈ 1e-12
/// at h = 1e-6 rad and its round-off ε|V|/h ≈ 1e-10.
#[test]
fn gravity_torque_is_gradient_of_potential_energy() {
    for n in [1, 3, 6] {
        let (mut rng, desc, model, mut data) = random_setup(n, 77 + n as u64);
        let nb = 2 * n;
        let q = rng.vec(nb, PI);
        let zeros = vec![0.0; nb];
        let g = rnea(&model, &mut data, &q, &zeros, &zeros).to_vec();
        let springs = |q: &[f64]| -> f64 {
            desc.stages
                .iter()
                .enumerate()
                .map(|(j, s)| 0.5 * s.stiffness * (q[2 * j + 1] - s.rest_angle).powi(2))
                .sum()
        };
        let h = 1e-6;
        let tol = 1e-7 * amax(&g).max(1.0);
        for k in 0..nb {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[k] += h;
            qm[k] -= h;
            let vp = potential_energy(&model, &mut data, &qp) - springs(&qp);
            let vm = potential_energy(&model, &mut data, &qm) - springs(&qm);
            let grad = (vp - vm) / (2.0 * h);
            assert!(
                (grad - g[k]).abs() < tol,
                "n={n} DoF {k}: ∂V/∂q {grad} vs RNEA {}",
                g[k]
            );
        }
    }
}

/// The disturbance's generalized force is the Jacobian transpose of a torque about the flex
/// axis: Qi = Σ_{j: 2j+1 ≥ i} (ai · a(2j+1)) Jarm,j TLj(t), computed here from the world axes of
/// `forward_kinematics` (the implementation carries the torque inwards frame by frame
/// instead). Random non-planar chains, every stage disturbed; 1e-12 relative (round-off).
#[test]
fn disturbance_is_jacobian_transpose_of_link_torque() {
    for n in [1, 2, 5] {
        let (mut rng, desc, model, mut data) = random_setup(n, 500 + n as u64);
        let nb = 2 * n;
        let (q, v, u) = (rng.vec(nb, PI), rng.vec(nb, 2.0), rng.vec(n, 5.0));
        let dist: Vec<Disturbance> = (0..n)
            .map(|_| Disturbance {
                amplitude: rng.uniform(0.1, 2.0),
                omega: rng.uniform(0.1, 5.0),
                phase: rng.uniform(-PI, PI),
            })
            .collect();
        let t = 1.7;
        let (mut with, mut without) = (vec![0.0; nb], vec![0.0; nb]);
        generalized_forces(&model, &q, &v, &u, t, &dist, &mut with);
        generalized_forces(&model, &q, &v, &u, t, &[], &mut without);
        forward_kinematics(&model, &mut data, &q);
        let mut want = vec![0.0; nb];
        for (j, (s, d)) in desc.stages.iter().zip(&dist).enumerate() {
            let torque = s.lumped().jarm * d.accel(t);
            let a_flex = *data.joint_axis(2 * j + 1);
            for (i, w) in want.iter_mut().enumerate().take(2 * j + 2) {
                *w += data.joint_axis(i).dot(&a_flex) * torque;
            }
        }
        let got: Vec<f64> = with.iter().zip(&without).map(|(a, b)| a - b).collect();
        let err = max_diff(&got, &want);
        assert!(err <= 1e-12 * amax(&want), "n={n}: {got:?} vs {want:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// Energy, statics and kinematics against hand results.

/// The largest |E(t) − E(0)| (J) over `t_end` s of the unforced, undamped chain from `x0` at
/// RK4 step h, and the largest kinetic energy on the way (J, the energy being exchanged).
fn energy_drift(model: &Arc<ChainModel>, x0: &[f64], h: f64, t_end: f64) -> (f64, f64) {
    let nb = model.n_dof();
    let mut data = ChainData::new(model);
    let (mut q, mut v) = (vec![0.0; nb], vec![0.0; nb]);
    let mut energy = |x: &[f64]| {
        state_to_qv(x, &mut q, &mut v);
        let t = kinetic_energy(model, &mut data, &q, &v);
        (t, t + potential_energy(model, &mut data, &q))
    };
    let (_, e0) = energy(x0);
    let mut p = AnalyticChainPlant::new(model.clone(), vec![], 1).unwrap();
    p.reset(x0).unwrap();
    let u = vec![0.0; model.n_stages()];
    let (mut worst, mut swing) = (0.0f64, 0.0f64);
    for k in 0..(t_end / h).round() as usize {
        p.advance(k as f64 * h, h, &u).unwrap();
        let (t, e) = energy(p.state());
        swing = swing.max(t);
        worst = worst.max((e - e0).abs());
    }
    (worst, swing)
}

/// With no damping, no friction and no input (current drive at u = 0: no back-EMF) the chain
/// conserves T + V (gravity, springs, rotor armature), so the only energy error is RK4's
/// truncation error, which vanishes as h → 0 at order 4 in general and order 5 for the
/// chain's oscillatory part (RK4's amplification on an undamped mode, |R(iωh)|² =
/// 1 − (ωh)⁶/72 + …, loses (ωh)⁶/72 per step). Halving h from 2e-3 to 1e-3 and to 5e-4 s
/// (ωh ≤ 0.1 for the fastest mode, the spring on the lightest link) must therefore divide the
/// largest drift over 1 s by between 2⁴ = 16 and 2⁵ = 32 (accepted 14–34 for the next terms
/// of the series). A dynamics error that does not conserve energy (a wrong Coriolis term, a
/// sign) would leave a drift that converges to a non-zero value: ratios → 1. Checked on the
/// vertical uniform chain (gravity does work) and on a random non-planar chain (the 3-D
/// gyroscopic terms); the drift at the finest step is also below 1e-7 of the kinetic energy.
#[test]
fn energy_is_conserved_to_rk4_order_without_damping() {
    let spec = Spec {
        rotor_inertia: 2e-6,
        ..Spec::base()
    };
    let vertical = uniform_chain(3, Plane::Vertical, &spec);
    let mut random = random_chain(3, &mut Rng::new(31));
    for s in &mut random.stages {
        s.beq = 0.0;
        s.flex_damping = 0.0;
        s.motor.drive = Drive::Current;
    }
    let x0 = [
        0.6, 1.0, 0.3, -0.5, -0.4, 0.0, 0.1, 2.0, 0.9, -1.5, 0.5, 0.0,
    ];
    for desc in [&vertical, &random] {
        let model = Arc::new(ChainModel::new(desc).unwrap());
        let (d1, _) = energy_drift(&model, &x0, 2e-3, 1.0);
        let (d2, _) = energy_drift(&model, &x0, 1e-3, 1.0);
        let (d3, swing) = energy_drift(&model, &x0, 5e-4, 1.0);
        for (a, b) in [(d1, d2), (d2, d3)] {
            let ratio = a / b;
            assert!(
                (14.0..34.0).contains(&ratio),
                "{}: drift ratio {ratio} (drifts {d1:e}, {d2:e}, {d3:e} J)",
                desc.source
            );
        }
        assert!(
            d3 < 1e-7 * swing,
            "{}: drift {d3:e} J against T up to {swing} J",
            desc.source
        );
    }
}

/// A vertical chain (axes +y, gravity −z) held by constant motor torques (current drive)
/// settles, with Beq and Bf on, to the straight line at ψ = 30° below horizontal with each
/// spring deflected by the gravity torque it carries:
/// ```text
/// Γj = g cos ψ [Σ_{k ≥ j} m_link (k − j + ½) L + Σ_{k > j} m_hub (k − j) L],
/// αj = Γj / Kj,   τj = −Γj,   θ1 = ψ − α1,   θj = −αj (j ≥ 2)
/// ```
/// (Γj the moment about flex axis j of everything outboard of it; the hub's COM is on its
/// axis, so the motor carries the same moment). This is exact statics at the target geometry
/// (the torques are computed for it), so no small-angle error enters; and an equilibrium is a
/// fixed point of RK4, so the step adds none either. Starting undeflected, the chain is run
/// until every rate is below 1e-10 rad/s; the displacement a decaying mode still carries then
/// is |rate|/|λ| ≤ 1e-10/0.15 ≈ 1e-9 rad (0.15 s⁻¹: the slowest decay rate of these chains,
/// from their linearisation at the equilibrium), so the tolerance is 1e-8 rad.
#[test]
fn static_deflection_of_vertical_chain_is_gravity_over_stiffness() {
    let spec = Spec {
        stiffness: 20.0,
        flex_damping: 0.05,
        beq: 0.2,
        ..Spec::base()
    };
    for n in [1, 2, 4] {
        let desc = uniform_chain(n, Plane::Vertical, &spec);
        let model = Arc::new(ChainModel::new(&desc).unwrap());
        let psi = 30f64.to_radians();
        let l = spec.link_len;
        let gamma: Vec<f64> = (0..n)
            .map(|j| {
                let links: f64 = (j..n)
                    .map(|k| spec.link_mass * ((k - j) as f64 + 0.5) * l)
                    .sum();
                let hubs: f64 = (j + 1..n).map(|k| spec.hub_mass * (k - j) as f64 * l).sum();
                STANDARD_GRAVITY * psi.cos() * (links + hubs)
            })
            .collect();
        let m = spec.motor();
        let per_amp = m.eta_m * m.eta_g * m.kt * m.kg;
        let u: Vec<f64> = gamma.iter().map(|g| -g / per_amp).collect();
        let mut x0 = vec![0.0; 4 * n];
        x0[0] = psi;
        x0[2] = psi;
        let mut p = AnalyticChainPlant::new(model, vec![], 1).unwrap();
        p.reset(&x0).unwrap();
        let dt = 1e-3;
        let at_rest = |x: &[f64]| {
            x.chunks(4)
                .all(|s| s[1].abs() < 1e-10 && s[3].abs() < 1e-10)
        };
        let mut k = 0u64;
        while !(k > 1000 && at_rest(p.state())) {
            assert!(
                k < 400_000,
                "n={n}: not at rest after {} s: {:?}",
                k as f64 * dt,
                p.state()
            );
            p.advance(k as f64 * dt, dt, &u).unwrap();
            k += 1;
        }
        let x = p.state();
        for j in 0..n {
            let alpha = x[4 * j] - x[4 * j + 2];
            let want = gamma[j] / spec.stiffness;
            let want_y = if j == 0 { psi } else { 0.0 };
            assert!(
                (alpha - want).abs() < 1e-8,
                "n={n} stage {j}: α {alpha} vs Γ/K {want}"
            );
            assert!(
                (x[4 * j] - want_y).abs() < 1e-8,
                "n={n} stage {j}: y {} vs {want_y}",
                x[4 * j]
            );
        }
    }
}

/// The tip of a planar chain (axes +z) at random angles is Σi L (cos Φi, sin Φi) with
/// Φi = Σ_{k ≤ i} (θk + αk), at the height of the base offset plus the flex offsets; with no
/// tip given it is the last link's COM, half a link short. 1e-12 m: round-off of a sum of
/// N ≤ 8 terms of size 0.3 m.
#[test]
fn tip_of_planar_chain_is_sum_of_link_vectors() {
    let spec = Spec::base();
    let l = spec.link_len;
    let mut rng = Rng::new(9);
    for n in [1, 2, 5, 8] {
        for with_tip in [true, false] {
            let mut desc = uniform_chain(n, Plane::Horizontal, &spec);
            if with_tip {
                desc.tip = Some(Vector3::x() * l);
            }
            let model = ChainModel::new(&desc).unwrap();
            assert_eq!(model.tip_is_com(), !with_tip);
            let mut data = ChainData::new(&model);
            let q = rng.vec(2 * n, PI);
            let mut phi = 0.0;
            let mut want = Vector3::new(0.0, 0.0, 0.1 + 0.02 * n as f64);
            for i in 0..n {
                phi += q[2 * i] + q[2 * i + 1];
                let len = if i == n - 1 && !with_tip { l / 2.0 } else { l };
                want += Vector3::new(phi.cos(), phi.sin(), 0.0) * len;
            }
            let got = tip_position(&model, &mut data, &q);
            assert!(
                (got - want).amax() < 1e-12,
                "n={n} tip={with_tip}: {got:?} vs {want:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// N = 1 against the paper's 4-state model.

fn paper_disturbance() -> Disturbance {
    Disturbance {
        amplitude: 0.35,
        omega: 0.63,
        phase: 0.3,
    }
}

/// The embedded SRV02 as a 1-stage chain has the 4-state model's derivative (paper Eq. 9, with
/// the paper's TL on the link) at seeded random states, inputs and times. 1e-14 relative to
/// |ẋ| (≈ 50 ε): the same equations evaluated by different arithmetic (ABA on spatial
/// quantities vs lumped coefficients), each a few dozen roundings of terms no larger than |ẋ|.
#[test]
fn single_stage_derivative_equals_four_state_model() {
    let desc = ArmDescription::srv02();
    let coeff = desc.lumped().unwrap().coefficients();
    let four = AnalyticPlant::new(coeff, paper_disturbance(), 1);
    let mut chain = AnalyticChainPlant::new(
        Arc::new(ChainModel::new(&desc).unwrap()),
        vec![paper_disturbance()],
        1,
    )
    .unwrap();
    let mut rng = Rng::new(4);
    for _ in 0..200 {
        let x = rng.stage_state();
        let (vm, t) = (rng.uniform(-10.0, 10.0), rng.uniform(0.0, 20.0));
        let want = four.derivative(t, &State::from_column_slice(&x), vm);
        let mut got = [0.0; 4];
        chain.derivative(t, &x, &[vm], &mut got);
        let err = max_diff(&got, want.as_slice());
        assert!(
            err <= 1e-14 * want.amax(),
            "x={x:?} vm={vm} t={t}: {got:?} vs {want:?}"
        );
    }
}

/// A 1 s open-loop trajectory (Vm = 1 + 2 sin 3t held per 1 ms tick, 10 RK4 substeps, the
/// paper's TL) of the 1-stage chain follows the 4-state plant to round-off (rad, rad/s): the
/// derivatives agree to ~1e-16 relative, the system is lightly damped (no error growth
/// beyond linear), so 1e4 steps accumulate at most ~1e4 · 1e-16 of the state's size (~1):
/// 1e-12.
#[test]
fn single_stage_trajectory_equals_four_state_plant() {
    let desc = ArmDescription::srv02();
    let coeff = desc.lumped().unwrap().coefficients();
    let mut four = AnalyticPlant::new(coeff, paper_disturbance(), 10);
    let mut chain = AnalyticChainPlant::new(
        Arc::new(ChainModel::new(&desc).unwrap()),
        vec![paper_disturbance()],
        10,
    )
    .unwrap();
    let x0 = [0.2, 0.0, 0.1, 0.0];
    four.reset(&x0).unwrap();
    chain.reset(&x0).unwrap();
    let dt = 1e-3;
    let mut worst = 0.0f64;
    for k in 0..1000 {
        let t = k as f64 * dt;
        let vm = 1.0 + 2.0 * (3.0 * t).sin();
        four.advance(t, dt, &[vm]).unwrap();
        chain.advance(t, dt, &[vm]).unwrap();
        worst = worst.max(max_diff(chain.state(), four.state()));
    }
    assert!(
        worst < 1e-12,
        "largest state difference over 1 s: {worst:e}"
    );
}

/// A rotor inertia Jm on the motor of a 1-stage chain (the armature Kg²·Jm on θ) is the same
/// arm as one whose hub inertia about the axis is larger by Kg²·Jm: on a fixed base the hub
/// only turns about that axis, so the two mass matrices are equal. Both planes, voltage drive
/// (back-EMF on), random states; 1e-12 relative (round-off: the armature is added to D in
/// one case and to the body's inertia in the other).
#[test]
fn rotor_armature_equals_larger_hub_inertia_on_fixed_base() {
    for plane in [Plane::Horizontal, Plane::Vertical] {
        let spec = Spec {
            rotor_inertia: 3e-6,
            drive: Drive::Voltage,
            flex_damping: 0.01,
            beq: 0.01,
            ..Spec::base()
        };
        let with_rotor = uniform_chain(1, plane, &spec);
        let mut heavier = uniform_chain(
            1,
            plane,
            &Spec {
                rotor_inertia: 0.0,
                ..spec.clone()
            },
        );
        let arm = spec.motor().armature();
        let k = match plane {
            Plane::Horizontal => 2,
            Plane::Vertical => 1,
        };
        heavier.stages[0].hub.inertia[(k, k)] += arm;
        let plant = |d: &ArmDescription| {
            AnalyticChainPlant::new(
                Arc::new(ChainModel::new(d).unwrap()),
                vec![paper_disturbance()],
                1,
            )
            .unwrap()
        };
        let (mut a, mut b) = (plant(&with_rotor), plant(&heavier));
        let mut rng = Rng::new(11);
        for _ in 0..100 {
            let x = rng.stage_state();
            let (u, t) = (rng.uniform(-10.0, 10.0), rng.uniform(0.0, 5.0));
            let (mut da, mut db) = ([0.0; 4], [0.0; 4]);
            a.derivative(t, &x, &[u], &mut da);
            b.derivative(t, &x, &[u], &mut db);
            assert!(
                max_diff(&da, &db) <= 1e-12 * amax(&db),
                "{plane:?} x={x:?}: {da:?} vs {db:?}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The plant's own plumbing.

/// The plant's derivative (memoised TL, the kinematics' sines reused for the disturbance) is
/// bit for bit the public pieces composed: `state_to_qv`, `generalized_forces`, `aba`,
/// `state_derivative`. Pins that the fast path is the documented equation.
#[test]
fn plant_derivative_is_the_public_functions_composed() {
    let mut rng = Rng::new(21);
    let n = 4;
    let desc = random_chain(n, &mut rng);
    let model = Arc::new(ChainModel::new(&desc).unwrap());
    let dist = vec![paper_disturbance(), Disturbance::NONE, paper_disturbance()];
    let mut plant = AnalyticChainPlant::new(model.clone(), dist.clone(), 1).unwrap();
    let mut data = ChainData::new(&model);
    for _ in 0..20 {
        let x = rng.vec(4 * n, 2.0);
        let u = rng.vec(n, 5.0);
        let t = rng.uniform(0.0, 10.0);
        let mut got = vec![0.0; 4 * n];
        plant.derivative(t, &x, &u, &mut got);
        let (mut q, mut v, mut tau) = (vec![0.0; 2 * n], vec![0.0; 2 * n], vec![0.0; 2 * n]);
        state_to_qv(&x, &mut q, &mut v);
        generalized_forces(&model, &q, &v, &u, t, &dist, &mut tau);
        let qdd = aba(&model, &mut data, &q, &v, &tau);
        let mut want = vec![0.0; 4 * n];
        state_derivative(&x, qdd, &mut want);
        assert_eq!(got, want);
    }
}

/// Wrong input lengths and a state that stops being finite are errors, not panics or NaN
/// states passed on.
#[test]
fn plant_reports_bad_inputs_and_non_finite_state() {
    let model =
        Arc::new(ChainModel::new(&uniform_chain(2, Plane::Vertical, &Spec::base())).unwrap());
    assert!(matches!(
        AnalyticChainPlant::new(model.clone(), vec![Disturbance::NONE; 3], 1),
        Err(Error::Usage(_))
    ));
    let mut p = AnalyticChainPlant::new(model, vec![], 2).unwrap();
    assert!(matches!(p.reset(&[0.0; 4]), Err(Error::Usage(_))));
    assert!(matches!(p.advance(0.0, 1e-3, &[0.0]), Err(Error::Usage(_))));
    match p.advance(0.5, 1e-3, &[f64::NAN, 0.0]) {
        Err(Error::NonFinite { t, .. }) => assert!((t - 0.5005).abs() < 1e-12, "t = {t}"),
        other => panic!("expected NonFinite, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// What the model rejects.

fn urdf_error(desc: &ArmDescription) -> (String, String) {
    match ChainModel::new(desc) {
        Err(Error::Urdf {
            element, message, ..
        }) => (element, message),
        other => panic!("expected a URDF error, got {other:?}"),
    }
}

/// A flex joint off the motor axis, tilted against it or turning the other way is rejected,
/// naming the flex joint; so are a broken chain, a body with no inertia about its axis, a
/// non-PSD inertia and a negative stiffness, each naming its element.
#[test]
fn model_rejects_what_it_cannot_represent() {
    let good = uniform_chain(2, Plane::Horizontal, &Spec::base());
    ChainModel::new(&good).unwrap();

    let mut off_axis = good.clone();
    off_axis.stages[1].flex_joint.origin_xyz = Vector3::new(0.01, 0.0, 0.02);
    let mut tilted = good.clone();
    tilted.stages[1].flex_joint.axis = Vector3::new(0.0, 0.1, 1.0);
    let mut reversed = good.clone();
    reversed.stages[1].flex_joint.axis = -Vector3::z();
    for d in [&off_axis, &tilted, &reversed] {
        let (el, msg) = urdf_error(d);
        assert_eq!(el, "joint name=\"flex1\"");
        assert!(msg.contains("not coaxial"), "{msg}");
    }

    let mut broken = good.clone();
    broken.stages[1].motor_joint.parent = "hub0".into();
    assert_eq!(urdf_error(&broken).0, "joint name=\"motor1\"><parent");

    let mut no_inertia = good.clone();
    no_inertia.stages[0].link = BodyDesc {
        com: Vector3::zeros(),
        inertia: Matrix3::from_diagonal(&Vector3::new(1e-3, 1e-3, 0.0)),
        ..no_inertia.stages[0].link.clone()
    };
    let (el, msg) = urdf_error(&no_inertia);
    assert_eq!(el, "link name=\"link0\"><inertial");
    assert!(msg.contains("about the axis"), "{msg}");

    let mut not_psd = good.clone();
    not_psd.stages[0].hub.inertia[(0, 0)] = -1e-3;
    assert_eq!(
        urdf_error(&not_psd).0,
        "link name=\"hub0\"><inertial><inertia"
    );

    let mut soft = good.clone();
    soft.stages[1].stiffness = -1.0;
    let (el, msg) = urdf_error(&soft);
    assert_eq!(el, "joint name=\"flex1\"");
    assert!(msg.contains("stiffness"), "{msg}");

    let mut none = good.clone();
    none.stages.clear();
    assert_eq!(urdf_error(&none).0, "robot");
}
