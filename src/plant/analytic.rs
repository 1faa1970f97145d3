//! The paper's analytic 4-state model (paper Eq. 9, `docs/MODEL.md` §3), integrated with classical RK4.

use super::{OdePlant, Plant, State};
use crate::error::Result;
use crate::model::{Coefficients, Disturbance};
use crate::numerics::sine::SineGrid;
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
///
/// One fast path (`AnalyticPlant::step`): without friction, a step that starts on the grid of
/// stage times m·h/2 (every step of a loop whose ticks are k·dt, the sampled loop's) is the
/// same RK4 step taken as a precomputed affine map (`Rk4Map`), with TL at the stage times by
/// exact angle addition on that grid ([`SineGrid`]) instead of a libm `sin` each. It agrees
/// with the general step to round-off (`advance_is_rk4_of_the_derivative_on_every_path`). It
/// pays on the sampled sweeps' 1e-5 s cases: a sampled LQR tick takes 747 instructions with
/// it, 981 with the general step alone (callgrind, whole tick).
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
    /// The fast path's map and TL grid for the step h it was built for.
    fast: Option<FastStep>,
}

/// The frictionless RK4 step of h as an affine map, and TL = A sin θ_m on the stage grid
/// θ_m = ω m h/2 + φ (`None` without a disturbance).
#[derive(Clone, Debug)]
struct FastStep {
    map: Rk4Map,
    tl: Option<(f64, SineGrid)>,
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
            fast: None,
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
            self.x = self.step(t0 + i as f64 * h, h, vm);
        }
        Ok(())
    }
}

impl AnalyticPlant {
    /// One classical RK4 step of h from (t, x) with Vm held: the general step (RK4 of
    /// [`AnalyticPlant::rate`]), or, without friction and from a point of the stage grid
    /// m·h/2, the same step by the affine map with TL from the grid (the type's doc). t is on
    /// the grid if it is within 4 ulp of m·h/2 for the nearest integer m: a loop's tick time
    /// computed as k·dt, or accumulated as t += dt, is; TL at m·h/2 instead of t then differs
    /// by A ω · 4 ulp(t), the round-off a direct sin(ω t + φ) has anyway.
    fn step(&mut self, t: f64, h: f64, vm: f64) -> State {
        let m = (t / (0.5 * h)).round();
        let on_grid =
            (0.0..4e15).contains(&m) && (t - m * (0.5 * h)).abs() <= 4.0 * f64::EPSILON * t;
        if self.coulomb.0 == 0.0 && on_grid {
            if self.fast.as_ref().map(|f| f.map.h) != Some(h) {
                let d = &self.disturbance;
                self.fast = Some(FastStep {
                    map: Rk4Map::new(&self.coeff, h),
                    tl: (d.amplitude != 0.0)
                        .then(|| (d.amplitude, SineGrid::new(d.omega, 0.5 * h, d.phase))),
                });
            }
            let f = self.fast.as_mut().expect("built above");
            let m = m as u64;
            let tl = match &mut f.tl {
                Some((a, g)) => [*a * g.sin(m), *a * g.sin(m + 1), *a * g.sin(m + 2)],
                None => [0.0; 3],
            };
            return f.map.step(&self.x, vm, tl);
        }
        let x = self.x;
        rk4_step(t, &x, h, |t, x| self.rate(t, x, vm))
    }
}

/// Classical RK4's step of the frictionless model as the affine map it is (paper Eq. 9 is
/// linear in x with the forcing w(t) = B Vm + E TL(t) + c):
/// ```text
/// ẋ = A x + w(t),   A = [[0, 1, 0, 0], [a1, −dℓ, −a1, dℓ], [0, 0, 0, 1], [b1, dh, −b1, −dh − F1]],
/// B = (0, 0, 0, F2),  E = (0, 1, 0, 0),  c = (0, −a1 α0, 0, −b1 α0)
/// x⁺ = x + (D x + qv Vm + q0 TL(t) + qm TL(t + h/2) + q1 TL(t + h) + qc)
/// ```
/// (x in rad, rad/s; Vm in V; TL in rad/s²; coefficients in [`Coefficients`]). D (4×4) and the
/// q vectors are RK4's own increment h/6 (k1 + 2k2 + 2k3 + k4) (`crate::numerics`) applied to
/// the unit states and unit forcings: the same polynomial in hA as the stage-by-stage step, so
/// the same method, evaluated with a dependency chain of five operations instead of four
/// stages of them. The increment is kept apart from x (D, not I + D) so that its small entries
/// (h² a1/2 ≈ 2e-8 at h = 1e-5 s) keep full relative precision; the step then rounds like the
/// stage form, to a few ulp of the increment (`affine_map_is_the_stage_by_stage_rk4`).
#[derive(Clone, Debug)]
struct Rk4Map {
    /// The step h it was built for, s.
    h: f64,
    /// D's columns (dimensionless in each consistent pair of units, e.g. rad per rad).
    d: [State; 4],
    /// The increment per volt of Vm (rad/V, rad s⁻¹/V).
    qv: State,
    /// The increments per rad/s² of TL at t, t + h/2 and t + h (rad s², rad s).
    q0: State,
    qm: State,
    q1: State,
    /// The constant forcing's increment (rad, rad/s).
    qc: State,
}

