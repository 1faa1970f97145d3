//! The paper's analytic 4-state model (paper Eq. 9, `docs/MODEL.md` §3), integrated with classical RK4.

use super::{OdePlant, Plant, State};
use crate::error::Result;
use crate::model::{Coefficients, Disturbance};
use crate::numerics::{rk4_step, TimeMemo};

/// The 4-state model with the *true* coefficients of the simulated arm:
/// ```text
/// ẋ1 = x2
/// ẋ2 = a1 (x1 − x3 − α0) − dℓ (x2 − x4) + TL(t)
/// ẋ3 = x4
/// ẋ4 = b1 (x1 − x3 − α0) + dh (x2 − x4) − F1 x4 + F2 Vm
/// ```
/// (x = [y, ẏ, θ, θ̇] in rad, rad/s; Vm in V; TL(t) = A sin(ω t + φ) in rad/s², [`Disturbance`];
/// coefficients in [`Coefficients`]). With Coulomb friction on the motor joint
/// ([`AnalyticPlant::with_coulomb`]) the last row gains −(Fc/Jeq) tanh(x4/ωs) (rad/s²,
/// [`crate::model::CoulombFriction`]). Each call to [`Plant::advance`] takes `substeps` classical
/// RK4 steps ([`rk4_step`]) of [`OdePlant::derivative`] with Vm held and TL evaluated at the RK4
/// stage times (once for the two middle stages, which share t + h/2); the global error is
/// O(h⁴), h = dt/substeps.
#[derive(Clone, Debug)]
pub struct AnalyticPlant {
    coeff: Coefficients,
    disturbance: Disturbance,
    substeps: u32,
    /// Fc/Jeq (rad/s²) and ωs (rad/s) of the motor joint's Coulomb friction; Fc/Jeq = 0: none.
    coulomb: (f64, f64),
    x: State,
    /// TL at the last time [`AnalyticPlant::rate`] asked for it.
    tl_memo: TimeMemo<f64>,
}

impl AnalyticPlant {
    /// A plant at rest at x = 0. `substeps` ≥ 1 RK4 steps per call to `advance`.
    pub fn new(coeff: Coefficients, disturbance: Disturbance, substeps: u32) -> Self {
        AnalyticPlant {
            coeff,
            disturbance,
            substeps: substeps.max(1),
            coulomb: (0.0, 1.0),
            x: State::zeros(),
            tl_memo: TimeMemo::new(),
        }
    }

    /// The plant with Coulomb friction `f` on the motor joint, whose inertia is `jeq` (kg m²):
    /// the deceleration −(Fc/Jeq) tanh(θ̇/ωs). Without friction (Fc = 0) nothing changes.
    pub fn with_coulomb(mut self, f: crate::model::CoulombFriction, jeq: f64) -> Self {
        self.coulomb = (f.torque / jeq, f.velocity_scale);
        self
    }

    /// The true coefficients this plant integrates.
    pub fn coefficients(&self) -> &Coefficients {
        &self.coeff
    }

    /// The disturbance TL(t) this plant applies (rad/s²).
    pub fn disturbance(&self) -> &Disturbance {
        &self.disturbance
    }

    /// ẋ = f(t, x, Vm) of the 4-state model (see the type's doc).
    #[inline]
    pub fn derivative(&self, t: f64, x: &State, vm: f64) -> State {
        self.derivative_with_tl(x, vm, self.disturbance.accel(t))
    }

    /// ẋ = f(x, Vm, TL) with the disturbance acceleration TL (rad/s²) given, so that RK4 stages
    /// at the same time share one evaluation of it.
    #[inline]
    pub fn derivative_with_tl(&self, x: &State, vm: f64, tl: f64) -> State {
        let c = &self.coeff;
        let alpha = x[0] - x[2] - c.rest;
        let alpha_dot = x[1] - x[3];
        let mut d = State::new(
            x[1],
            c.a1 * alpha - c.df_link * alpha_dot + tl,
            x[3],
            c.b1 * alpha + c.df_hub * alpha_dot - c.f1 * x[3] + c.f2 * vm,
        );
        let (fc, ws) = self.coulomb;
        if fc != 0.0 {
            d[3] -= fc * (x[3] / ws).tanh();
        }
        d
    }

    /// ẋ = f(t, x, Vm) with TL(t) memoised over consecutive calls at the same t (the two middle
    /// RK4 stages): the right-hand side both [`Plant::advance`] and [`OdePlant::derivative`]
    /// integrate.
    #[inline]
    fn rate(&mut self, t: f64, x: &State, vm: f64) -> State {
        let d = self.disturbance;
        let tl = self.tl_memo.get(t, |t| d.accel(t));
        self.derivative_with_tl(x, vm, tl)
    }
}

