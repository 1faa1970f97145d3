//! The rapier plant on N-stage chains built in code, against models written independently in
//! this file (a planar Lagrangian chain, the linearised eigenproblem, the physical pendulum).
//! Each test names what it pins; every tolerance says where it comes from.

use std::f64::consts::PI;

use flexarm::model::{ArmDescription, BodyDesc, Disturbance, JointDesc, MotorDesc, StageDesc};
use flexarm::plant::rapier::RapierOptions;
use flexarm::plant::RapierPlant;
use flexarm::Error;
use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3};

/// Which plane the chain turns in.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Plane {
    /// Axes +z, gravity (−z) along them: gravity does no work.
    Horizontal,
    /// Axes +y, links hanging along −z at q = 0: gravity acts in the plane.
    Vertical,
}

impl Plane {
    /// Unit joint axis a.
    fn axis(self) -> Vector3<f64> {
        match self {
            Plane::Horizontal => Vector3::z(),
            Plane::Vertical => Vector3::y(),
        }
    }
    /// Unit link direction e at q = 0; a link at angle φ points along
    /// e(φ) = cos φ e + sin φ (a × e).
    fn dir(self) -> Vector3<f64> {
        match self {
            Plane::Horizontal => Vector3::x(),
            Plane::Vertical => -Vector3::z(),
        }
    }
}

/// N identical stages: hub (COM on the axis, isotropic inertia), link (slender rod of length L,
/// COM at `com` along it), SRV02 motor and gearbox.
#[derive(Clone, Debug)]
struct Chain {
    n: usize,
    plane: Plane,
    /// Link length L (joint to joint), m.
    l: f64,
    m_hub: f64,
    /// Hub inertia about any axis through its COM, kg m².
    j_hub: f64,
    m_link: f64,
    /// Link COM distance from its joint, m.
    com: f64,
    /// Link inertia about the axis through its COM, kg m².
    i_link: f64,
    /// Spring stiffness K, N m/rad.
    k: f64,
    beq: f64,
    bf: f64,
    /// Back-EMF constant Km, V s/rad (0: no back-EMF).
    km: f64,
    /// Rotor inertia Jm, kg m² (armature Kg² Jm).
    jm: f64,
    tip: Option<Vector3<f64>>,
}

impl Chain {
    /// A light aluminium-like stage: 0.2 m links, stiff enough to vibrate at tens of rad/s.
    fn new(n: usize, plane: Plane) -> Self {
        Chain {
            n,
            plane,
            l: 0.2,
            m_hub: 0.1,
            j_hub: 2e-4,
            m_link: 0.05,
            com: 0.1,
            i_link: 0.05 * 0.2 * 0.2 / 12.0,
            k: 1.5,
            beq: 0.004,
            bf: 0.0,
            km: 0.0077,
            jm: 0.0,
            tip: None,
        }
    }

    /// No damping of any kind (Beq = Bf = 0, no back-EMF), no spring rest offset.
    fn undamped(mut self) -> Self {
        (self.beq, self.bf, self.km) = (0.0, 0.0, 0.0);
        self
    }

    fn motor(&self) -> MotorDesc {
        MotorDesc {
            km: self.km,
            rotor_inertia: self.jm,
            ..ArmDescription::srv02().stages[0].motor.clone()
        }
    }

    fn desc(&self) -> ArmDescription {
        let (a, e) = (self.plane.axis(), self.plane.dir());
        let joint = |name: String, parent: String, child: String, at: Vector3<f64>| JointDesc {
            name,
            parent,
            child,
            origin_xyz: at,
            origin_rot: Rotation3::identity(),
            axis: a,
            limits: None,
        };
        // Rod inertia about its COM: i_link about every axis across the rod, ~0 along it.
        let rod =
            Matrix3::from_diagonal_element(self.i_link) - (self.i_link - 1e-9) * e * e.transpose();
        let stages = (1..=self.n)
            .map(|j| {
                let parent = if j == 1 {
                    "base".into()
                } else {
                    format!("link{}", j - 1)
                };
                let at = if j == 1 { Vector3::zeros() } else { e * self.l };
                StageDesc {
                    motor_joint: joint(format!("motor{j}"), parent, format!("hub{j}"), at),
                    flex_joint: joint(
                        format!("flex{j}"),
                        format!("hub{j}"),
                        format!("link{j}"),
                        Vector3::zeros(),
                    ),
                    hub: BodyDesc {
                        name: format!("hub{j}"),
                        mass: self.m_hub,
                        com: Vector3::zeros(),
                        inertia: Matrix3::from_diagonal_element(self.j_hub),
                        collision: Vec::new(),
                    },
                    link: BodyDesc {
                        name: format!("link{j}"),
                        mass: self.m_link,
                        com: e * self.com,
                        inertia: rod,
                        collision: Vec::new(),
                    },
                    motor: self.motor(),
                    beq: self.beq,
                    coulomb: flexarm::model::CoulombFriction::NONE,
                    flex_damping: self.bf,
                    stiffness: self.k,
                    rest_angle: 0.0,
                }
            })
            .collect();
        ArmDescription {
            source: "<chain built in the test>".into(),
            robot_name: format!("chain{}", self.n),
            base: "base".into(),
            gravity: Vector3::new(0.0, 0.0, -9.81),
            stages,
            tip: self.tip,
            warnings: Vec::new(),
        }
    }

