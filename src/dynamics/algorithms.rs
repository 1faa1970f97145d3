//! The rigid-body algorithms on the serial chain, in absolute (world-frame) coordinates and
//! specialised to one revolute DoF per body: kinematics, the articulated-body algorithm, the
//! recursive Newton–Euler algorithm, the composite-rigid-body algorithm and the energies.
//! Source: R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008 (RNEA Table 5.1,
//! CRBA Table 6.2, ABA Table 7.1). Every pass is one loop over the 2N bodies (parent of body i
//! is body i − 1), so ABA and RNEA are O(N) and CRBA is O(N²).
//!
//! Working about the world origin means no spatial transform is applied between bodies: a
//! child's articulated inertia is added to its parent's as it is. Gravity enters as a
//! fictitious acceleration of the base, â₀ = [0; −g] (Featherstone §5.3).

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::data::{BodyWork, ChainData};
use super::model::{Body, ChainModel};
use super::spatial::{rotate_symmetric, Force, Motion, RigidInertia, SymInertia};

#[inline]
fn check_len(model: &ChainModel, what: &str, x: &[f64]) {
    assert_eq!(
        x.len(),
        model.n_dof(),
        "{what} has {} entries but the chain has 2N = {} DoFs",
        x.len(),
        model.n_dof()
    );
}

/// Pose of every body and its joint's motion subspace, world frame, from q (2N, rad):
/// ```text
/// Ri = R(i−1) R0'i Rz(qi),   pi = p(i−1) + R(i−1) p0'i,   ai = Ri e_z,   ŝi = [ai; pi × ai]
/// ```
/// with R0'i, p0'i body i's joint transform at zero angle ([`ChainModel`]) and R₋₁ = 1,
/// p₋₁ = 0 the base (= world) frame. Results: [`ChainData::body_rotation`],
/// [`ChainData::body_position`], [`ChainData::joint_axis`].
///
/// # Panics
/// If `q.len()` ≠ 2N.
pub fn forward_kinematics(model: &ChainModel, data: &mut ChainData, q: &[f64]) {
    check_len(model, "q", q);
    let mut r_parent = Matrix3::<f64>::identity();
    let mut p_parent = Vector3::<f64>::zeros();
    for ((w, b), &qi) in data.bodies.iter_mut().zip(&model.bodies).zip(q) {
        let (s, c) = qi.sin_cos();
        let m: Matrix3<f64> = r_parent * b.rot0;
        let (c0, c1, c2) = (m.column(0), m.column(1), m.column(2).into_owned());
        let r = Matrix3::from_columns(&[c0 * c + c1 * s, c1 * c - c0 * s, c2]);
        let p = p_parent + r_parent * b.pos0;
        w.rot = r;
        w.pos = p;
        w.sin_cos = (s, c);
        w.s = Motion::revolute(c2, &p);
        r_parent = r;
        p_parent = p;
    }
}

/// Body b's COM ci = pi + Ri c'i (world, m) and its rigid inertia about the world origin, with
/// the inertia about the COM Ic = Ri I'c Riᵀ (see [`RigidInertia`]), from the kinematics in `w`.
#[inline]
fn body_inertia(b: &Body, w: &BodyWork) -> (Vector3<f64>, RigidInertia) {
    let com = w.pos + w.rot * b.com;
    let ic = rotate_symmetric(&w.rot, &b.inertia);
    (com, RigidInertia::new(b.mass, &com, &ic))
}

#[inline]
fn base_acceleration(model: &ChainModel) -> Motion {
    Motion::new(Vector3::zeros(), -model.gravity)
}

