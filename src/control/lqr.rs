//! Full-state LQR on the nominal 4-state model, with reference feedforward, and the
//! continuous algebraic Riccati equation (CARE) solver it needs.
//!
//! # The law
//! ```text
//! Vm = V_ff(r) − K (x − x_ref(r)),   K = R⁻¹ Bᵀ P,
//! Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q = 0   (P = Pᵀ ≥ 0, A − B K Hurwitz)
//! ```
//! x = [y, ẏ, θ, θ̇] (rad, rad/s), Vm in V, (A, B) the nominal model of
//! [`super::linear`], Q = diag(q) in V²/(unit of x_i)², R = r (dimensionless: V²/V²), so K is in
//! V/rad and V s/rad. x_ref, V_ff per [`Feedforward`] (default: the nominal model's inverse
//! along xd). Source: Anderson & Moore, *Optimal Control: Linear Quadratic Methods* (1990);
//! the paper's LQR baseline is Dharavath & Ohri \[20\].
//!
//! # The solver: Newton–Kleinman
//! Kleinman (IEEE TAC 13, 1968): from a stabilising K₀, iterate
//! ```text
//! (A − B Kₖ)ᵀ Pₖ + Pₖ (A − B Kₖ) + Q + Kₖᵀ R Kₖ = 0,    Kₖ₊₁ = R⁻¹ Bᵀ Pₖ
//! ```
//! Each step is a Lyapunov solve (16×16 Kronecker form, [`super::linear::lyapunov`]). For
//! (A, B) stabilisable and (Q^½, A) detectable, every Kₖ is stabilising, Pₖ decreases
//! monotonically to the stabilising solution and converges quadratically. The plant has a
//! pole at 0 (the hub angle integrates), so K₀ = 0 does not stabilise: K₀ comes from
//! Ackermann's formula placing the poles at −10, −20, −30, −40 s⁻¹ (any stabilising gain
//! works; this one is well inside the controllable range). A final check rejects a result
//! whose closed loop is not Hurwitz (Q not detectable) or whose residual is not small.
//!
//! # Default tuning (tuned once, for a stated bandwidth)
//! Q = diag(q_y, 0, 0, 0) (tip angle only; the symmetric-root-locus design on the tip), R = 1,
//! with q_y = 232 V²/rad² chosen so that the slowest closed-loop pole has |λ| = 20 rad/s, the
//! natural frequency of the Quanser courseware's pole-placement design ([`super::pole_placement`]):
//! both linear baselines get the same bandwidth and differ only in where the design puts the
//! poles. A test recomputes the slowest pole from the default weights.

use nalgebra::{Matrix4, RowVector4, Vector4};
use serde::{Deserialize, Serialize};

use super::linear::{self, Feedforward};
use super::pole_placement::{ackermann, char_poly};
use super::{Controller, Description, Eval};
use crate::error::{Error, Result};
use crate::model::Coefficients;
use crate::reference::RefSample;

/// Weights of the quadratic cost ∫ (x̃ᵀ Q x̃ + r ṽ²) dt, x̃ = x − x_ref, ṽ = Vm − V_ff.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LqrWeights {
    /// Diagonal of Q on [y, ẏ, θ, θ̇]: V²/rad², V² s²/rad², V²/rad², V² s²/rad². Each ≥ 0.
    /// Default [232, 0, 0, 0] (module doc: slowest closed-loop pole at 20 rad/s).
    pub q: [f64; 4],
    /// R (> 0), on Vm in V. Default 1.
    pub r: f64,
}

impl Default for LqrWeights {
    fn default() -> Self {
        LqrWeights {
            q: [232.0, 0.0, 0.0, 0.0],
            r: 1.0,
        }
    }
}

/// The stabilising solution of the CARE and what it took.
#[derive(Clone, Debug)]
pub struct CareSolution {
    /// P = Pᵀ ≥ 0.
    pub p: Matrix4<f64>,
    /// K = R⁻¹ Bᵀ P.
    pub k: RowVector4<f64>,
    /// Newton–Kleinman iterations used.
    pub iterations: usize,
    /// ‖Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q‖_F divided by the sum of the Frobenius norms of the
    /// four terms (a scale-free residual: round-off is a small multiple of 1e-16).
    pub relative_residual: f64,
}