    fn plant(&self, opts: RapierOptions) -> RapierPlant {
        RapierPlant::new(&self.desc(), &vec![Disturbance::NONE; self.n], opts).unwrap()
    }

    /// In-plane gravity (components along e and a × e), m/s².
    fn g2(&self) -> [f64; 2] {
        let g = Vector3::new(0.0, 0.0, -9.81);
        let (a, e) = (self.plane.axis(), self.plane.dir());
        [g.dot(&e), g.dot(&a.cross(&e))]
    }

    /// The independent planar model at q = [θ1, α1, θ2, …]: each body's in-plane COM (in the
    /// (e, a × e) basis), its COM Jacobian (2 × 2N) and its angular Jacobian (1 × 2N; all axes
    /// parallel), as (mass, inertia about the COM, com, Jc, Jw). Hub j turns with
    /// θ1 … α(j−1), θj; link j with θ1 … αj; DoF k pivots about its joint's position.
    fn bodies(&self, q: &[f64]) -> Vec<(f64, f64, [f64; 2], DMatrix<f64>, DVector<f64>)> {
        let nd = 2 * self.n;
        let d = |phi: f64| [phi.cos(), phi.sin()];
        let (mut phi, mut p) = (0.0, [0.0, 0.0]);
        let mut pivots = vec![[0.0; 2]; nd];
        let mut out = Vec::new();
        for j in 0..self.n {
            if j > 0 {
                let e = d(phi);
                p = [p[0] + self.l * e[0], p[1] + self.l * e[1]];
            }
            pivots[2 * j] = p;
            pivots[2 * j + 1] = p;
            for (body, ndofs) in [(0, 2 * j + 1), (1, 2 * j + 2)] {
                phi += q[ndofs - 1];
                let (m, i, c) = if body == 0 {
                    (self.m_hub, self.j_hub, p)
                } else {
                    let e = d(phi);
                    (
                        self.m_link,
                        self.i_link,
                        [p[0] + self.com * e[0], p[1] + self.com * e[1]],
                    )
                };
                let mut jc = DMatrix::zeros(2, nd);
                let mut jw = DVector::zeros(nd);
                for k in 0..ndofs {
                    let r = [c[0] - pivots[k][0], c[1] - pivots[k][1]];
                    jc[(0, k)] = -r[1];
                    jc[(1, k)] = r[0];
                    jw[k] = 1.0;
                }
                out.push((m, i, c, jc, jw));
            }
            // `phi` is now link j's angle φj.
        }
        out
    }

    /// M(q) = Σ_b m_b Jcᵀ Jc + I_b Jw Jwᵀ + diag(armature on θj), kg m².
    fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        let nd = 2 * self.n;
        let mut m = DMatrix::zeros(nd, nd);
        for (mass, i, _, jc, jw) in self.bodies(q) {
            m += jc.transpose() * &jc * mass + &jw * jw.transpose() * i;
        }
        let arm = self.motor().armature();
        for j in 0..self.n {
            m[(2 * j, 2 * j)] += arm;
        }
        m
    }

    /// Generalized gravity force Q_g = Σ_b m_b Jcᵀ g, N m.
    fn gravity_force(&self, q: &[f64]) -> DVector<f64> {
        let g = self.g2();
        let g = DVector::from_column_slice(&g);
        let mut f = DVector::zeros(2 * self.n);
        for (mass, _, _, jc, _) in self.bodies(q) {
            f += jc.transpose() * &g * mass;
        }
        f
    }

    /// The Coriolis and centripetal force C(q, v) v = Ṁ v − ½ ∂(vᵀ M v)/∂q, from central
    /// differences of M (step 1e-6 rad: truncation ~1e-12 relative, round-off ~1e-10).
    fn coriolis(&self, q: &[f64], v: &[f64]) -> DVector<f64> {
        let nd = 2 * self.n;
        let v = DVector::from_column_slice(v);
        let step = 1e-6;
        let dm: Vec<DMatrix<f64>> = (0..nd)
            .map(|k| {
                let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
                qp[k] += step;
                qm[k] -= step;
                (self.mass_matrix(&qp) - self.mass_matrix(&qm)) / (2.0 * step)
            })
            .collect();
        let mut mdot = DMatrix::zeros(nd, nd);
        for k in 0..nd {
            mdot += &dm[k] * v[k];
        }
        let mut c = mdot * &v;
        for i in 0..nd {
            c[i] -= 0.5 * v.dot(&(&dm[i] * &v));
        }
        c
    }
}