/// Forward dynamics by the articulated-body algorithm (Featherstone Table 7.1): the joint
/// accelerations q̈ (rad/s², 2N) that solve
/// ```text
/// (M(q) + diag(armature)) q̈ + C(q, q̇) q̇ + g(q) = τ
/// ```
/// for joint torques τ (N m, 2N) at q (rad), v = q̇ (rad/s), gravity included. Specialised to
/// 1-DoF revolute joints, world frame:
/// ```text
/// pass 1 (i = 0…2N−1):  v̂i = v̂(i−1) + ŝi q̇i,   ĉi = v̂i × ŝi q̇i
/// pass 2 (i = 2N−1…0):  Iᴬi = Îi + Iᵃ(i+1),   p̂ᴬi = v̂i ×* Îi v̂i + p̂ᵃ(i+1),
///                       Ûi = Iᴬi ŝi,   Di = ŝiᵀ Ûi + armature_i,   ui = τi − ŝiᵀ p̂ᴬi,
///                       Iᵃi = Iᴬi − Ûi Ûiᵀ / Di,
///                       p̂ᵃi = p̂ᴬi + Iᴬi ĉi + Ûi (ui − Ûiᵀ ĉi) / Di   (= p̂ᴬi + Iᵃi ĉi + Ûi ui / Di)
/// pass 3 (i = 0…2N−1):  â'i = â(i−1) + ĉi,   q̈i = (ui − Ûiᵀ â'i) / Di,   âi = â'i + ŝi q̈i
/// ```
/// with v̂₋₁ = 0, â₋₁ = [0; −g], Iᵃ(2N) = 0, p̂ᵃ(2N) = 0 (Iᵃ, p̂ᵃ: what body i passes to its
/// parent). The armature (a rotor spinning at Kg θ̇) enters only Di: it is inertia on the DoF,
/// not on a body. Returns q̈ (kept in `data`).
///
/// # Panics
/// If `q`, `v` or `tau` is not 2N long.
pub fn aba<'d>(
    model: &ChainModel,
    data: &'d mut ChainData,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
) -> &'d [f64] {
    forward_kinematics(model, data, q);
    aba_after_kinematics(model, data, v, tau)
}

/// Pass 1 of [`aba`]: every body's velocity v̂i = v̂(i−1) + ŝi q̇i and velocity-product
/// acceleration ĉi = v̂i × ŝi q̇i, from the kinematics in `data` and v = q̇ (rad/s).
#[inline]
pub(crate) fn velocities(data: &mut ChainData, v: &[f64]) {
    let mut vel = Motion::default();
    for (w, &vi) in data.bodies.iter_mut().zip(v) {
        let vj = w.s.scale(vi);
        vel = vel.add(&vj);
        w.vel = vel;
        w.bias = vel.cross_motion(&vj);
    }
}

/// [`aba`] on kinematics already computed by [`forward_kinematics`] for the same q.
pub(crate) fn aba_after_kinematics<'d>(
    model: &ChainModel,
    data: &'d mut ChainData,
    v: &[f64],
    tau: &[f64],
) -> &'d [f64] {
    check_len(model, "v", v);
    check_len(model, "tau", tau);
    velocities(data, v);
    let mut child_ia = SymInertia::default();
    let mut child_pa = Force::default();
    let per_dof = model.armature.iter().zip(tau);
    for ((w, b), (&arm, &ti)) in data.bodies.iter_mut().zip(&model.bodies).zip(per_dof).rev() {
        let (_, rigid) = body_inertia(b, w);
        let mut ia = SymInertia::from_rigid(&rigid);
        ia.add_assign(&child_ia);
        let pa = w.vel.cross_force(&rigid.apply(&w.vel)).add(&child_pa);
        let u_col = ia.apply(&w.s);
        let d_inv = 1.0 / (w.s.dot(&u_col) + arm);
        let u = ti - w.s.dot(&pa);
        child_pa = pa
            .add(&ia.apply(&w.bias))
            .add(&u_col.scale((u - w.bias.dot(&u_col)) * d_inv));
        ia.sub_rank1(&u_col, d_inv);
        child_ia = ia;
        w.u_col = u_col;
        w.d_inv = d_inv;
        w.u = u;
    }
    let mut acc = base_acceleration(model);
    for (w, qdd) in data.bodies.iter().zip(data.qdd.iter_mut()) {
        let a = acc.add(&w.bias);
        *qdd = (w.u - a.dot(&w.u_col)) * w.d_inv;
        acc = a.add(&w.s.scale(*qdd));
    }
    &data.qdd
}

/// Inverse dynamics by the recursive Newton–Euler algorithm (Featherstone Table 5.1): the
/// joint torques (N m, 2N)
/// ```text
/// τ = (M(q) + diag(armature)) q̈ + C(q, q̇) q̇ + g(q)
/// ```
/// at q (rad), v = q̇ (rad/s), a = q̈ (rad/s²), gravity included:
/// ```text
/// forward:   v̂i = v̂(i−1) + ŝi q̇i,   âi = â(i−1) + ŝi q̈i + v̂i × ŝi q̇i,
///            f̂i = Îi âi + v̂i ×* Îi v̂i
/// backward:  τi = ŝiᵀ f̂i + armature_i q̈i,   f̂(i−1) += f̂i
/// ```
/// with v̂₋₁ = 0, â₋₁ = [0; −g]. Returns τ (kept in `data`).
///
/// # Panics
/// If `q`, `v` or `a` is not 2N long.
pub fn rnea<'d>(
    model: &ChainModel,
    data: &'d mut ChainData,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> &'d [f64] {
    check_len(model, "v", v);
    check_len(model, "a", a);
    forward_kinematics(model, data, q);
    let mut vel = Motion::default();
    let mut acc = base_acceleration(model);
    for ((w, b), (&vi, &ai)) in data
        .bodies
        .iter_mut()
        .zip(&model.bodies)
        .zip(v.iter().zip(a))
    {
        let vj = w.s.scale(vi);
        vel = vel.add(&vj);
        acc = acc.add(&w.s.scale(ai)).add(&vel.cross_motion(&vj));
        let (_, rigid) = body_inertia(b, w);
        w.u_col = rigid.apply(&acc).add(&vel.cross_force(&rigid.apply(&vel)));
    }
    let mut f = Force::default();
    let per_dof = data.tau.iter_mut().zip(model.armature.iter().zip(a));
    for (w, (tau, (&arm, &ai))) in data.bodies.iter().zip(per_dof).rev() {
        f = f.add(&w.u_col);
        *tau = w.s.dot(&f) + arm * ai;
    }
    &data.tau
}