/// The CARE residual Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q and its relative size (see
/// [`CareSolution::relative_residual`]).
pub fn care_residual(
    a: &Matrix4<f64>,
    b: &Vector4<f64>,
    q: &Matrix4<f64>,
    r: f64,
    p: &Matrix4<f64>,
) -> (Matrix4<f64>, f64) {
    let t1 = a.transpose() * p;
    let t2 = p * a;
    let t3 = p * b * b.transpose() * p / r;
    let res = t1 + t2 - t3 + q;
    let scale = t1.norm() + t2.norm() + t3.norm() + q.norm();
    (
        res,
        if scale > 0.0 {
            res.norm() / scale
        } else {
            res.norm()
        },
    )
}

/// Solves the CARE for the stabilising P by Newton–Kleinman (module doc). Errors: weights that
/// are invalid or leave the model undetectable (the iterate loses stability, or the result does
/// not stabilise) are `Error::Usage` (bad input, put in context by the caller); an iteration
/// that does not converge is `Error::Failed` (a run-time failure).
pub fn care(a: &Matrix4<f64>, b: &Vector4<f64>, q_diag: &[f64; 4], r: f64) -> Result<CareSolution> {
    if !(r.is_finite() && r > 0.0) {
        return Err(Error::Usage(format!(
            "r = {r}: must be a finite number > 0"
        )));
    }
    if let Some(v) = q_diag.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
        return Err(Error::Usage(format!(
            "q contains {v}: every entry must be a finite number ≥ 0"
        )));
    }
    let q = Matrix4::from_diagonal(&Vector4::from_column_slice(q_diag));
    let poly = char_poly(&[
        (-10.0).into(),
        (-20.0).into(),
        (-30.0).into(),
        (-40.0).into(),
    ])
    .expect("real poles");
    let mut k = ackermann(a, b, &poly).ok_or_else(|| {
        Error::Usage("the nominal model is not controllable (Ackermann failed)".into())
    })?;
    let mut p_prev: Option<Matrix4<f64>> = None;
    const MAX_ITER: usize = 60;
    for it in 1..=MAX_ITER {
        let ak = a - b * k;
        let m = q + k.transpose() * k * r;
        let p = linear::lyapunov(&ak, &m)
            .ok_or_else(|| Error::Usage(format!(
                "Newton–Kleinman step {it}: singular Lyapunov equation (the iterate lost stability); Q must weight the tip angle y (q[0] > 0) so that (Q^½, A) is detectable"
            )))?;
        k = b.transpose() * p / r;
        let converged = p_prev.is_some_and(|pp| (p - pp).norm() <= 1e-14 * p.norm().max(1e-300));
        p_prev = Some(p);
        if converged || it == MAX_ITER {
            let (_, rel) = care_residual(a, b, &q, r, &p);
            let acl = a - b * k;
            if !linear::is_hurwitz(&acl) {
                return Err(Error::Usage(
                    "the Riccati solution does not stabilise the model: Q must weight the tip angle y (q[0] > 0) so that (Q^½, A) is detectable"
                        .into(),
                ));
            }
            if !(rel < 1e-9) {
                return Err(Error::Failed(format!("Newton–Kleinman did not converge in {it} iterations (relative residual {rel:e})")));
            }
            return Ok(CareSolution {
                p,
                k,
                iterations: it,
                relative_residual: rel,
            });
        }
    }
    unreachable!("the loop returns at MAX_ITER")
}

/// Full-state LQR with reference feedforward (module doc).
#[derive(Clone, Debug)]
pub struct Lqr {
    pub weights: LqrWeights,
    pub feedforward: Feedforward,
    /// The controller's nominal model.
    pub nominal: Coefficients,
    /// The solved design.
    pub design: CareSolution,
}

impl Lqr {
    /// Solves the design for `weights` on the nominal model.
    pub fn new(
        weights: LqrWeights,
        nominal: Coefficients,
        feedforward: Feedforward,
    ) -> Result<Self> {
        let (a, b) = linear::nominal_ab(&nominal);
        let design = care(&a, &b, &weights.q, weights.r)?;
        Ok(Lqr {
            weights,
            feedforward,
            nominal,
            design,
        })
    }

    /// The state-feedback gain K (V/rad, V s/rad).
    pub fn gain(&self) -> RowVector4<f64> {
        self.design.k
    }

    fn description(&self) -> Description {
        Description {
            law: format!("full-state LQR on the nominal 4-state model (CARE by Newton–Kleinman), Vm = V_ff − K(x − x_ref), {}", linear::describe_feedforward(self.feedforward)),
            tuning: format!(
                "Q = diag({}), R = {} ({}): tip angle weighted alone, q_y chosen once so that the slowest closed-loop pole is at 20 rad/s (the pole-placement ωn); K = {} V/rad, V s/rad",
                self.weights.q.map(|v| v.to_string()).join(", "),
                self.weights.r,
                super::defaults_word(self.weights == LqrWeights::default() && self.feedforward == Feedforward::default()),
                linear::describe_gain(&self.gain())
            ),
        }
    }
}