mod common;
use common::Rng;

/// The stage-major state x = [y1, ẏ1, θ1, θ̇1, …] of (q, v).
fn state_of(q: &[f64], v: &[f64]) -> Vec<f64> {
    (0..q.len() / 2)
        .flat_map(|j| {
            let (th, al, w, wa) = (q[2 * j], q[2 * j + 1], v[2 * j], v[2 * j + 1]);
            [th + al, w + wa, th, w]
        })
        .collect()
}

/// (q, v) of the stage-major state x.
fn coords_of(x: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = x.len() / 4;
    let q = (0..n)
        .flat_map(|j| [x[4 * j + 2], x[4 * j] - x[4 * j + 2]])
        .collect();
    let v = (0..n)
        .flat_map(|j| [x[4 * j + 3], x[4 * j + 1] - x[4 * j + 3]])
        .collect();
    (q, v)
}

/// N = 2 and 4 chains in both planes, RigidBodyDynamics.jl style: over seeded random states,
/// inputs and disturbances, the acceleration rapier realises in one tiny step, (v⁺ − v)/h at
/// h = 1e-8 s, equals M⁻¹ (Q − C v + Q_g) of the independent planar model above, with
/// Q_θj = τ(uj, θ̇j) − Beq θ̇j + Σ_{i ≥ j} Jarm TLi, Q_αj = −K αj − Bf α̇j + Σ_{i ≥ j} Jarm TLi
/// (Jarm: the link's inertia about its joint), with the viscous terms D v taken implicitly as
/// rapier does, (M + hD) a = Q(v) (D = diag(Beq + back-EMF, Bf, …)). This pins the motor torque
/// pair (reaction on link j−1), the spring and damping pairs, the per-stage disturbance on its
/// own link, gravity on every body and the Coriolis terms of the chain. Tolerance 1e-5 relative
/// (+1e-5 rad/s² absolute): the only difference left is O(h), rapier's linearly implicit
/// Coriolis term h·|∂(Cv)/∂v|/M (measured 1.2e-5 at h = 1e-7 s, 1.2e-4 at 1e-6 s: it scales
/// with h, so ≈ 1e-6 here), plus round-off of v (4e-16) over Δv = h a: ≤ 5e-8 relative; a wrong
/// reaction or a missing body term changes the acceleration by O(1).
#[test]
fn chain_one_step_acceleration_matches_planar_lagrangian_model() {
    let mut rng = Rng::new(0xC4A1_2024_0000_0002);
    let h = 1e-8;
    for (n, plane) in [
        (2, Plane::Vertical),
        (2, Plane::Horizontal),
        (4, Plane::Vertical),
        (4, Plane::Horizontal),
    ] {
        let chain = Chain {
            bf: 0.002,
            jm: 4e-8,
            ..Chain::new(n, plane)
        };
        let desc = chain.desc();
        let dist: Vec<Disturbance> = (0..n)
            .map(|j| Disturbance {
                amplitude: 0.5 + 0.2 * j as f64,
                omega: 0.7,
                phase: 0.3 * j as f64,
            })
            .collect();
        let mut plant = RapierPlant::new(&desc, &dist, RapierOptions::default()).unwrap();
        let jarm = desc.stages[0]
            .link
            .inertia_about_axis(&desc.stages[0].flex_joint.axis);
        let mut worst: f64 = 0.0;
        for _ in 0..40 {
            let q: Vec<f64> = (0..2 * n).map(|_| rng.sym(1.5)).collect();
            let v: Vec<f64> = (0..2 * n).map(|_| rng.sym(3.0)).collect();
            let u: Vec<f64> = (0..n).map(|_| rng.sym(5.0)).collect();
            let t = 10.0 * rng.next();
            let x = state_of(&q, &v);
            plant.reset(&x).unwrap();
            plant.advance(t, h, &u).unwrap();
            let (_, v1) = coords_of(plant.state());

            let mut m = chain.mass_matrix(&q);
            let mut f = chain.gravity_force(&q) - chain.coriolis(&q, &v);
            let motor = chain.motor();
            for j in 0..n {
                m[(2 * j, 2 * j)] += h * (chain.beq + motor.back_emf_damping());
                m[(2 * j + 1, 2 * j + 1)] += h * chain.bf;
                f[2 * j] += motor.torque(u[j], v[2 * j]) - chain.beq * v[2 * j];
                f[2 * j + 1] += -chain.k * q[2 * j + 1] - chain.bf * v[2 * j + 1];
                for i in j..n {
                    let tl = jarm * dist[i].accel(t);
                    f[2 * j] += tl;
                    f[2 * j + 1] += tl;
                }
            }
            let want = m.lu().solve(&f).unwrap();
            for k in 0..2 * n {
                let got = (v1[k] - v[k]) / h;
                let err = (got - want[k]).abs() / (want[k].abs() + 1.0);
                worst = worst.max(err);
                assert!(
                    err < 1e-5,
                    "N = {n} {plane:?}, DoF {k}: rapier {got} vs planar model {} rad/s² (q = {q:?}, v = {v:?}, u = {u:?})",
                    want[k]
                );
            }
        }
        eprintln!("N = {n} {plane:?}: worst relative acceleration error {worst:.3e}");
        assert!(
            worst > 0.0,
            "bit-identical: the comparison would not see an O(h) difference"
        );
    }
}