/// The joint-space mass matrix M(q) + diag(armature) (kg m², 2N × 2N, symmetric positive
/// definite) by the composite-rigid-body algorithm (Featherstone Table 6.2), world frame:
/// ```text
/// Iᶜi = Îi + Iᶜ(i+1)   (i = 2N−1…0),   F̂ = Iᶜi ŝi,
/// Mii = ŝiᵀ F̂ + armature_i,   Mki = Mik = ŝkᵀ F̂  (k < i)
/// ```
/// O(N²). Returns M (kept in `data`).
///
/// # Panics
/// If `q` is not 2N long.
pub fn crba<'d>(model: &ChainModel, data: &'d mut ChainData, q: &[f64]) -> &'d DMatrix<f64> {
    forward_kinematics(model, data, q);
    let mut composite = SymInertia::default();
    for i in (0..model.n_dof()).rev() {
        let w = &data.bodies[i];
        composite.add_assign(&SymInertia::from_rigid(
            &body_inertia(&model.bodies[i], w).1,
        ));
        let f = composite.apply(&w.s);
        data.mass_matrix[(i, i)] = w.s.dot(&f) + model.armature[i];
        for k in 0..i {
            let m = data.bodies[k].s.dot(&f);
            data.mass_matrix[(k, i)] = m;
            data.mass_matrix[(i, k)] = m;
        }
    }
    &data.mass_matrix
}

/// The tip point in the world frame, m: p_tip = p(2N−1) + R(2N−1) t', with t' the tip in the
/// last link's frame ([`ChainModel`]: `ArmDescription::tip`, else the last link's COM).
///
/// # Panics
/// If `q` is not 2N long.
pub fn tip_position(model: &ChainModel, data: &mut ChainData, q: &[f64]) -> Vector3<f64> {
    forward_kinematics(model, data, q);
    let last = &data.bodies[model.n_dof() - 1];
    last.pos + last.rot * model.tip
}

/// Kinetic energy, J: T = ½ Σi v̂iᵀ Îi v̂i + ½ Σi armature_i q̇i² (= ½ q̇ᵀ (M + diag(armature)) q̇)
/// at q (rad), v = q̇ (rad/s).
///
/// # Panics
/// If `q` or `v` is not 2N long.
pub fn kinetic_energy(model: &ChainModel, data: &mut ChainData, q: &[f64], v: &[f64]) -> f64 {
    check_len(model, "v", v);
    forward_kinematics(model, data, q);
    let mut vel = Motion::default();
    let mut t = 0.0;
    for (i, (w, b)) in data.bodies.iter().zip(&model.bodies).enumerate() {
        vel = vel.add(&w.s.scale(v[i]));
        let (_, rigid) = body_inertia(b, w);
        t += 0.5 * (vel.dot(&rigid.apply(&vel)) + model.armature[i] * v[i] * v[i]);
    }
    t
}

/// Potential energy, J: gravity and the flex springs,
/// ```text
/// V = −Σi mi g·ci + Σj ½ Kj (αj − αj0)²
/// ```
/// (mi kg, ci the COM in the world frame m, g m/s², Kj N m/rad, αj = q[2j+1] rad).
///
/// # Panics
/// If `q` is not 2N long.
pub fn potential_energy(model: &ChainModel, data: &mut ChainData, q: &[f64]) -> f64 {
    forward_kinematics(model, data, q);
    let mut v = 0.0;
    for (w, b) in data.bodies.iter().zip(&model.bodies) {
        v -= b.mass * model.gravity.dot(&(w.pos + w.rot * b.com));
    }
    for (j, s) in model.stages.iter().enumerate() {
        let d = q[2 * j + 1] - s.rest_angle;
        v += 0.5 * s.stiffness * d * d;
    }
    v
}
