//! Pole-placement state feedback on the nominal 4-state model by Ackermann's formula, with
//! reference feedforward (Quanser courseware style).
//!
//! # The law
//! ```text
//! Vm = V_ff(r) − K (x − x_ref(r))
//! K  = [0 0 0 1] 𝒞⁻¹ φ(A),   𝒞 = [B  AB  A²B  A³B],
//! φ(s) = (s² + 2ζωn s + ωn²)(s − p3)(s − p4)
//! ```
//! x = [y, ẏ, θ, θ̇] (rad, rad/s), Vm in V, (A, B) the nominal model of [`super::linear`];
//! x_ref, V_ff per [`Feedforward`] (default: the nominal model's inverse along xd). Ackermann's
//! formula: Ackermann (1972); Franklin, Powell & Emami-Naeini, *Feedback Control of Dynamic
//! Systems*, §7.5. The paper's state-feedback baseline is Dharavath & Ohri \[20\].
//!
//! # Default poles (the source of the tuning)
//! ζ = 0.6, ωn = 20 rad/s for the dominant pair and p3 = −30, p4 = −40 s⁻¹: the Quanser Rotary
//! Flexible Joint courseware's state-feedback specification (dominant pair from a settling
//! time/overshoot requirement, the two extra poles real and faster). Not re-tuned per
//! scenario.

use nalgebra::{Complex, Matrix4, RowVector4, Vector4};
use serde::{Deserialize, Serialize};

use super::linear::{self, Feedforward};
use super::{Controller, Description, Eval};
use crate::error::{Error, Result};
use crate::model::Coefficients;
use crate::reference::RefSample;

/// The requested closed-loop poles.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoleSpec {
    /// ζ of the dominant pair, in (0, 1]. Default 0.6.
    pub zeta: f64,
    /// ωn of the dominant pair, rad/s (> 0). Default 20.
    pub omega_n: f64,
    /// The two extra real poles, s⁻¹ (each < 0). Default [−30, −40].
    pub extra_poles: [f64; 2],
}

impl Default for PoleSpec {
    fn default() -> Self {
        PoleSpec {
            zeta: 0.6,
            omega_n: 20.0,
            extra_poles: [-30.0, -40.0],
        }
    }
}

impl PoleSpec {
    /// The four poles: −ζωn ± jωn√(1 − ζ²), p3, p4.
    pub fn poles(&self) -> [Complex<f64>; 4] {
        let re = -self.zeta * self.omega_n;
        let im = self.omega_n * (1.0 - self.zeta * self.zeta).max(0.0).sqrt();
        [
            Complex::new(re, im),
            Complex::new(re, -im),
            self.extra_poles[0].into(),
            self.extra_poles[1].into(),
        ]
    }

    /// Checks the ranges (messages name the field).
    pub fn validate(&self) -> std::result::Result<(), (String, String)> {
        if !(self.zeta.is_finite() && self.zeta > 0.0 && self.zeta <= 1.0) {
            return Err(("zeta".into(), format!("{}: must lie in (0, 1]", self.zeta)));
        }
        if !(self.omega_n.is_finite() && self.omega_n > 0.0) {
            return Err((
                "omega_n".into(),
                format!("{}: must be a finite number > 0 (rad/s)", self.omega_n),
            ));
        }
        for (i, p) in self.extra_poles.iter().enumerate() {
            if !(p.is_finite() && *p < 0.0) {
                return Err((
                    format!("extra_poles[{i}]"),
                    format!("{p}: must be a finite number < 0 (s⁻¹, a stable real pole)"),
                ));
            }
        }
        Ok(())
    }
}

