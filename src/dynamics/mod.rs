//! Rigid-body dynamics of the N-stage flexible-joint chain, Pinocchio-style: free functions
//! `algo(&model, &mut data, q, v, …)` over an immutable [`ChainModel`] (built once from an
//! [`crate::model::ArmDescription`], shared by every run) and a preallocated [`ChainData`]
//! workspace, so that nothing allocates in a step loop.
//!
//! The chain: 2N bodies in series, body 2j = hub j on the motor joint θj, body 2j + 1 = link j
//! on the coaxial flex joint αj (0-based j). Generalized coordinates q = [θ0, α0, θ1, α1, …]
//! (rad), velocities v = q̇ (rad/s). The equations of motion
//! ```text
//! (M(q) + diag(armature)) q̈ + C(q, q̇) q̇ + g(q) = Q(q, q̇, u, t)
//! ```
//! with M the bodies' mass matrix, the armature Kg²·Jm of each motor's rotor on its DoF
//! (MuJoCo's `armature`, Pinocchio's `model.armature`), C q̇ the Coriolis and centrifugal
//! torques, g(q) the gravity torques and Q the arm's generalized forces
//! ([`generalized_forces`]: motors, friction, springs, disturbances). Algorithms (R.
//! Featherstone, *Rigid Body Dynamics Algorithms*, Springer 2008): [`aba`] (forward dynamics,
//! O(N)), [`rnea`] (inverse dynamics, O(N)), [`crba`] (the mass matrix, O(N²)),
//! [`forward_kinematics`], [`tip_position`], [`kinetic_energy`], [`potential_energy`].
//!
//! The 4N state of the plants and controllers is stage-major x = [yj, ẏj, θj, θ̇j] with
//! yj = θj + αj (link j's angle relative to link j − 1): [`state_to_qv`] and
//! [`state_derivative`] convert. For N = 1 this is the SRV02's x = [y, ẏ, θ, θ̇].

mod algorithms;
mod control_model;
mod data;
mod forces;
mod hybrid;
mod model;
pub mod spatial;

pub(crate) use algorithms::aba_after_kinematics;
pub use algorithms::{
    aba, crba, forward_kinematics, kinetic_energy, potential_energy, rnea, tip_position,
};
pub use control_model::{ControlData, ControlModel, ControlStage};
pub use data::ChainData;
pub use forces::generalized_forces;
pub(crate) use forces::generalized_forces_with;
pub use model::ChainModel;

/// The joint coordinates of the 4N state x = [yj, ẏj, θj, θ̇j] (stage-major, rad and rad/s):
/// q(2j) = θj, q(2j+1) = αj = yj − θj, v(2j) = θ̇j, v(2j+1) = ẏj − θ̇j.
///
/// # Panics
/// If `x.len()` ≠ 4N or `q`, `v` are not 2N long for the same N.
#[inline]
pub fn state_to_qv(x: &[f64], q: &mut [f64], v: &mut [f64]) {
    assert!(
        x.len() == 2 * q.len() && q.len() == v.len() && q.len() % 2 == 0,
        "state of {} entries for q of {} and v of {}",
        x.len(),
        q.len(),
        v.len()
    );
    for (j, s) in x.chunks_exact(4).enumerate() {
        q[2 * j] = s[2];
        q[2 * j + 1] = s[0] - s[2];
        v[2 * j] = s[3];
        v[2 * j + 1] = s[1] - s[3];
    }
}

/// ẋ of the 4N state from the state and the joint accelerations q̈ (rad/s², 2N):
/// ẋ = [ẏj, θ̈j + α̈j, θ̇j, θ̈j] per stage.
///
/// # Panics
/// If `x` and `dx` are not 4N long or `qdd` not 2N long.
#[inline]
pub fn state_derivative(x: &[f64], qdd: &[f64], dx: &mut [f64]) {
    assert!(
        x.len() == dx.len() && x.len() == 2 * qdd.len() && x.len() % 4 == 0,
        "state of {} entries, derivative of {}, accelerations of {}",
        x.len(),
        dx.len(),
        qdd.len()
    );
    for (j, (s, d)) in x.chunks_exact(4).zip(dx.chunks_exact_mut(4)).enumerate() {
        d[0] = s[1];
        d[1] = qdd[2 * j] + qdd[2 * j + 1];
        d[2] = s[3];
        d[3] = qdd[2 * j];
    }
}