/// `tip_position` is rapier's pose of the last link placed on the planar formula
/// p_tip = Σ_{j<N} L e(φj) + r e(φN) (φj = Σ_{k ≤ j} θk + αk), with r = L for a tip at the link's
/// end and r = the COM distance without a tip, at random states and again after 200 driven
/// physics steps (the poses rapier writes back after a step). Tolerance 1e-12 m on a 0.8 m
/// chain: the pose is a product of 2N rotations and translations, each exact to 1e-16.
#[test]
fn tip_position_matches_planar_formula() {
    let mut rng = Rng::new(0x7119_0000_0000_0004);
    for (n, plane, tip) in [
        (2, Plane::Horizontal, true),
        (4, Plane::Vertical, true),
        (4, Plane::Horizontal, false),
    ] {
        let base = Chain::new(n, plane);
        let chain = Chain {
            tip: tip.then(|| plane.dir() * base.l),
            ..base
        };
        let mut plant = chain.plant(RapierOptions::default());
        let (a, e) = (plane.axis(), plane.dir());
        let planar = |x: &[f64]| {
            let (q, _) = coords_of(x);
            let (mut phi, mut p) = (0.0, Vector3::zeros());
            for j in 0..n {
                phi += q[2 * j] + q[2 * j + 1];
                let r = if j + 1 < n || tip { chain.l } else { chain.com };
                p += (e * phi.cos() + a.cross(&e) * phi.sin()) * r;
            }
            p
        };
        for _ in 0..10 {
            let x: Vec<f64> = (0..4 * n).map(|_| rng.sym(2.0)).collect();
            plant.reset(&x).unwrap();
            let err = (plant.tip_position() - planar(&x)).norm();
            assert!(
                err < 1e-12,
                "N = {n} {plane:?}: tip {:?} vs planar {:?}",
                plant.tip_position(),
                planar(&x)
            );
            for k in 0..200 {
                plant.advance(k as f64 * 1e-3, 1e-3, &vec![1.0; n]).unwrap();
            }
            let x1 = plant.state().to_vec();
            assert!(
                (0..n).any(|j| (x1[4 * j] - x[4 * j]).abs() > 1e-2),
                "the chain moved"
            );
            let err = (plant.tip_position() - planar(&x1)).norm();
            assert!(
                err < 1e-12,
                "after stepping, N = {n} {plane:?}: tip off by {err:e} m"
            );
        }
    }
}

/// Free vibration of a plucked 2-stage horizontal chain (motors off, no damping): started in
/// one mode shape of the linearised model, q(0) = ε v_k, at rest, each flexible mode swings at
/// its eigenfrequency ω_k from K v = ω² M v, with M = M(0) of the planar model (from the bodies)
/// and K = diag(0, K, 0, K) (the θ DoFs are free, so two modes are rigid, ω = 0). Period from
/// the upward zero crossings of the mode's largest coordinate over 10 periods at h = 1e-4 s.
/// Tolerance 1e-4 relative: symplectic Euler's frequency error is (ωh)²/24 ≤ 5e-6 here, the
/// amplitude ε = 1e-3 rad shifts ω by O(ε²) = 1e-6 (the Coriolis terms are quadratic), the crossing
/// interpolation ~1e-6; a 1 % error in any inertia moves a period by ≳ 1e-3.
#[test]
fn plucked_two_stage_periods_match_linearised_eigenfrequencies() {
    let chain = Chain::new(2, Plane::Horizontal).undamped();
    let m = chain.mass_matrix(&[0.0; 4]);
    let k = DMatrix::from_diagonal(&DVector::from_column_slice(&[0.0, chain.k, 0.0, chain.k]));
    // K v = ω² M v with M = L Lᵀ: (L⁻¹ K L⁻ᵀ) w = ω² w, v = L⁻ᵀ w.
    let l = m.clone().cholesky().unwrap().l();
    let li = l.clone().try_inverse().unwrap();
    let eig = (&li * &k * li.transpose()).symmetric_eigen();
    let mut modes: Vec<(f64, DVector<f64>)> = (0..4)
        .filter(|&i| eig.eigenvalues[i] > 1e-9)
        .map(|i| {
            (
                eig.eigenvalues[i].sqrt(),
                li.transpose() * eig.eigenvectors.column(i),
            )
        })
        .collect();
    modes.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert_eq!(modes.len(), 2, "two flexible modes");
    let h = 1e-4;
    for (omega, shape) in modes {
        let shape = &shape / shape.amax();
        let q0: Vec<f64> = shape.iter().map(|s| 1e-3 * s).collect();
        let mut plant = chain.plant(RapierOptions::default());
        plant.reset(&state_of(&q0, &[0.0; 4])).unwrap();
        let big = shape.iamax();
        let want = 2.0 * PI / omega;
        let steps = (10.5 * want / h) as usize;
        let (mut prev, mut crossings) = (q0[big], Vec::new());
        for s in 0..steps {
            plant.advance(s as f64 * h, h, &[0.0, 0.0]).unwrap();
            let (q, _) = coords_of(plant.state());
            let cur = q[big];
            if prev < 0.0 && cur >= 0.0 {
                crossings.push(s as f64 * h + h * (-prev) / (cur - prev));
            }
            prev = cur;
        }
        let nper = crossings.len() - 1;
        let period = (crossings[nper] - crossings[0]) / nper as f64;
        eprintln!("mode ω = {omega:.4} rad/s: period {period:.7} s vs 2π/ω = {want:.7} s ({nper} periods)");
        assert!(nper >= 9, "{nper} periods seen");
        assert!(
            ((period - want) / want).abs() < 1e-4,
            "period {period:.7} s vs 2π/ω = {want:.7} s"
        );
    }
}

