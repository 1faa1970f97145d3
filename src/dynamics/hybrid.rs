//! Hybrid dynamics of the flexible-joint chain for the controllers: the motor torques that
//! give the springs prescribed deflection accelerations, in one O(N) pass.
//!
//! Per stage j the flex DoF αj has a known torque (the spring's, τf,j) *and* a prescribed
//! acceleration α̈j; the motor DoF θj has neither (its torque τm,j is what we want, its
//! acceleration follows). Articulated-body recursion (R. Featherstone, *Rigid Body Dynamics
//! Algorithms*, Springer 2008, §7.2 and the hybrid dynamics of §9.2), world frame, hub Hj and
//! link Lj as in [`super::aba`]:
//! ```text
//! backward (j = N−1…0), IᴬL, pᴬL: link j with what stage j + 1 passes (0 beyond the tip):
//!   IᴬL = ÎL + Iᵃ(j+1),  pᴬL = v̂L ×* ÎL v̂L + pᵃ(j+1)
//!   wᵀ = ŝᵀ IᴬL,  D = wᵀ ŝ,  κ = τf − wᵀ (ŝ α̈ + ĉL) − ŝᵀ pᴬL        (the spring's constraint)
//!   IᴬH = ÎH + IᴬL,  pᴬH = v̂H ×* ÎH v̂H + pᴬL + IᴬL (ŝ α̈ + ĉL)
//!   V = IᴬH ŝ,  Iᵃj = IᴬH − V wᵀ / D,  pᵃj = pᴬH + Iᵃj ĉH + V κ / D
//! forward (j = 0…N−1), âP the parent's acceleration (â₋₁ = [0; −g]):
//!   θ̈j = (κ − wᵀ (âP + ĉH)) / D,   âH = âP + ĉH + ŝ θ̈j,
//!   τm,j = ŝᵀ (IᴬH âH + pᴬH) + armature_j θ̈j,   âL = âH + ŝ α̈j + ĉL
//! ```
//! ŝ is the stage's axis (motor and flex joints are coaxial, [`super::ChainModel`]), ĉ = v̂ × ŝ q̇
//! the velocity-product accelerations. The spring's constraint ŝᵀ fL = τf fixes θ̈j once the
//! parent's acceleration is known, so what stage j passes to its parent, Iᵃj, is not symmetric
//! (the motor is a constraint-enforcing actuator, not a passive joint): 6×6 matrices here.

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::data::ChainData;
use super::model::ChainModel;
use super::spatial::{Force, Motion, RigidInertia};

/// Per-stage storage of the pass (allocated once with the workspace).
#[derive(Clone, Debug, Default)]
pub(crate) struct HybridStage {
    w: Vector6<f64>,
    d: f64,
    kappa: f64,
    ia_h: Matrix6<f64>,
    pa_h: Vector6<f64>,
}

#[inline]
fn mv(m: &Motion) -> Vector6<f64> {
    Vector6::new(m.ang.x, m.ang.y, m.ang.z, m.lin.x, m.lin.y, m.lin.z)
}

#[inline]
fn fv(f: &Force) -> Vector6<f64> {
    Vector6::new(f.ang.x, f.ang.y, f.ang.z, f.lin.x, f.lin.y, f.lin.z)
}

#[inline]
fn cross_matrix(h: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -h.z, h.y, h.z, 0.0, -h.x, -h.y, h.x, 0.0)
}

/// The 6×6 form of a rigid inertia (Featherstone Eq. 2.63): [Ī_O h×; h×ᵀ m1].
#[inline]
fn inertia6(r: &RigidInertia) -> Matrix6<f64> {
    let hx = cross_matrix(&r.h);
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&r.ibar);
    m.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx.transpose());
    m.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(Matrix3::identity() * r.mass));
    m
}

/// The motor torques τm (N m, one per stage, into `tau_m`) that give the flex DoFs the
/// accelerations `alpha_dd` (rad/s², N) when the flex DoFs carry the torques `tau_f` (N m, N),
/// at the q of the last [`super::forward_kinematics`] on `data` and velocities v = q̇ (rad/s,
/// 2N), gravity included (module doc). The motor accelerations θ̈ that go with them are written
/// into `theta_dd` (rad/s², N).
///
/// # Panics
/// If the lengths do not match the model.
#[allow(clippy::too_many_arguments)]
pub(crate) fn motor_torques_for_deflections(
    model: &ChainModel,
    data: &mut ChainData,
    stages: &mut [HybridStage],
    v: &[f64],
    tau_f: &[f64],
    alpha_dd: &[f64],
    tau_m: &mut [f64],
    theta_dd: &mut [f64],
) {
    let n = model.n_stages();
    assert!(
        v.len() == 2 * n
            && tau_f.len() == n
            && alpha_dd.len() == n
            && tau_m.len() == n
            && theta_dd.len() == n
            && stages.len() == n,
        "hybrid dynamics: lengths do not match the {n}-stage chain"
    );
    super::algorithms::velocities(data, v);
    let rigid = |i: usize, data: &ChainData| {
        let (b, w) = (&model.bodies[i], &data.bodies[i]);
        let com = w.pos + w.rot * b.com;
        let ic = super::spatial::rotate_symmetric(&w.rot, &b.inertia);
        RigidInertia::new(b.mass, &com, &ic)
    };
    let mut child_ia = Matrix6::<f64>::zeros();
    let mut child_pa = Vector6::<f64>::zeros();
    for j in (0..n).rev() {
        let (h, l) = (2 * j, 2 * j + 1);
        let (ri_l, ri_h) = (rigid(l, data), rigid(h, data));
        let wl = &data.bodies[l];
        let wh = &data.bodies[h];
        let s = mv(&wl.s);
        let c_l = mv(&wl.bias);
        let c_h = mv(&wh.bias);
        let ia_l = inertia6(&ri_l) + child_ia;
        let pa_l = fv(&wl.vel.cross_force(&ri_l.apply(&wl.vel))) + child_pa;
        let w = ia_l.transpose() * s;
        let d = w.dot(&s);
        let rel = s * alpha_dd[j] + c_l;
        let kappa = tau_f[j] - w.dot(&rel) - s.dot(&pa_l);
        let ia_h = inertia6(&ri_h) + ia_l;
        let pa_h = fv(&wh.vel.cross_force(&ri_h.apply(&wh.vel))) + pa_l + ia_l * rel;
        let vcol = ia_h * s;
        let ia = ia_h - vcol * w.transpose() / d;
        child_pa = pa_h + ia * c_h + vcol * (kappa / d);
        child_ia = ia;
        stages[j] = HybridStage {
            w,
            d,
            kappa,
            ia_h,
            pa_h,
        };
    }
    let g = model.gravity;
    let mut acc = Vector6::new(0.0, 0.0, 0.0, -g.x, -g.y, -g.z);
    for j in 0..n {
        let (h, l) = (2 * j, 2 * j + 1);
        let st = &stages[j];
        let s = mv(&data.bodies[h].s);
        let ap = acc + mv(&data.bodies[h].bias);
        let thdd = (st.kappa - st.w.dot(&ap)) / st.d;
        let a_h = ap + s * thdd;
        tau_m[j] = s.dot(&(st.ia_h * a_h + st.pa_h)) + model.armature[h] * thdd;
        theta_dd[j] = thdd;
        acc = a_h + mv(&data.bodies[l].s) * alpha_dd[j] + mv(&data.bodies[l].bias);
    }
}
