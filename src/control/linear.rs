//! The nominal linear model shared by the linear baselines (LQR, pole placement), its
//! model-inverse reference feedforward, and the small dense linear algebra they need
//! (eigenvalues, Lyapunov solve), written on nalgebra's fixed-size types.
//!
//! The model is the paper's 4-state model (Eq. 9, `docs/MODEL.md` §3) with the controller's nominal
//! coefficients, x = [y, ẏ, θ, θ̇] (rad, rad/s), input Vm (V):
//! ```text
//!     | 0    1   0     0   |        | 0  |
//! A = | a1n  0  −a1n   0   |,   B =  | 0  |
//!     | 0    0   0     1   |        | 0  |
//!     | b1n  0  −b1n  −F1n |        | F2n|
//! ```
//! Like the barrier ISMC, it ignores the URDF's optional flex-joint damping and spring rest
//! angle (both zero in the paper and in the built-in URDF).

use nalgebra::{Complex, Matrix4, RowVector4, SMatrix, SVector, Vector4};
use serde::{Deserialize, Serialize};

use crate::model::Coefficients;
use crate::model::State;
use crate::reference::RefSample;

/// A (s⁻¹ / s⁻² entries) and B (rad s⁻² V⁻¹) of the nominal 4-state model (module doc).
pub fn nominal_ab(n: &Coefficients) -> (Matrix4<f64>, Vector4<f64>) {
    #[rustfmt::skip]
    let a = Matrix4::new(
        0.0,  1.0, 0.0,   0.0,
        n.a1, 0.0, -n.a1, 0.0,
        0.0,  0.0, 0.0,   1.0,
        n.b1, 0.0, -n.b1, -n.f1,
    );
    (a, Vector4::new(0.0, 0.0, 0.0, n.f2))
}

/// How a linear state-feedback design follows the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Feedforward {
    /// Track the nominal model's own state trajectory along xd and add the voltage that
    /// produces it (the tip angle y is the flat output of the 4-state model):
    /// ```text
    /// x_ref = [xd, ẋd, xd − ẍd/a1n, ẋd − x⃛d/a1n]
    /// V_ff  = (ẍd − x⁗d/a1n − b1n ẍd/a1n + F1n (ẋd − x⃛d/a1n)) / F2n
    /// Vm    = V_ff − K (x − x_ref)
    /// ```
    /// On the nominal plant without disturbance this tracks xd exactly; it uses the same
    /// nominal model and reference derivatives as the barrier ISMC (which also cancels the
    /// nominal dynamics and uses ẍd), so the comparison is between feedback laws, not between
    /// a feedforward and its absence. Default.
    #[default]
    ModelInverse,
    /// Regulate to the static equilibrium x_ref = [xd, 0, xd, 0] with no feedforward voltage:
    /// Vm = −K (x − x_ref). For this type-1 plant it is Franklin–Powell's N̄ scaling
    /// (N̄ = K [1 0 1 0]ᵀ); it lags a moving reference.
    Static,
}

/// The reference state and feedforward voltage of `ff` at the reference sample `r` (see
/// [`Feedforward`]). No allocation.
#[inline]
pub fn reference_state(ff: Feedforward, n: &Coefficients, r: &RefSample) -> (State, f64) {
    match ff {
        Feedforward::ModelInverse => {
            let x3 = r.xd - r.xd_ddot / n.a1;
            let x4 = r.xd_dot - r.xd_dddot / n.a1;
            let x4_dot = r.xd_ddot - r.xd_ddddot / n.a1;
            let vff = (x4_dot - n.b1 * r.xd_ddot / n.a1 + n.f1 * x4) / n.f2;
            (State::new(r.xd, r.xd_dot, x3, x4), vff)
        }
        Feedforward::Static => (State::new(r.xd, 0.0, r.xd, 0.0), 0.0),
    }
}

/// The full-state feedback both linear designs (LQR, pole placement) run on the single-stage
/// arm: Vm = V_ff − K (x − x_ref) (V), with K (V/rad, V s/rad) the design's gain and
/// (x_ref, V_ff) = [`reference_state`] of the reference sample `r` ([`Feedforward`]; the
/// derivation is in `docs/CONTROLLER.md`). `x` is the measured state [y, ẏ, θ, θ̇] (rad, rad/s).
#[inline]
pub fn state_feedback(
    k: &RowVector4<f64>,
    ff: Feedforward,
    nominal: &Coefficients,
    x: &[f64],
    r: &RefSample,
) -> f64 {
    let (xr, vff) = reference_state(ff, nominal, r);
    vff - (k * (super::stage0(x) - xr))[0]
}

/// How a linear design follows the reference, for [`crate::control::Description`].
pub fn describe_feedforward(ff: Feedforward) -> &'static str {
    match ff {
        Feedforward::ModelInverse => "with the nominal model's inverse along xd as reference feedforward (x_ref and V_ff)",
        Feedforward::Static => "regulating to the static reference state [xd, 0, xd, 0] (N̄ scaling, no feedforward voltage)",
    }
}