impl Plant for AnalyticPlant {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn n_stages(&self) -> usize {
        1
    }

    fn reset(&mut self, x0: &[f64]) -> Result<()> {
        self.x = State::from_column_slice(&x0[..4]);
        Ok(())
    }

    fn state(&self) -> &[f64] {
        self.x.as_slice()
    }

    fn advance(&mut self, t0: f64, dt: f64, u: &[f64]) -> Result<()> {
        let vm = u[0];
        let h = dt / self.substeps as f64;
        for i in 0..self.substeps {
            let (t, x) = (t0 + i as f64 * h, self.x);
            self.x = rk4_step(t, &x, h, |t, x| self.rate(t, x, vm));
        }
        Ok(())
    }
}

impl OdePlant for AnalyticPlant {
    #[inline(always)]
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        let xs: &[f64; 4] = x[..4].try_into().expect("4 states");
        let dx: &mut [f64; 4] = (&mut dx[..4]).try_into().expect("4 rates");
        *dx = self.rate(t, &State::from(*xs), u[0]).into();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;
    use nalgebra::{Matrix4, Vector4};

    fn system() -> (Matrix4<f64>, Vector4<f64>) {
        let c = ArmParams::paper().coefficients();
        #[rustfmt::skip]
        let a = Matrix4::new(
            0.0,   1.0, 0.0,   0.0,
            c.a1,  0.0, -c.a1, 0.0,
            0.0,   0.0, 0.0,   1.0,
            c.b1,  0.0, -c.b1, -c.f1,
        );
        (a, Vector4::new(0.0, 0.0, 0.0, c.f2))
    }

    /// The paper's coefficients with a rest angle α0 (rad) and flex damping dℓ, dh (1/s), all
    /// zero in the paper, so that every entry of A and the constant forcing are exercised.
    fn with_rest_and_damping(rest: f64, df_link: f64, df_hub: f64) -> Coefficients {
        Coefficients {
            rest,
            df_link,
            df_hub,
            ..ArmParams::paper().coefficients()
        }
    }

    /// `advance` is classical RK4 of the type's equations with TL(t) = A sin(ω t + φ) at the
    /// stage times, the reference written out here term by term from the type's doc (an
    /// evaluation independent of `derivative_with_tl`): every call of a sequence with resets,
    /// a clone restarted at another tick, dt changes at t0 ≠ 0 and back, an off-tick t0, an
    /// accumulated t += dt, substeps 1 and 3, with and without Coulomb friction. Tolerance
    /// 1e-9 of the step's increment |x⁺ − x|: the two sides may group the sums differently (a
    /// few ulp of x, ~1e-12 of an increment here), while TL at a stage time off by h/2 moves
    /// the increment by ≥ 1e-7 of itself (A ω h/2 with ω = 630 rad/s), and a missing or wrong
    /// term by far more.
    #[test]
    fn advance_is_rk4_of_the_derivative_on_every_path() {
        let c = with_rest_and_damping(0.01, 2.0, 1.0);
        let d = Disturbance {
            amplitude: 0.35,
            omega: 630.0,
            phase: 0.2,
        };
        let friction = crate::model::CoulombFriction {
            torque: 0.02,
            velocity_scale: 0.5,
        };
        let x0 = [0.1, -0.3, 0.05, 0.4];
        for substeps in [1, 3] {
            for coulomb in [false, true] {
                let mut p = AnalyticPlant::new(c, d, substeps);
                if coulomb {
                    p = p.with_coulomb(friction, 0.0018);
                }
                let check = |p: &mut AnalyticPlant, t0: f64, dt: f64, vm: f64| {
                    let x = State::from_column_slice(p.state());
                    let h = dt / substeps as f64;
                    let mut want = x;
                    for i in 0..substeps {
                        let t = t0 + i as f64 * h;
                        want = rk4_step(t, &want, h, |t, x| {
                            let (al, ald) = (x[0] - x[2] - c.rest, x[1] - x[3]);
                            let tl = d.amplitude * (d.omega * t + d.phase).sin();
                            let fr = if coulomb {
                                friction.torque / 0.0018 * (x[3] / friction.velocity_scale).tanh()
                            } else {
                                0.0
                            };
                            State::new(
                                x[1],
                                c.a1 * al - c.df_link * ald + tl,
                                x[3],
                                c.b1 * al + c.df_hub * ald - c.f1 * x[3] + c.f2 * vm - fr,
                            )
                        });
                    }
                    p.advance(t0, dt, &[vm]).unwrap();
                    let got = State::from_column_slice(p.state());
                    let inc = (want - x).amax();
                    assert!(
                        (got - want).amax() <= 1e-9 * inc,
                        "substeps {substeps}, Coulomb {coulomb}, t0 = {t0}, dt = {dt}: {got:?} vs {want:?}"
                    );
                };
                let dt = 1e-4;
                p.reset(&x0).unwrap();
                for k in 0..300u64 {
                    check(&mut p, k as f64 * dt, dt, (k as f64 * 0.01).sin());
                }
                // A clone restarted at another tick, then a reset and a rerun from 0.
                let mut q = p.clone();
                for k in 1000..1050u64 {
                    check(&mut q, k as f64 * dt, dt, 0.5);
                }
                p.reset(&x0).unwrap();
                for k in 0..50u64 {
                    check(&mut p, k as f64 * dt, dt, -0.5);
                }
                // Another dt at t0 ≠ 0 and back; an off-grid t0; an accumulated clock.
                for k in 20..40u64 {
                    check(&mut p, k as f64 * 2.5e-4, 2.5e-4, 1.0);
                }
                for k in 100..120u64 {
                    check(&mut p, k as f64 * dt, dt, 1.0);
                }
                check(&mut p, 0.012_345, dt, 1.0);
                let mut t = 0.0;
                for _ in 0..100 {
                    check(&mut p, t, dt, 0.3);
                    t += dt;
                }
            }
        }
    }