/// Coefficients [c0, c1, c2, c3] of the monic φ(s) = s⁴ + c3 s³ + c2 s² + c1 s + c0 with the
/// given roots (complex roots must come in conjugate pairs). `None` if the product is not
/// real (imaginary parts above 1e-9 relative).
pub fn char_poly(roots: &[Complex<f64>; 4]) -> Option<[f64; 4]> {
    // Multiply (s − r) factors: coefficients low → high, leading 1 implied at the end.
    let mut c = [
        Complex::new(1.0, 0.0),
        Complex::new(0.0, 0.0),
        Complex::new(0.0, 0.0),
        Complex::new(0.0, 0.0),
        Complex::new(0.0, 0.0),
    ];
    for (deg, r) in roots.iter().enumerate() {
        // c(s) ← c(s)·(s − r); c currently has degree `deg`.
        for i in (0..=deg + 1).rev() {
            let shifted = if i > 0 {
                c[i - 1]
            } else {
                Complex::new(0.0, 0.0)
            };
            let keep = if i <= deg {
                c[i]
            } else {
                Complex::new(0.0, 0.0)
            };
            c[i] = shifted - keep * r;
        }
    }
    let scale = c.iter().map(|v| v.norm()).fold(0.0, f64::max);
    if c.iter().any(|v| v.im.abs() > 1e-9 * scale) {
        return None;
    }
    Some([c[0].re, c[1].re, c[2].re, c[3].re])
}

/// Ackermann's formula K = [0 0 0 1] 𝒞⁻¹ φ(A) for the monic φ with coefficients
/// [c0, c1, c2, c3] (see [`char_poly`]). `None` if 𝒞 is singular (not controllable).
pub fn ackermann(a: &Matrix4<f64>, b: &Vector4<f64>, poly: &[f64; 4]) -> Option<RowVector4<f64>> {
    let ab = a * b;
    let a2b = a * ab;
    let a3b = a * a2b;
    let ctrb = Matrix4::from_columns(&[*b, ab, a2b, a3b]);
    let inv = ctrb.try_inverse()?;
    let a2 = a * a;
    let a3 = a2 * a;
    let a4 = a3 * a;
    let phi = a4 + a3 * poly[3] + a2 * poly[2] + a * poly[1] + Matrix4::identity() * poly[0];
    let k = inv.row(3) * phi;
    k.iter().all(|v| v.is_finite()).then_some(k)
}

/// Pole-placement state feedback with reference feedforward (module doc).
#[derive(Clone, Debug)]
pub struct PolePlacement {
    pub poles: PoleSpec,
    pub feedforward: Feedforward,
    /// The controller's nominal model.
    pub nominal: Coefficients,
    /// The state-feedback gain K (V/rad, V s/rad).
    pub k: RowVector4<f64>,
}

impl PolePlacement {
    pub fn new(poles: PoleSpec, nominal: Coefficients, feedforward: Feedforward) -> Result<Self> {
        poles
            .validate()
            .map_err(|(f, m)| Error::Usage(format!("{f}: {m}")))?;
        let (a, b) = linear::nominal_ab(&nominal);
        let poly = char_poly(&poles.poles()).ok_or_else(|| {
            Error::Usage("the requested poles do not form a real polynomial".into())
        })?;
        let k = ackermann(&a, &b, &poly).ok_or_else(|| {
            Error::Usage("the nominal model is not controllable (Ackermann failed)".into())
        })?;
        Ok(PolePlacement {
            poles,
            feedforward,
            nominal,
            k,
        })
    }
}

impl PolePlacement {
    fn description(&self) -> Description {
        let p = &self.poles;
        Description {
            law: format!("state feedback by Ackermann's formula on the nominal model, Vm = V_ff − K(x − x_ref), {}", linear::describe_feedforward(self.feedforward)),
            tuning: format!(
                "ζ = {}, ωn = {} rad/s, extra poles {} and {} s⁻¹ ({}: the Quanser courseware specification); K = {}",
                p.zeta,
                p.omega_n,
                p.extra_poles[0],
                p.extra_poles[1],
                super::defaults_word(*p == PoleSpec::default() && self.feedforward == Feedforward::default()),
                linear::describe_gain(&self.k)
            ),
        }
    }
}

impl Controller for PolePlacement {
    fn name(&self) -> String {
        "pole_placement".into()
    }

    fn describe(&self) -> Description {
        self.description()
    }