/// A gain row vector for reports, each entry to 4 significant digits.
pub fn describe_gain(k: &nalgebra::RowVector4<f64>) -> String {
    let f = crate::text::fmt_num;
    format!("[{}, {}, {}, {}]", f(k[0]), f(k[1]), f(k[2]), f(k[3]))
}

/// Eigenvalues of a real 4×4 matrix (nalgebra's real Schur form).
pub fn eigenvalues(m: &Matrix4<f64>) -> Vec<Complex<f64>> {
    m.complex_eigenvalues().iter().copied().collect()
}

/// The closed-loop matrix A − B K.
pub fn closed_loop(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    k: &nalgebra::RowVector4<f64>,
) -> Matrix4<f64> {
    a - b * k
}

/// Whether every eigenvalue of `m` has a real part below −1e-9·max(1, ‖m‖_F): strictly in the
/// open left half-plane, with a margin so that an eigenvalue at 0 computed as −1e-15 (the
/// free integrator of an undetectable design) does not pass.
pub fn is_hurwitz(m: &Matrix4<f64>) -> bool {
    let margin = 1e-9 * m.norm().max(1.0);
    eigenvalues(m).iter().all(|l| l.re < -margin)
}

/// Solves the Lyapunov equation Fᵀ X + X F + M = 0 for X (4×4) by the Kronecker form
/// (I ⊗ Fᵀ + Fᵀ ⊗ I) vec X = −vec M, a 16×16 LU solve with partial pivoting, then
/// symmetrises X (M symmetric ⇒ X symmetric). `None` if the system is singular (F has two
/// eigenvalues summing to zero, e.g. one on the imaginary axis).
pub fn lyapunov(f: &Matrix4<f64>, m: &Matrix4<f64>) -> Option<Matrix4<f64>> {
    let ft = f.transpose();
    let mut big = SMatrix::<f64, 16, 16>::zeros();
    // vec is column-major: vec(X)[i + 4 j] = X[(i, j)].
    // (Fᵀ X)[(i, j)] = Σ_k Fᵀ[(i, k)] X[(k, j)];  (X F)[(i, j)] = Σ_k X[(i, k)] F[(k, j)].
    for i in 0..4 {
        for j in 0..4 {
            let row = i + 4 * j;
            for k in 0..4 {
                big[(row, k + 4 * j)] += ft[(i, k)];
                big[(row, i + 4 * k)] += f[(k, j)];
            }
        }
    }
    let rhs = SVector::<f64, 16>::from_iterator(m.iter().map(|v| -v));
    let sol = big.lu().solve(&rhs)?;
    if !sol.iter().all(|v| v.is_finite()) {
        return None;
    }
    let x = Matrix4::from_iterator(sol.iter().copied());
    Some((x + x.transpose()) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;

    /// The model-inverse feedforward makes x_ref a solution of the nominal model driven by
    /// V_ff: d/dt x_ref = A x_ref + B V_ff, checked by central differences along the smoothed
    /// sine (h = 1e-5 s: truncation ~h²·|x⁽⁵⁾d|/a1n ≈ 1e-13, cancellation ~1e-16·|x|/h ≈ 1e-11;
    /// tolerance 1e-7 absolute on rates of order 0.1–10).
    #[test]
    fn model_inverse_reference_solves_the_nominal_model() {
        let n = ArmParams::paper().coefficients();
        let (a, b) = nominal_ab(&n);
        let r = crate::reference::Reference::Sine {
            amplitude: 0.61,
            freq_hz: 0.1,
            phase: 0.0,
            onset: 1.0,
        };
        let h = 1e-5;
        for t in [0.3, 0.7, 2.0, 7.7] {
            let (x, v) = reference_state(Feedforward::ModelInverse, &n, &r.sample(t));
            let (xp, _) = reference_state(Feedforward::ModelInverse, &n, &r.sample(t + h));
            let (xm, _) = reference_state(Feedforward::ModelInverse, &n, &r.sample(t - h));
            let fd = (xp - xm) / (2.0 * h);
            let model = a * x + b * v;
            assert!(
                (fd - model).amax() < 1e-7,
                "t = {t}: fd {fd:?} vs model {model:?}"
            );
        }
    }

    /// Lyapunov solve: residual of Fᵀ X + X F + M at round-off for a stable F (1e-12 relative
    /// to ‖M‖: the 16×16 LU's backward error times a modest condition number).
    #[test]
    fn lyapunov_residual_is_round_off() {
        #[rustfmt::skip]
        let f = Matrix4::new(-1.0, 2.0, 0.0, 0.3, 0.0, -3.0, 1.0, 0.0, 0.5, 0.0, -2.0, 1.0, 0.0, 0.1, 0.0, -4.0);
        let m = Matrix4::from_diagonal(&Vector4::new(1.0, 2.0, 3.0, 4.0));
        let x = lyapunov(&f, &m).unwrap();
        let res = f.transpose() * x + x * f + m;
        assert!(res.norm() < 1e-12 * m.norm(), "{res}");
    }
}