/// A single hanging link with no spring (K = 0, so the link swings freely about the flex joint,
/// decoupled from the hub) is a physical pendulum: small-angle period T0 = 2π √(I/(m g r)), I the
/// link's inertia about the pivot, r its COM distance; at amplitude y0 the period is
/// T0 (1 + y0²/16 + …). y0 = 0.02 rad, h = 1e-4 s, 10 periods. Tolerance 1e-4 relative: the
/// amplitude term is applied (the next one, 11 y0⁴/3072, is 6e-10), symplectic Euler's error
/// (ωh)²/24 = 3e-8, the crossing interpolation ~1e-6; a gravity or COM error of 0.1 % moves T
/// by 5e-4.
#[test]
fn hanging_link_small_angle_period_is_physical_pendulum() {
    let chain = Chain {
        k: 0.0,
        ..Chain::new(1, Plane::Vertical).undamped()
    };
    let i_pivot = chain.i_link + chain.m_link * chain.com * chain.com;
    let y0: f64 = 0.02;
    let want =
        2.0 * PI * (i_pivot / (chain.m_link * 9.81 * chain.com)).sqrt() * (1.0 + y0 * y0 / 16.0);
    let mut plant = chain.plant(RapierOptions::default());
    plant.reset(&[y0, 0.0, 0.0, 0.0]).unwrap();
    let h = 1e-4;
    let (mut prev, mut crossings) = (y0, Vec::new());
    for s in 0..(10.5 * want / h) as usize {
        plant.advance(s as f64 * h, h, &[0.0]).unwrap();
        let y = plant.state()[0];
        if prev < 0.0 && y >= 0.0 {
            crossings.push(s as f64 * h + h * (-prev) / (y - prev));
        }
        prev = y;
    }
    let nper = crossings.len() - 1;
    let period = (crossings[nper] - crossings[0]) / nper as f64;
    eprintln!(
        "pendulum: period {period:.7} s vs {want:.7} s ({nper} periods); hub θ = {:e}",
        plant.state()[2]
    );
    assert!(nper >= 9);
    assert!(
        ((period - want) / want).abs() < 1e-4,
        "period {period:.7} s vs {want:.7} s"
    );
    assert!(
        plant.state()[2].abs() < 1e-12,
        "the hub stays at rest (no spring couples it)"
    );
}

/// `energy()` is the mechanical energy of the independent planar model at seeded random states:
/// ½ vᵀ M(q) v (armature included) − Σ_b m_b g·(c_b − c_b(0)) + ½ K Σ αj², on N = 2 and 4 chains
/// in both planes. Tolerance 1e-12 relative (+1e-14 J): both sides sum a few dozen products of
/// O(1) numbers; a missing body, armature or potential term is off by ≥ 1e-3.
#[test]
fn energy_matches_planar_model() {
    let mut rng = Rng::new(0xE4E2_0000_0000_0005);
    for (n, plane) in [
        (2, Plane::Vertical),
        (4, Plane::Vertical),
        (4, Plane::Horizontal),
    ] {
        let chain = Chain {
            jm: 4e-8,
            ..Chain::new(n, plane)
        };
        let mut plant = chain.plant(RapierOptions::default());
        let g = chain.g2();
        let c0: Vec<[f64; 2]> = chain
            .bodies(&vec![0.0; 2 * n])
            .iter()
            .map(|b| b.2)
            .collect();
        for _ in 0..20 {
            let q: Vec<f64> = (0..2 * n).map(|_| rng.sym(2.0)).collect();
            let v: Vec<f64> = (0..2 * n).map(|_| rng.sym(3.0)).collect();
            plant.reset(&state_of(&q, &v)).unwrap();
            let vv = DVector::from_column_slice(&v);
            let mut want = 0.5 * vv.dot(&(chain.mass_matrix(&q) * &vv));
            for (b, c) in chain.bodies(&q).iter().zip(&c0) {
                want -= b.0 * (g[0] * (b.2[0] - c[0]) + g[1] * (b.2[1] - c[1]));
            }
            for j in 0..n {
                want += 0.5 * chain.k * q[2 * j + 1] * q[2 * j + 1];
            }
            let got = plant.energy();
            assert!(
                (got - want).abs() < 1e-12 * want.abs() + 1e-14,
                "N = {n} {plane:?}: energy {got} vs planar {want} J"
            );
        }
    }
}