    /// Exact solution of ẋ = A x + B u with u held, from the augmented matrix exponential
    /// exp([[A, B], [0, 0]] h), computed by scaling and squaring with a 30-term Taylor series
    /// (an independent method: no RK4 involved).
    fn exact(x0: &Vector4<f64>, u: f64, h: f64) -> Vector4<f64> {
        let (a, b) = system();
        let mut m = nalgebra::SMatrix::<f64, 5, 5>::zeros();
        m.fixed_view_mut::<4, 4>(0, 0).copy_from(&a);
        m.fixed_view_mut::<4, 1>(0, 4).copy_from(&b);
        let squarings = 12;
        let ms = m * (h / f64::powi(2.0, squarings));
        let mut e = nalgebra::SMatrix::<f64, 5, 5>::identity();
        let mut term = e;
        for k in 1..30 {
            term = term * ms / k as f64;
            e += term;
        }
        for _ in 0..squarings {
            e = e * e;
        }
        let z = e * nalgebra::Vector5::new(x0[0], x0[1], x0[2], x0[3], u);
        Vector4::new(z[0], z[1], z[2], z[3])
    }

    /// RK4 on the linear model (no disturbance) matches the matrix-exponential solution over
    /// 0.5 s at h = 1e-5 s to 1e-10 rad: RK4's error there is ~(h·|λmax|)⁴/120 per unit time
    /// with |λmax| ≈ 45 s⁻¹, i.e. ~1e-15, so only round-off remains.
    #[test]
    fn rk4_matches_matrix_exponential() {
        let c = ArmParams::paper().coefficients();
        let mut p = AnalyticPlant::new(c, Disturbance::NONE, 10);
        let x0 = Vector4::new(0.1, -0.2, 0.05, 0.3);
        p.reset(x0.as_slice()).unwrap();
        let (vm, t_end, dt) = (2.0, 0.5, 1e-4);
        let n = (t_end / dt) as usize;
        for k in 0..n {
            p.advance(k as f64 * dt, dt, &[vm]).unwrap();
        }
        let want = exact(&x0, vm, t_end);
        let err = (State::from_column_slice(p.state()) - want).amax();
        assert!(err < 1e-10, "RK4 vs exp: {err:e}");
    }

    /// The observed order of convergence of the plant integrator is 4: halving h divides the
    /// error against the exact solution by 2⁴ = 16 (accepted 14–18: the asymptotic regime at
    /// h = 4e-3..1e-3 s with |λ| h ≤ 0.2).
    #[test]
    fn rk4_observed_order_is_four() {
        let c = ArmParams::paper().coefficients();
        let x0 = Vector4::new(0.3, 0.0, 0.0, 0.0);
        let t_end = 0.4;
        let want = exact(&x0, 1.5, t_end);
        let err = |h: f64| {
            let mut p = AnalyticPlant::new(c, Disturbance::NONE, 1);
            p.reset(x0.as_slice()).unwrap();
            let n = (t_end / h).round() as usize;
            for k in 0..n {
                p.advance(k as f64 * h, h, &[1.5]).unwrap();
            }
            (State::from_column_slice(p.state()) - want).amax()
        };
        let (e1, e2, e3) = (err(4e-3), err(2e-3), err(1e-3));
        for (a, b) in [(e1, e2), (e2, e3)] {
            let ratio = a / b;
            assert!(
                (14.0..18.0).contains(&ratio),
                "error ratio {ratio} (errors {e1:e} {e2:e} {e3:e})"
            );
        }
    }
}