impl Controller for Lqr {
    fn name(&self) -> String {
        "lqr".into()
    }

    fn describe(&self) -> Description {
        self.description()
    }

    #[inline]
    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], _z: &[f64], out: &mut Eval) {
        out.stages[0].u =
            linear::state_feedback(&self.design.k, self.feedforward, &self.nominal, x, &r[0]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;

    /// The default weights and two others: velocity and hub weights, and a tip weight alone
    /// with expensive control.
    fn test_weights() -> [LqrWeights; 3] {
        [
            LqrWeights::default(),
            LqrWeights {
                q: [500.0, 1.0, 20.0, 0.1],
                r: 0.3,
            },
            LqrWeights {
                q: [1.0, 0.0, 0.0, 0.0],
                r: 10.0,
            },
        ]
    }

    fn design(w: LqrWeights) -> (Matrix4<f64>, Vector4<f64>, CareSolution) {
        let n = ArmParams::paper().coefficients();
        let (a, b) = linear::nominal_ab(&n);
        let s = care(&a, &b, &w.q, w.r).unwrap();
        (a, b, s)
    }

    /// The CARE residual of the default design is at round-off: relative residual (residual
    /// norm over the sum of the four terms' norms) < 1e-12. P's entries span ~6 orders of
    /// magnitude and the 16×16 Lyapunov solve loses a few digits to its condition number, so a
    /// few 1e-14 are expected; 1e-12 leaves margin yet fails for any algebraic mistake (which
    /// gives O(1)).
    #[test]
    fn riccati_residual_is_round_off() {
        for w in test_weights() {
            let (a, b, s) = design(w);
            let q = Matrix4::from_diagonal(&Vector4::from_column_slice(&w.q));
            let (res, rel) = care_residual(&a, &b, &q, w.r, &s.p);
            assert!(
                rel < 1e-12,
                "{w:?}: relative residual {rel:e}, residual {res}"
            );
            // P symmetric positive semi-definite (symmetric by construction; eigenvalues ≥ −1e-9‖P‖).
            let eig = s.p.symmetric_eigenvalues();
            assert!(
                eig.iter().all(|&l| l > -1e-9 * s.p.norm()),
                "P eigenvalues {eig}"
            );
            assert!(
                s.iterations < 30,
                "Newton–Kleinman took {} iterations",
                s.iterations
            );
        }
    }

    /// The closed loop A − B K has every eigenvalue in the open left half-plane (strictly:
    /// Re λ < −0.1 s⁻¹, far from round-off), for the default and other weights.
    #[test]
    fn lqr_closed_loop_is_hurwitz() {
        for w in test_weights() {
            let (a, b, s) = design(w);
            let eig = linear::eigenvalues(&(a - b * s.k));
            assert!(
                eig.iter().all(|l| l.re < -0.1),
                "{w:?}: eigenvalues {eig:?}"
            );
        }
    }

    /// Pins the default tuning rule: the slowest closed-loop pole of the default weights has
    /// |λ| = 20 rad/s (the pole-placement design's ωn) to within 1 % (q_y = 232 is a rounded
    /// value).
    #[test]
    fn default_lqr_weights_give_a_20_rad_per_s_slowest_pole() {
        let (a, b, s) = design(LqrWeights::default());
        let slowest = linear::eigenvalues(&(a - b * s.k))
            .iter()
            .map(|l| l.norm())
            .fold(f64::INFINITY, f64::min);
        assert!((slowest - 20.0).abs() < 0.2, "slowest |λ| = {slowest}");
    }

    /// Weights that leave the tip angle unweighted make (Q^½, A) undetectable (the free
    /// integrator is unobserved): rejected with a message naming the fix, never a panic.
    #[test]
    fn undetectable_weights_are_rejected() {
        let n = ArmParams::paper().coefficients();
        let (a, b) = linear::nominal_ab(&n);
        let e = care(&a, &b, &[0.0, 0.0, 0.0, 1.0], 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("q[0]"), "{e}");
        assert!(care(&a, &b, &[1.0, 0.0, 0.0, 0.0], 0.0).is_err());
        assert!(care(&a, &b, &[f64::NAN, 0.0, 0.0, 0.0], 1.0).is_err());
    }
}