/// Energy of a free, undamped 4-stage hanging chain with the explicit spring (the default), per
/// second of simulated time at h = 1e-4 s: (max + min)/2 over the second is its mean level,
/// (max − min)/2 its oscillation.
fn chain_energy_levels(amplitude: f64, h: f64, seconds: usize) -> (f64, Vec<f64>, f64) {
    let chain = Chain::new(4, Plane::Vertical).undamped();
    let mut plant = chain.plant(RapierOptions::default());
    let q0: Vec<f64> = [0.4, -0.2, -0.3, 0.2, 0.4, -0.1, -0.4, 0.3]
        .iter()
        .map(|q| q * amplitude)
        .collect();
    plant.reset(&state_of(&q0, &[0.0; 8])).unwrap();
    let e0 = plant.energy();
    let per_s = (1.0 / h).round() as usize;
    let (mut levels, mut osc) = (Vec::new(), 0.0f64);
    for s in 0..seconds {
        let (mut hi, mut lo) = (f64::MIN, f64::MAX);
        for k in 0..per_s {
            plant
                .advance((s * per_s + k) as f64 * h, h, &[0.0; 4])
                .unwrap();
            let e = plant.energy();
            (hi, lo) = (hi.max(e), lo.min(e));
        }
        levels.push(0.5 * (hi + lo) / e0 - 1.0);
        osc = osc.max(0.5 * (hi - lo) / e0);
    }
    (e0, levels, osc)
}

/// In the linear regime (links plucked to ≤ 0.04 rad, so M(q) is constant to 1e-3) the free,
/// undamped chain's energy with the explicit spring is bounded and does not grow: over 10 s at
/// h = 1e-4 s it oscillates by O(ωh) (bound 1e-2 E0; ω ≈ 100 rad/s at the fastest mode) about a
/// level that stays within 5e-4 E0 of E0 (measured ≤ 1.5e-4: no secular trend; an energy-gaining
/// scheme, e.g. the explicit spring held over 4 internal substeps, drifts by ≫ 1e-3).
#[test]
fn free_undamped_chain_energy_is_bounded_in_the_linear_regime() {
    let (e0, levels, osc) = chain_energy_levels(0.1, 1e-4, 10);
    eprintln!("linear regime: E0 {e0:.4e} J, oscillation {osc:.2e} E0, levels {levels:?}");
    assert!(osc < 1e-2, "energy oscillates by {osc:.2e} E0");
    for (s, l) in levels.iter().enumerate() {
        assert!(l.abs() < 5e-4, "second {s}: energy level E0·(1 {l:+.2e})");
    }
}

/// At large deflections (links at up to 0.4 rad: M(q) varies) rapier's velocity-form
/// semi-implicit Euler is not symplectic, and the free chain gains energy at a rate that is
/// first order in h and steady in time: the level during the 5th second at h = 1e-4 s is
/// E0·(1 + 2.6e-3), during the 10th E0·(1 + 5.5e-3) (measured), at h = 5e-5 s half that
/// (ratio 2.014 after 5 s, 2.015 after 10 s). Pinned over 5 s (the ratio has settled to 2 ± 0.02
/// from the 3rd second on, so the 10 s the test used to run added nothing but cost): the level
/// after 5 s stays below 5e-3 E0 at h = 1e-4 s (twice the measured gain), and halving h divides
/// it by 2 ± 0.4 (O(h), not a modelling error, which would not shrink with h and gives a ratio
/// near 1).
#[test]
fn free_undamped_chain_energy_drift_is_first_order_at_large_deflection() {
    let (_, coarse, _) = chain_energy_levels(1.0, 1e-4, 5);
    let (_, fine, _) = chain_energy_levels(1.0, 5e-5, 5);
    let (dc, df) = (coarse[4], fine[4]);
    eprintln!(
        "large deflection: level after 5 s {dc:+.3e} (h = 1e-4), {df:+.3e} (h = 5e-5), ratio {:.3}",
        dc / df
    );
    assert!(dc.abs() < 5e-3, "energy level after 5 s: E0·(1 {dc:+.3e})");
    assert!(
        (1.6..=2.4).contains(&(dc / df)),
        "drift ratio {:.3} for h halved (want 2 ± 0.4)",
        dc / df
    );
}

