//! The generalized forces of the arm: motors, friction, springs, flex damping and the link
//! disturbances, as torques on the 2N DoFs.

use nalgebra::Vector3;

use super::model::ChainModel;
use crate::model::Disturbance;

/// The generalized forces Q (N m, 2N) on the DoFs q = [θ0, α0, θ1, α1, …] for the motor
/// inputs u (N, in V or A per the stage's drive) at time t (s):
/// ```text
/// Q(2j)   = τm,j(uj, θ̇j) − Beq,j θ̇j − Fc,j tanh(θ̇j/ωs,j)  (motor DoF: `MotorDesc::torque`,
///                                                        `CoulombFriction`)
/// Q(2j+1) = −Kj (αj − αj0) − Bf,j α̇j                   (flex DoF)
/// Qi     += (ai · a(2j+1)) dj   for every i ≤ 2j + 1,   dj = Jarm,j TLj(t)
/// ```
/// The last line is the disturbance of stage j: a torque dj (N m) on link j about its flex
/// axis, TLj the acceleration profile `disturbances[j]` (rad/s²), Jarm,j link j's inertia
/// about that axis, mapped to the DoFs by the Jacobian transpose (the angular Jacobian's
/// columns are the world joint axes ai, which depend on q). For N = 1 this is the 4-state
/// model's TL exactly: Jarm ÿ = −K α − Bf α̇ + Jarm TL, with the hub unaffected (paper Eq. 9).
/// Gravity is not in Q: the dynamics algorithms apply it to every body. `disturbances` may be
/// shorter than N (the missing stages have none). `out` receives Q.
///
/// # Panics
/// If `q`, `v` or `out` is not 2N long, `u` is not N long or `disturbances` is longer than N.
pub fn generalized_forces(
    model: &ChainModel,
    q: &[f64],
    v: &[f64],
    u: &[f64],
    t: f64,
    disturbances: &[Disturbance],
    out: &mut [f64],
) {
    assert!(
        disturbances.len() <= model.n_stages(),
        "{} disturbances for {} stages",
        disturbances.len(),
        model.n_stages()
    );
    let active = disturbances.iter().any(|d| d.amplitude != 0.0);
    generalized_forces_with(
        model,
        q,
        v,
        u,
        active.then_some(|j: usize| disturbances.get(j).map_or(0.0, |d| d.accel(t))),
        |i| q[i].sin_cos(),
        out,
    );
}

/// [`generalized_forces`] with TLj (rad/s²) given by `tl(j)` (`None`: no stage is disturbed)
/// and (sin qi, cos qi) by `sin_cos(i)`, so that a caller that already has them (memoised TL,
/// the kinematics' sines) does not evaluate them again.
pub(crate) fn generalized_forces_with(
    model: &ChainModel,
    q: &[f64],
    v: &[f64],
    u: &[f64],
    tl: Option<impl Fn(usize) -> f64>,
    sin_cos: impl Fn(usize) -> (f64, f64),
    out: &mut [f64],
) {
    let nb = model.n_dof();
    assert!(
        q.len() == nb && v.len() == nb && out.len() == nb && u.len() == model.n_stages(),
        "generalized forces: q, v, out must have 2N = {nb} entries and u N = {}",
        model.n_stages()
    );
    for (j, s) in model.stages.iter().enumerate() {
        let (m, f) = (2 * j, 2 * j + 1);
        out[m] = s.motor.torque(u[j], v[m]) - s.beq * v[m];
        if s.coulomb.is_active() {
            out[m] += s.coulomb.torque_at(v[m]);
        }
        out[f] = -s.stiffness * (q[f] - s.rest_angle) - s.flex_damping * v[f];
    }
    let Some(tl) = tl else { return };
    // Jacobian transpose, from the tip inwards: w = Σ over flex joints k ≥ i of dk a_k,
    // carried in body i's z-axis frame (where ai = e_z, so ai · w = w.z), and moved to the
    // parent's frame by the joint transform R0'i Rz(qi).
    let mut w = Vector3::zeros();
    for i in (0..nb).rev() {
        if i % 2 == 1 {
            let j = i / 2;
            w.z += model.stages[j].jarm * tl(j);
        }
        out[i] += w.z;
        if i > 0 {
            let (s, c) = sin_cos(i);
            let wr = Vector3::new(c * w.x - s * w.y, s * w.x + c * w.y, w.z);
            w = model.bodies[i].rot0 * wr;
        }
    }
}