    #[inline]
    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], _z: &[f64], out: &mut Eval) {
        out.stages[0].u =
            linear::state_feedback(&self.k, self.feedforward, &self.nominal, x, &r[0]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;

    /// The closed-loop eigenvalues of A − B K equal the requested poles: each requested pole
    /// has an eigenvalue within 1e-8 relative. Simple eigenvalues of this 4×4 closed loop are
    /// computed to ~1e-13 relative; Ackermann's 𝒞⁻¹ (condition number ~1e5 here) multiplies the
    /// round-off in K, so 1e-8 leaves margin and is still 6 orders below any real error.
    #[test]
    fn pole_placement_poles_match_the_requested_ones() {
        let n = ArmParams::paper().coefficients();
        let (a, b) = linear::nominal_ab(&n);
        for spec in [
            PoleSpec::default(),
            PoleSpec {
                zeta: 0.9,
                omega_n: 8.0,
                extra_poles: [-15.0, -50.0],
            },
            PoleSpec {
                zeta: 0.3,
                omega_n: 40.0,
                extra_poles: [-5.0, -60.0],
            },
        ] {
            let pp = PolePlacement::new(spec, n, Feedforward::ModelInverse).unwrap();
            let eig = linear::eigenvalues(&(a - b * pp.k));
            for want in spec.poles() {
                let err = eig
                    .iter()
                    .map(|l| (l - want).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    err < 1e-8 * want.norm(),
                    "{spec:?}: pole {want} missed by {err:e} (eigenvalues {eig:?})"
                );
            }
        }
    }

    /// Repeated poles (ζ = 1, or an extra pole on the dominant one) are placed too, but a double
    /// eigenvalue is only computed to ~√ε ≈ 1e-8·|λ| (its sensitivity is unbounded), so here the
    /// check is on the characteristic polynomial: det(sI − (A − BK)) = φ(s) at five points
    /// (which fix a monic quartic), to 1e-9 relative to Σ|cᵢ||s|ⁱ (round-off in det and K).
    #[test]
    fn pole_placement_with_repeated_poles_has_the_requested_polynomial() {
        let n = ArmParams::paper().coefficients();
        let (a, b) = linear::nominal_ab(&n);
        let spec = PoleSpec {
            zeta: 1.0,
            omega_n: 12.0,
            extra_poles: [-12.0, -30.0],
        };
        let pp = PolePlacement::new(spec, n, Feedforward::ModelInverse).unwrap();
        let acl = a - b * pp.k;
        let c = char_poly(&spec.poles()).unwrap();
        for s in [0.0, 1.0, -7.0, 10.0, 25.0] {
            let det = (Matrix4::identity() * s - acl).determinant();
            let phi = s.powi(4) + c[3] * s.powi(3) + c[2] * s * s + c[1] * s + c[0];
            let scale = s.abs().powi(4)
                + c[3].abs() * s.abs().powi(3)
                + c[2].abs() * s * s
                + c[1].abs() * s.abs()
                + c[0].abs();
            assert!(
                (det - phi).abs() < 1e-9 * scale,
                "s = {s}: det {det} vs φ {phi}"
            );
        }
    }

    /// char_poly multiplies out known factors: (s+1)(s+2)(s+3)(s+4) = s⁴ + 10 s³ + 35 s² + 50 s + 24
    /// (exact in floating point: small integers).
    #[test]
    fn char_poly_of_known_roots() {
        let p = char_poly(&[(-1.0).into(), (-2.0).into(), (-3.0).into(), (-4.0).into()]).unwrap();
        assert_eq!(p, [24.0, 50.0, 35.0, 10.0]);
        assert!(char_poly(&[
            Complex::new(-1.0, 1.0),
            (-1.0).into(),
            (-2.0).into(),
            (-3.0).into()
        ])
        .is_none());
    }

    /// Bad pole specifications name the field.
    #[test]
    fn invalid_pole_specs_are_rejected() {
        let n = ArmParams::paper().coefficients();
        let e = PolePlacement::new(
            PoleSpec {
                extra_poles: [-30.0, 5.0],
                ..Default::default()
            },
            n,
            Feedforward::Static,
        )
        .unwrap_err();
        assert!(e.to_string().contains("extra_poles[1]"), "{e}");
        assert!(PolePlacement::new(
            PoleSpec {
                zeta: 0.0,
                ..Default::default()
            },
            n,
            Feedforward::Static
        )
        .is_err());
    }
}