/// The armature is Kg²·Jm on the motor DoF: a stage whose rotor has inertia Jm moves as the same
/// stage with Jm = 0 and Kg²·Jm added to the hub's inertia about its axis (1 s of driven motion
/// with the disturbance at h = 1e-4 s, the SRV02 from its URDF, a rotor of Kg²Jm = 30 % of Jeq
/// taken out of the hub). Tolerance 1e-12 in every state (rad, rad/s; states of size ≤ 10): the
/// two mass matrices hold the same sum in a different order (a few ulps, as the URDF-vs-code
/// test); without the armature the same arm differs at the 1e-1 level (checked).
#[test]
fn armature_equals_added_hub_inertia() {
    let shipped = ArmDescription::srv02();
    let s = &shipped.stages[0];
    let arm = 0.3 * s.hub.inertia_about_axis(&s.motor_joint.axis);
    let a = s.motor_joint.axis;
    let mut with_rotor = shipped.clone();
    with_rotor.stages[0].motor.rotor_inertia = arm / (s.motor.kg * s.motor.kg);
    with_rotor.stages[0].hub.inertia -= arm * a * a.transpose();
    let mut no_rotor = with_rotor.clone();
    no_rotor.stages[0].motor.rotor_inertia = 0.0;
    let d = [Disturbance {
        amplitude: 0.35,
        omega: 0.63,
        phase: 0.0,
    }];
    let run = |desc: &ArmDescription| {
        let mut p = RapierPlant::new(desc, &d, RapierOptions::default()).unwrap();
        let mut xs = Vec::new();
        for k in 0..10_000 {
            let t = k as f64 * 1e-4;
            p.advance(t, 1e-4, &[1.0 + 3.0 * (PI * t).sin()]).unwrap();
            xs.extend_from_slice(p.state());
        }
        xs
    };
    let diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let (x_ship, x_rotor, x_none) = (run(&shipped), run(&with_rotor), run(&no_rotor));
    let (same, apart) = (diff(&x_ship, &x_rotor), diff(&x_ship, &x_none));
    eprintln!("armature vs hub inertia: {same:e}; without the armature: {apart:e}");
    assert!(
        same < 1e-12,
        "rotor armature vs added hub inertia differ by {same:e}"
    );
    assert!(apart > 1e-2, "the armature matters ({apart:e})");
}

/// Every `RapierOptions` variant runs an N = 3 hanging chain (driven, with a disturbance per
/// stage, two physics steps per 1e-4 s period) and agrees with the default to its first-order
/// error: over 0.5 s every link angle yj is within 2e-4 rad of the default's (measured ≤ 3.6e-5
/// rad, explicit damping; the variants differ only in O(h) terms, see the table on
/// `RapierOptions`); a sign error in one variant's torque pair gives O(0.1 rad).
#[test]
fn every_option_variant_runs_an_n_stage_chain() {
    let chain = Chain {
        bf: 0.001,
        ..Chain::new(3, Plane::Vertical)
    };
    let desc = chain.desc();
    let d: Vec<Disturbance> = (0..3)
        .map(|j| Disturbance {
            amplitude: 0.3,
            omega: 2.0,
            phase: j as f64,
        })
        .collect();
    let run = |o: RapierOptions| {
        let mut p = RapierPlant::new(
            &desc,
            &d,
            RapierOptions {
                physics_step_s: 5e-5,
                ..o
            },
        )
        .unwrap();
        for k in 0..5_000 {
            let t = k as f64 * 1e-4;
            p.advance(t, 1e-4, &[2.0 * t.sin(), -1.0, 0.5]).unwrap();
        }
        p.state().to_vec()
    };
    let reference = run(RapierOptions::default());
    for (label, o) in flexarm::validate::variants() {
        let x = run(o);
        let dy = (0..3)
            .map(|j| (x[4 * j] - reference[4 * j]).abs())
            .fold(0.0, f64::max);
        eprintln!("{label}: max |Δy| {dy:.3e} rad");
        assert!(
            dy < 2e-4,
            "{label}: a link angle differs from the default by {dy:e} rad"
        );
    }
}