impl Rk4Map {
    fn new(c: &Coefficients, h: f64) -> Self {
        #[rustfmt::skip]
        let a = nalgebra::Matrix4::new(
            0.0,  1.0,         0.0,   0.0,
            c.a1, -c.df_link,  -c.a1, c.df_link,
            0.0,  0.0,         0.0,   1.0,
            c.b1, c.df_hub,    -c.b1, -c.df_hub - c.f1,
        );
        // RK4's increment for ẋ = A x + w with w = w0, wm, wm, w1 at the four stages.
        let inc = |x: State, w0: State, wm: State, w1: State| {
            let k1 = a * x + w0;
            let k2 = a * (x + k1 * (0.5 * h)) + wm;
            let k3 = a * (x + k2 * (0.5 * h)) + wm;
            let k4 = a * (x + k3 * h) + w1;
            (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
        };
        let (z, e) = (State::zeros(), State::new(0.0, 1.0, 0.0, 0.0));
        let b = State::new(0.0, 0.0, 0.0, c.f2);
        let cst = State::new(0.0, -c.a1 * c.rest, 0.0, -c.b1 * c.rest);
        Rk4Map {
            h,
            d: [0, 1, 2, 3].map(|i| inc(State::ith(i, 1.0), z, z, z)),
            qv: inc(z, b, b, b),
            q0: inc(z, e, z, z),
            qm: inc(z, z, e, z),
            q1: inc(z, z, z, e),
            qc: inc(z, cst, cst, cst),
        }
    }

    /// x⁺ from x with Vm held and TL = `tl` at t, t + h/2 and t + h (the type's doc).
    #[inline(always)]
    fn step(&self, x: &State, vm: f64, tl: [f64; 3]) -> State {
        // The forcing does not depend on x: off the step's dependency chain.
        let f = self.qc + self.qv * vm + self.q0 * tl[0] + self.qm * tl[1] + self.q1 * tl[2];
        let d = &self.d;
        let dx = (d[0] * x[0] + d[1] * x[1]) + (d[2] * x[2] + d[3] * x[3]);
        x + (dx + f)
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

    /// The affine map is the stage-by-stage RK4 step of the same model (written out here as
    /// `rk4_step` on [`AnalyticPlant::derivative_with_tl`] without friction, an independent evaluation) over 2000 seeded
    /// random states, voltages and TL stage values at h = 1e-5, 1e-4 and 1e-3 s, with the rest
    /// angle α0 and the flex damping ≠ 0 so the constant term and every entry of A are
    /// exercised. Both round the same exact polynomial differently: each step's result may
    /// differ by an ulp of x⁺ plus a few ulp of the increment's terms, whose scale is h·Σ|k|
    /// (the stage rates); 2ε|x⁺| + 64ε h Σ|k| holds that with room, while a wrong coefficient
    /// (one term of the polynomial missing) would be off by (h|λ|)ⁿ|x|/n! ≥ 1e-12 relative at
    /// h = 1e-3 s.
    #[test]
    fn affine_map_is_the_stage_by_stage_rk4() {
        let c = with_rest_and_damping(0.013, 3.0, 5.0);
        let p = AnalyticPlant::new(c, Disturbance::NONE, 1);
        let mut rng = crate::numerics::rng::SplitMix64::stream(7, 0, 0);
        let mut u = || 2.0 * rng.uniform() - 1.0;
        for h in [1e-5, 1e-4, 1e-3] {
            let map = Rk4Map::new(&c, h);
            for _ in 0..2000 {
                let x = State::new(u(), 10.0 * u(), u(), 10.0 * u());
                let (vm, tl) = (10.0 * u(), [u(), u(), u()]);
                let tls = [tl[0], tl[1], tl[1], tl[2]];
                let (mut stage, mut scale) = (0, 0.0);
                let want = rk4_step(0.0, &x, h, |_, x| {
                    let k = p.derivative_with_tl(x, vm, tls[stage]);
                    stage += 1;
                    scale += h * k.amax();
                    k
                });
                let got = map.step(&x, vm, tl);
                for i in 0..4 {
                    let tol = 2.0 * f64::EPSILON * want[i].abs() + 64.0 * f64::EPSILON * scale;
                    assert!(
                        (got[i] - want[i]).abs() <= tol,
                        "h = {h}, x = {x:?}: element {i}: {} vs {} (tol {tol:e})",
                        got[i],
                        want[i]
                    );
                }
            }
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