/// Bad input is a clear error, never a panic: one disturbance per stage, one input per stage, a
/// 4N-entry finite x0, and a flex axis that points along its motor axis.
#[test]
fn chain_input_errors_name_the_problem() {
    let chain = Chain::new(2, Plane::Horizontal);
    let desc = chain.desc();
    let e = RapierPlant::new(&desc, &[Disturbance::NONE], RapierOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("1 disturbance(s) given for 2 stage(s)"),
        "{e}"
    );
    let mut p = chain.plant(RapierOptions::default());
    let e = p.advance(0.0, 1e-3, &[1.0]).unwrap_err();
    assert!(e.to_string().contains("1 input(s) for 2 stage(s)"), "{e}");
    let e = p.reset(&[0.0; 4]).unwrap_err();
    assert!(e.to_string().contains("4N = 8"), "{e}");
    let e = p.advance(0.0, 1e-3, &[1.0, 1.0]).unwrap_err();
    assert!(e.to_string().contains("4N = 8"), "{e}");
    assert!(p.reset(&[f64::NAN; 8]).is_err());
    assert!(p.advance(0.0, 1e-3, &[1.0, 1.0]).is_err());
    p.reset(&[0.0; 8]).unwrap();
    p.advance(0.0, 1e-3, &[1.0, 1.0]).unwrap();

    let mut bent = desc.clone();
    bent.stages[1].flex_joint.axis = Vector3::x();
    let e = RapierPlant::new(&bent, &[Disturbance::NONE; 2], RapierOptions::default()).unwrap_err();
    assert!(
        matches!(e, Error::Urdf { .. }) && e.to_string().contains("flex2"),
        "{e}"
    );
    bent.stages[1].flex_joint.axis = -chain.plane.axis();
    assert!(
        RapierPlant::new(&bent, &[Disturbance::NONE; 2], RapierOptions::default()).is_err(),
        "antiparallel"
    );
}

/// The default step runs rapier's multibody dynamics directly (`step_constraint_free`, the
/// vendored patch) instead of its whole `PhysicsPipeline::step`: the two give the same bits.
/// Every option variant, on the SRV02 (from its URDF, with the disturbance) and on a 3-stage
/// hanging chain, from a slow and a fast state (rapier's Coriolis guard on: h·max|v| ≥ 1e-3),
/// 500 control periods of 1 ms each: every state entry is bit-identical.
#[test]
fn direct_multibody_step_equals_full_pipeline_bit_for_bit() {
    let srv02 = ArmDescription::srv02();
    let chain = Chain {
        bf: 0.001,
        ..Chain::new(3, Plane::Vertical)
    }
    .desc();
    let mut variants = flexarm::validate::variants();
    variants.push((
        "default, 4 physics steps per period".into(),
        RapierOptions {
            physics_step_s: 2.5e-4,
            ..RapierOptions::default()
        },
    ));
    for desc in [&srv02, &chain] {
        let n = desc.n_stages();
        let d: Vec<Disturbance> = (0..n)
            .map(|j| Disturbance {
                amplitude: 0.35,
                omega: 0.63,
                phase: j as f64,
            })
            .collect();
        for (label, o) in &variants {
            for rate in [0.5, 30.0] {
                let run = |full: bool| {
                    let mut p = RapierPlant::new(desc, &d, o.clone()).unwrap();
                    p.set_full_pipeline(full);
                    p.reset(
                        &(0..n)
                            .flat_map(|_| [0.1, rate, 0.05, 0.8 * rate])
                            .collect::<Vec<_>>(),
                    )
                    .unwrap();
                    let mut xs = Vec::new();
                    for k in 0..500 {
                        let u: Vec<f64> =
                            (0..n).map(|j| (k as f64 * 0.01 + j as f64).sin()).collect();
                        p.advance(k as f64 * 1e-3, 1e-3, &u).unwrap();
                        xs.extend(p.state().iter().map(|x| x.to_bits()));
                    }
                    xs
                };
                assert!(
                    run(true) == run(false),
                    "{}, {label}, rate {rate}: the direct step differs from the pipeline",
                    desc.robot_name
                );
            }
        }
    }
}

/// A joint limit is a constraint that only rapier's solver enforces, so an arm with a limit
/// steps through the whole pipeline: driven hard (5 V on a light stage with a soft spring)
/// against a flex limit of ±0.05 rad, the deflection stays below 0.065 rad (rapier's soft
/// limit constraint is overshot by the O(h) penetration of its solver: measured 0.0563 rad at
/// h = 1e-3 s), while the same arm without the limit deflects by more than 0.2 rad (measured
/// 0.95: what an arm whose limit were ignored would do).
#[test]
fn joint_limits_are_enforced() {
    let chain = Chain {
        k: 0.05,
        ..Chain::new(1, Plane::Horizontal)
    };
    let free = chain.desc();
    let mut limited = free.clone();
    limited.stages[0].flex_joint.limits = Some((-0.05, 0.05));
    let max_deflection = |desc: &ArmDescription| {
        let mut p = RapierPlant::new(desc, &[Disturbance::NONE], RapierOptions::default()).unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..1000 {
            p.advance(k as f64 * 1e-3, 1e-3, &[5.0]).unwrap();
            let x = p.state();
            worst = worst.max((x[0] - x[2]).abs());
        }
        worst
    };
    let (lim, unlim) = (max_deflection(&limited), max_deflection(&free));
    eprintln!("max deflection: {lim:.4} rad with the limit, {unlim:.4} rad without");
    assert!(lim < 0.065, "the limit let the link deflect by {lim} rad");
    assert!(
        unlim > 0.2,
        "without the limit the link deflects by {unlim} rad"
    );
}
