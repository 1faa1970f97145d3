//! An implicit, adaptive, stiffly accurate integrator: the 3-stage Radau IIA method of order 5
//! with error control and dense output (Hairer & Wanner, *Solving ODEs II*, 2nd ed., §IV.5 and
//! §IV.8; the step-size and Newton strategy follow their RADAU5 code as carried into SciPy's
//! `Radau`). It is what the continuous coupling uses for `timing.integrator = "stiff"`: the
//! closed loop's sliding-mode differentiator has an eigenvalue near −1e5 s⁻¹ and the barrier
//! functions are singular at their bands, so an explicit method either needs steps of 1e-5 s
//! everywhere or leaves the bands; an L-stable implicit one takes small steps only where the
//! solution itself is fast.
//!
//! # The method
//! For ẏ = f(t, y), y ∈ ℝⁿ, one step of size h from (t0, y0) solves for the stage increments
//! Z = (Z1, Z2, Z3) ∈ ℝ³ⁿ
//! ```text
//! Z_i = h Σ_j a_ij f(t0 + c_j h, y0 + Z_j),   i = 1, 2, 3,          y1 = y0 + Z3
//! c = ((4 − √6)/10, (4 + √6)/10, 1)
//! ```
//! (A = (a_ij) below). Order 5 at the step's end, stage order 3, L-stable, stiffly accurate.
//!
//! - **Newton.** Simplified Newton on the full 3n-dimensional system with a Jacobian J ≈ ∂f/∂y
//!   held over iterations and steps: (I − h A⊗J) ΔZ = −Z + h (A⊗I) F(Z), at most 6 iterations,
//!   stopped by the contraction-rate test of Hairer & Wanner (IV.8.10–8.11) with the tolerance
//!   max(10 ε_mach / rtol, min(0.03, √rtol)). J is a forward-difference Jacobian (`fd_jacobian`:
//!   at least 2n evaluations of f): it works for every plant and law the simulator couples
//!   (an analytic Jacobian would be one per law), and is recomputed only when Newton converges
//!   slowly or fails.
//! - **Error estimate** (IV.8.19–8.20): err = (γ/h I − J)⁻¹ (f(t0, y0) + (e1 Z1 + e2 Z2 +
//!   e3 Z3)/h), with γ = 3 + 3^{2/3} − 3^{1/3} (the real eigenvalue of A⁻¹) and
//!   e = (−13 − 7√6, −13 + 7√6, −1)/3; after a rejection the improved estimate with
//!   f(t0, y0 + err) in place of f(t0, y0). Its norm is the root mean square of
//!   err_i / (atol + rtol max(|y0_i|, |y1_i|)); a step is accepted when it is ≤ 1.
//! - **Step size**: Gustafsson's predictive controller, factor min(1, (h/h_old)(‖err_old‖ /
//!   ‖err‖)^{1/4}) ‖err‖^{−1/4} times a safety of 0.9 (2·6 + 1)/(2·6 + iterations), bounded to
//!   [0.2, 10]; h is kept (and its factorisation reused) when the factor is below 1.2.
//! - **Dense output**: the collocation polynomial of degree 3 through (t0, y0) and
//!   (t0 + c_i h, y0 + Z_i), accurate to O(h⁴) inside the step; it also extrapolates the next
//!   step's Newton start.
//!
//! For a right-hand side with a barrier (a rate with a pole at the edge of its domain, as the
//! barrier ISMC's), f also reports whether a point lies in its domain, and:
//! - Newton keeps its iterates inside (an update that would leave is halved) and a step whose
//!   stages or end leave is rejected;
//! - when simplified Newton fails with a fresh Jacobian, the step is retried with full Newton
//!   (per-stage Jacobians at the iterate, `Radau5::newton_full`); after it, the error estimate
//!   is also formed with the end's Jacobian, and a step accepted that way is confirmed by step
//!   doubling;
//! - the forward-difference step shrinks until two differences agree;
//! - the caller may reject an otherwise accepted step ([`Radau5::step_checked`]).
//!
//! `docs/CONTROLLER.md` §9 says why each is needed. Everything is allocated once in
//! [`Radau5::new`]; a step allocates nothing.

/// √6.
const S6: f64 = 2.449_489_742_783_178;

/// The nodes c_i.
const C: [f64; 3] = [(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0];

/// The nodes, for callers that evaluate the accepted step's stage points.
pub const NODES: [f64; 3] = C;

/// The Radau IIA coefficients a_ij (Hairer & Wanner II, Table IV.5.6).
const A: [[f64; 3]; 3] = [
    [
        (88.0 - 7.0 * S6) / 360.0,
        (296.0 - 169.0 * S6) / 1800.0,
        (-2.0 + 3.0 * S6) / 225.0,
    ],
    [
        (296.0 + 169.0 * S6) / 1800.0,
        (88.0 + 7.0 * S6) / 360.0,
        (-2.0 - 3.0 * S6) / 225.0,
    ],
    [(16.0 - S6) / 36.0, (16.0 + S6) / 36.0, 1.0 / 9.0],
];

/// The error estimate's weights e_i (Hairer & Wanner II, IV.8.20, as in RADAU5).
const E: [f64; 3] = [
    (-13.0 - 7.0 * S6) / 3.0,
    (-13.0 + 7.0 * S6) / 3.0,
    -1.0 / 3.0,
];

/// γ = 3 + 3^{2/3} − 3^{1/3}: the real eigenvalue of A⁻¹.
fn gamma() -> f64 {
    3.0 + 3f64.powf(2.0 / 3.0) - 3f64.cbrt()
}

const NEWTON_MAXITER: usize = 6;
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;

/// Tolerances and step bounds of [`Radau5`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadauConfig {
    /// Relative tolerance (dimensionless).
    pub rtol: f64,
    /// Absolute tolerance, in each state's own unit.
    pub atol: f64,
    /// Largest step, s.
    pub max_step: f64,
}

/// Counters of one integration, for reports and tests.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RadauStats {
    pub accepted: u64,
    pub rejected: u64,
    /// Steps retried at half size because Newton did not converge.
    pub newton_failures: u64,
    pub f_evals: u64,
    pub jac_evals: u64,
    pub factorizations: u64,
    /// Steps whose simplified Newton failed with a current Jacobian and were retried with
    /// full Newton.
    pub full_newton: u64,
}

/// One accepted step: its size and the Newton iterations of its final attempt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    pub t0: f64,
    pub h: f64,
    pub newton_iters: u32,
    /// Attempts rejected (error or Newton) before this one was accepted.
    pub rejected: u32,
}

/// Why the integrator could not go on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadauError {
    /// The step fell below 10 ulp of t without an acceptable step.
    StepTooSmall { t: f64, h: f64 },
    /// f returned a non-finite value at the accepted point.
    NonFinite { t: f64 },
    /// f reported the starting point outside its domain.
    OutsideDomain { t: f64 },
}

/// The integrator with its workspace, for states of one length n.
#[derive(Clone, Debug)]
pub struct Radau5 {
    n: usize,
    cfg: RadauConfig,
    t: f64,
    y: Vec<f64>,
    f: Vec<f64>,
    /// Jacobian J (row-major n×n) and whether it was evaluated at the current point.
    jac: Vec<f64>,
    current_jac: bool,
    /// LU of I − h A⊗J (3n×3n) and of γ/h I − J (n×n), for the h they were factored at.
    lu: Vec<f64>,
    piv: Vec<usize>,
    lu_e: Vec<f64>,
    piv_e: Vec<usize>,
    lu_h: f64,
    /// The last step's dense output: t0, h, y0 and Z (3n), valid when `have_sol`.
    sol_t0: f64,
    sol_h: f64,
    sol_y0: Vec<f64>,
    sol_z: Vec<f64>,
    have_sol: bool,
    h: f64,
    h_old: Option<f64>,
    err_old: Option<f64>,
    // Scratch.
    z: Vec<f64>,
    dz: Vec<f64>,
    fz: Vec<f64>,
    /// Two Jacobian columns (previous and current difference step).
    jcol: Vec<f64>,
    /// Full Newton's per-stage Jacobians (3 n×n) and a stage state.
    jac3: Vec<f64>,
    ystage: Vec<f64>,
    /// Step doubling's saved stages and start.
    zsave: Vec<f64>,
    ysave: Vec<f64>,
    ynew: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
    err: Vec<f64>,
    scale: Vec<f64>,
    pub stats: RadauStats,
}

impl Radau5 {
    /// A workspace for states of length `n`.
    pub fn new(n: usize, cfg: RadauConfig) -> Self {
        let m = 3 * n;
        Radau5 {
            n,
            cfg,
            t: 0.0,
            y: vec![0.0; n],
            f: vec![0.0; n],
            jac: vec![0.0; n * n],
            current_jac: false,
            lu: vec![0.0; m * m],
            piv: vec![0; m],
            lu_e: vec![0.0; n * n],
            piv_e: vec![0; n],
            lu_h: f64::NAN,
            sol_t0: 0.0,
            sol_h: 0.0,
            sol_y0: vec![0.0; n],
            sol_z: vec![0.0; m],
            have_sol: false,
            h: 0.0,
            h_old: None,
            err_old: None,
            z: vec![0.0; m],
            dz: vec![0.0; m],
            fz: vec![0.0; m],
            jcol: vec![0.0; 2 * n],
            jac3: vec![0.0; 3 * n * n],
            ystage: vec![0.0; n],
            zsave: vec![0.0; m],
            ysave: vec![0.0; n],
            ynew: vec![0.0; n],
            tmp: vec![0.0; n],
            tmp2: vec![0.0; n],
            err: vec![0.0; n],
            scale: vec![0.0; n],
            stats: RadauStats::default(),
        }
    }

    /// The current time and state.
    pub fn t(&self) -> f64 {
        self.t
    }

    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The step size the next attempt starts from, s.
    pub fn next_step(&self) -> f64 {
        self.h
    }

    /// (Re)starts at (t, y), e.g. at t = 0 or after a discontinuity of f in t: the Jacobian,
    /// the factorisations and the step history are discarded and the first step is chosen by
    /// Hairer, Nørsett & Wanner's starting-step algorithm (I, §II.4), capped at `h_max`.
    pub fn restart<F>(&mut self, t: f64, y: &[f64], h_max: f64, f: &mut F) -> Result<(), RadauError>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        self.t = t;
        self.y.copy_from_slice(y);
        let inside = f(t, &self.y, &mut self.f);
        self.stats.f_evals += 1;
        if !self.f.iter().all(|v| v.is_finite()) {
            return Err(RadauError::NonFinite { t });
        }
        if !inside {
            return Err(RadauError::OutsideDomain { t });
        }
        self.have_sol = false;
        self.h_old = None;
        self.err_old = None;
        self.lu_h = f64::NAN;
        self.eval_jacobian(f);
        self.h = self.initial_step(h_max.min(self.cfg.max_step), f);
        Ok(())
    }

    /// The starting step: h0 = 0.01 ‖y‖/‖f‖ (1e-6 when either is tiny), one explicit Euler step
    /// to estimate ‖ÿ‖, h1 = (0.01 / max(‖f‖, h0‖ÿ‖))^{1/6}, h = min(100 h0, h1, h_max).
    fn initial_step<F>(&mut self, h_max: f64, f: &mut F) -> f64
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        let n = self.n;
        for i in 0..n {
            self.scale[i] = self.cfg.atol + self.y[i].abs() * self.cfg.rtol;
        }
        let d0 = rms_scaled(&self.y, &self.scale);
        let d1 = rms_scaled(&self.f, &self.scale);
        let h0: f64 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        }
        .min(h_max);
        // The Euler trial point must lie in f's domain with finite rates: shrink h0 until it
        // does (fast modes can carry it out within microseconds).
        let mut h0 = h0;
        for _ in 0..40 {
            for i in 0..n {
                self.tmp[i] = self.y[i] + h0 * self.f[i];
            }
            let inside = f(self.t + h0, &self.tmp, &mut self.tmp2);
            self.stats.f_evals += 1;
            if inside && self.tmp2.iter().all(|v| v.is_finite()) {
                break;
            }
            h0 *= 0.1;
        }
        for i in 0..n {
            self.tmp[i] = self.tmp2[i] - self.f[i];
        }
        let d2 = rms_scaled(&self.tmp, &self.scale) / h0;
        if !d2.is_finite() {
            return h0;
        }
        let h1 = if d1 <= 1e-15 && d2 <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(1.0 / 6.0)
        };
        (100.0 * h0).min(h1).min(h_max)
    }

    /// The Jacobian at the current point (`fd_jacobian`).
    fn eval_jacobian<F>(&mut self, f: &mut F)
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        let floor = (self.cfg.atol / self.cfg.rtol).min(1e-3);
        self.stats.f_evals += fd_jacobian(
            f,
            self.t,
            &self.y,
            &self.f,
            floor,
            &mut self.jac,
            &mut self.tmp,
            &mut self.tmp2,
            &mut self.jcol,
        );
        self.stats.jac_evals += 1;
        self.current_jac = true;
    }

    /// Factors I − h A⊗J and γ/h I − J for step h.
    fn factor(&mut self, h: f64) {
        let n = self.n;
        let m = 3 * n;
        for bi in 0..3 {
            for bj in 0..3 {
                let a = h * A[bi][bj];
                for i in 0..n {
                    let row = (bi * n + i) * m + bj * n;
                    for j in 0..n {
                        self.lu[row + j] = -a * self.jac[i * n + j];
                    }
                    if bi == bj {
                        self.lu[row + i] += 1.0;
                    }
                }
            }
        }
        lu_factor(&mut self.lu, &mut self.piv, m);
        let g = gamma() / h;
        for i in 0..n {
            for j in 0..n {
                self.lu_e[i * n + j] = -self.jac[i * n + j];
            }
            self.lu_e[i * n + i] += g;
        }
        lu_factor(&mut self.lu_e, &mut self.piv_e, n);
        self.lu_h = h;
        self.stats.factorizations += 1;
    }

    /// Advances by one accepted step, never past `t_bound` (where f may be discontinuous: the
    /// last stage is evaluated at exactly `t_bound`). `f(t, y, dy)` writes ẏ.
    pub fn step<F>(&mut self, t_bound: f64, f: &mut F) -> Result<StepInfo, RadauError>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        self.step_checked(t_bound, f, &mut |_, _, _| true)
    }

    /// [`Radau5::step`] with the caller's own acceptance test `accept(h, y0, y1)` on a step
    /// that passed the error test: false rejects it and halves h (e.g. a step over which a
    /// sliding variable closes on its barrier too fast for the collocation polynomial).
    pub fn step_checked<F, G>(
        &mut self,
        t_bound: f64,
        f: &mut F,
        accept: &mut G,
    ) -> Result<StepInfo, RadauError>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
        G: FnMut(f64, &[f64], &[f64]) -> bool,
    {
        let n = self.n;
        let (rtol, atol) = (self.cfg.rtol, self.cfg.atol);
        let newton_tol = (10.0 * f64::EPSILON / rtol).max(0.03f64.min(rtol.sqrt()));
        let t = self.t;
        let min_step = 10.0 * (next_up(t) - t).abs();
        let mut h_abs = self.h.min(self.cfg.max_step);
        let mut rejected_once = false;
        let mut attempts = 0u32;
        loop {
            if h_abs < min_step {
                return Err(RadauError::StepTooSmall { t, h: h_abs });
            }
            let mut t_new = t + h_abs;
            if t_new >= t_bound {
                t_new = t_bound;
            }
            let h = t_new - t;
            h_abs = h;
            self.start_stages(t, h);
            for i in 0..n {
                self.scale[i] = atol + self.y[i].abs() * rtol;
            }
            let mut used_full = false;
            let (converged, iters) = loop {
                if self.lu_h != h {
                    self.factor(h);
                }
                let (ok, iters) = self.newton(t, t_new, h, newton_tol, f);
                if ok {
                    break (ok, iters);
                }
                if self.current_jac {
                    // Simplified Newton failed with a fresh matrix: full Newton on this h.
                    self.start_stages(t, h);
                    let (ok, it) = self.newton_full(t, t_new, h, newton_tol, f);
                    self.stats.full_newton += 1;
                    used_full = ok;
                    break (ok, iters + it);
                }
                self.eval_jacobian(f);
                self.lu_h = f64::NAN;
            };
            if !converged {
                h_abs *= 0.5;
                self.lu_h = f64::NAN;
                self.stats.newton_failures += 1;
                attempts += 1;
                // Newton's start from the old polynomial may be what failed: start from 0.
                continue;
            }
            for i in 0..n {
                self.ynew[i] = self.y[i] + self.z[2 * n + i];
                self.scale[i] = atol + self.y[i].abs().max(self.ynew[i].abs()) * rtol;
            }
            // err = (γ/h I − J)⁻¹ (f0 + Σ e_i Z_i / h).
            for i in 0..n {
                let ze = (E[0] * self.z[i] + E[1] * self.z[n + i] + E[2] * self.z[2 * n + i]) / h;
                self.tmp2[i] = ze;
                self.err[i] = self.f[i] + ze;
            }
            lu_solve(&self.lu_e, &self.piv_e, n, &mut self.err);
            let mut err_norm = rms_scaled(&self.err, &self.scale);
            let safety =
                0.9 * (2 * NEWTON_MAXITER + 1) as f64 / (2 * NEWTON_MAXITER + iters) as f64;
            if rejected_once && err_norm > 1.0 {
                // The improved estimate at y0 + err, kept inside f's domain: err may point
                // past a barrier (its linear estimate of a stiff component's relaxation
                // overshoots a pole), so it is halved until y0 + θ err lies inside.
                let mut theta = 1.0;
                loop {
                    for i in 0..n {
                        self.tmp[i] = self.y[i] + theta * self.err[i];
                    }
                    let inside = f(t, &self.tmp, &mut self.ystage);
                    self.stats.f_evals += 1;
                    if inside || theta < 1e-6 {
                        break;
                    }
                    theta *= 0.5;
                }
                self.err.copy_from_slice(&self.ystage);
                for i in 0..n {
                    self.err[i] += self.tmp2[i];
                }
                lu_solve(&self.lu_e, &self.piv_e, n, &mut self.err);
                err_norm = rms_scaled(&self.err, &self.scale);
            }
            if used_full && !(err_norm <= 1.0) {
                // Full Newton has the Jacobian at the step's end (its last stage). Where the
                // rates have a pole (a barrier), the start's Jacobian understates the stiff
                // mode's damping at the end by orders of magnitude and the estimate reports
                // the relaxation onto the slow manifold as an error; the filter with the end's
                // Jacobian does not.
                let g = gamma() / h;
                let je = &self.jac3[2 * n * n..3 * n * n];
                for i in 0..n {
                    for j in 0..n {
                        self.lu_e[i * n + j] = -je[i * n + j];
                    }
                    self.lu_e[i * n + i] += g;
                }
                lu_factor(&mut self.lu_e, &mut self.piv_e, n);
                self.lu_h = f64::NAN;
                for i in 0..n {
                    self.err[i] = self.f[i] + self.tmp2[i];
                }
                lu_solve(&self.lu_e, &self.piv_e, n, &mut self.err);
                err_norm = rms_scaled(&self.err, &self.scale);
                if err_norm <= 1.0 {
                    // That filter also hides a step across the kink where a component slams
                    // into its barrier (the degree-3 collocation polynomial overshoots the
                    // manifold there): confirm the step by step doubling, the end of two full
                    // Newton half steps against the end of the whole one.
                    err_norm = err_norm.max(self.doubling_error(t, t_new, h, newton_tol, f));
                }
            }
            if !err_norm.is_finite() || err_norm > 1.0 {
                let factor = if err_norm.is_finite() {
                    predict_factor(h_abs, self.h_old, err_norm, self.err_old)
                } else {
                    MIN_FACTOR
                };
                h_abs *= MIN_FACTOR.max(safety * factor);
                self.lu_h = f64::NAN;
                rejected_once = true;
                self.stats.rejected += 1;
                attempts += 1;
                continue;
            }
            // The end point's rate (also the next step's f0); outside f's domain it is a
            // rejection.
            let inside = f(t_new, &self.ynew, &mut self.tmp);
            self.stats.f_evals += 1;
            if !self.tmp.iter().all(|v| v.is_finite()) {
                return Err(RadauError::NonFinite { t: t_new });
            }
            if !inside {
                h_abs *= 0.5;
                self.lu_h = f64::NAN;
                rejected_once = true;
                self.stats.rejected += 1;
                attempts += 1;
                continue;
            }
            if !accept(h, &self.y, &self.ynew) {
                h_abs *= 0.5;
                self.lu_h = f64::NAN;
                rejected_once = true;
                self.stats.rejected += 1;
                attempts += 1;
                continue;
            }
            // Accepted.
            let rate_slow = iters > 2;
            self.sol_t0 = t;
            self.sol_h = h;
            self.sol_y0.copy_from_slice(&self.y);
            self.sol_z.copy_from_slice(&self.z);
            self.have_sol = true;
            self.y.copy_from_slice(&self.ynew);
            self.t = t_new;
            self.f.copy_from_slice(&self.tmp);
            self.stats.accepted += 1;
            let mut factor = predict_factor(h_abs, self.h_old, err_norm, self.err_old);
            factor = MAX_FACTOR.min(safety * factor);
            if !rate_slow && factor < 1.2 {
                factor = 1.0;
            } else {
                self.lu_h = f64::NAN;
            }
            if rate_slow {
                self.eval_jacobian(f);
            } else {
                self.current_jac = false;
            }
            self.h_old = Some(h_abs);
            self.err_old = Some(err_norm);
            self.h = (h_abs * factor).min(self.cfg.max_step);
            return Ok(StepInfo {
                t0: t,
                h,
                newton_iters: iters as u32,
                rejected: attempts,
            });
        }
    }

    /// Evaluates F at the stages Z (into `fz`); whether all lie in f's domain with finite
    /// rates.
    fn eval_stages<F>(&mut self, t: f64, t_new: f64, h: f64, f: &mut F) -> bool
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        let n = self.n;
        let mut inside = true;
        for s in 0..3 {
            let ts = if s == 2 { t_new } else { t + C[s] * h };
            for i in 0..n {
                self.tmp[i] = self.y[i] + self.z[s * n + i];
            }
            inside &= f(ts, &self.tmp, &mut self.fz[s * n..(s + 1) * n]);
        }
        self.stats.f_evals += 3;
        inside && self.fz.iter().all(|v| v.is_finite())
    }

    /// The Newton correction ΔZ = M⁻¹ (−Z + h (A⊗I) F) into `dz`, with M factored in `lu`;
    /// returns its scaled root-mean-square norm.
    fn newton_correction(&mut self, h: f64) -> f64 {
        let n = self.n;
        let m = 3 * n;
        for bi in 0..3 {
            for i in 0..n {
                let hf = h
                    * (A[bi][0] * self.fz[i]
                        + A[bi][1] * self.fz[n + i]
                        + A[bi][2] * self.fz[2 * n + i]);
                self.dz[bi * n + i] = hf - self.z[bi * n + i];
            }
        }
        lu_solve(&self.lu, &self.piv, m, &mut self.dz);
        let mut sum = 0.0;
        for bi in 0..3 {
            for i in 0..n {
                let r = self.dz[bi * n + i] / self.scale[i];
                sum += r * r;
            }
        }
        (sum / m as f64).sqrt()
    }

    /// Z ← Z + θ ΔZ with the largest θ = 2^−j (j ≥ 0) whose stages lie in f's domain (F is then
    /// evaluated there, in `fz`); `None`, Z unchanged, if none down to 1e-12 does.
    fn damped_update<F>(&mut self, t: f64, t_new: f64, h: f64, f: &mut F) -> Option<f64>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        let mut theta = 1.0;
        loop {
            for (zi, d) in self.z.iter_mut().zip(&self.dz) {
                *zi += theta * d;
            }
            if self.eval_stages(t, t_new, h, f) {
                return Some(theta);
            }
            for (zi, d) in self.z.iter_mut().zip(&self.dz) {
                *zi -= theta * d;
            }
            theta *= 0.5;
            if theta < 1e-12 {
                return None;
            }
        }
    }

    /// Simplified Newton on Z − h (A⊗I) F(Z) = 0 from the start in `self.z`, kept inside f's
    /// domain: an update that would carry a stage out of it (across a barrier) is halved until
    /// it does not (a fraction-to-the-boundary rule, as interior-point methods use), and the
    /// contraction test restarts after such a damped update. Returns whether it converged and
    /// the iterations taken; on success `fz` holds F at the converged stages.
    fn newton<F>(&mut self, t: f64, t_new: f64, h: f64, tol: f64, f: &mut F) -> (bool, usize)
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        if !self.eval_stages(t, t_new, h, f) {
            // The extrapolated start left the domain: start from the step's own point.
            self.z.iter_mut().for_each(|v| *v = 0.0);
            if !self.eval_stages(t, t_new, h, f) {
                return (false, 0);
            }
        }
        let mut norm_old: Option<f64> = None;
        let mut damped_budget = 4 * NEWTON_MAXITER;
        let mut k = 0;
        while k < NEWTON_MAXITER {
            let norm = self.newton_correction(h);
            if !norm.is_finite() {
                return (false, k + 1);
            }
            let rate = norm_old.map(|o| norm / o);
            if let Some(r) = rate {
                if r >= 1.0 || r.powi((NEWTON_MAXITER - k) as i32) / (1.0 - r) * norm > tol {
                    return (false, k + 1);
                }
            }
            let Some(theta) = self.damped_update(t, t_new, h, f) else {
                return (false, k + 1);
            };
            if theta < 1.0 {
                // The contraction estimate does not hold across a damped update.
                if damped_budget == 0 {
                    return (false, k + 1);
                }
                damped_budget -= 1;
                norm_old = None;
                continue;
            }
            k += 1;
            if norm == 0.0 || rate.is_some_and(|r| r / (1.0 - r) * norm < tol) {
                return (true, k);
            }
            norm_old = Some(norm);
        }
        (false, NEWTON_MAXITER)
    }

    /// Full Newton on the collocation system, for when the simplified iteration fails with a
    /// current Jacobian: each iteration re-evaluates the Jacobian J_s at every stage, solves
    /// (I − h (A⊗I) diag(J_1, J_2, J_3)) ΔZ = −Z + h (A⊗I) F(Z), and applies the same
    /// domain-keeping damping. This is what a barrier needs: its rate has a pole at the band's
    /// edge, so a matrix from the step's start is wrong by orders of magnitude at stages
    /// closer to the edge, while Newton with the derivative at the iterate converges
    /// monotonically on such a convex, increasing residual. Converged when an undamped
    /// correction is below the Newton tolerance.
    fn newton_full<F>(&mut self, t: f64, t_new: f64, h: f64, tol: f64, f: &mut F) -> (bool, usize)
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        let n = self.n;
        let m = 3 * n;
        let floor = (self.cfg.atol / self.cfg.rtol).min(1e-3);
        if !self.eval_stages(t, t_new, h, f) {
            self.z.iter_mut().for_each(|v| *v = 0.0);
            if !self.eval_stages(t, t_new, h, f) {
                return (false, 0);
            }
        }
        self.lu_h = f64::NAN;
        for k in 0..4 * NEWTON_MAXITER {
            for s in 0..3 {
                let ts = if s == 2 { t_new } else { t + C[s] * h };
                for i in 0..n {
                    self.ystage[i] = self.y[i] + self.z[s * n + i];
                }
                self.stats.f_evals += fd_jacobian(
                    f,
                    ts,
                    &self.ystage,
                    &self.fz[s * n..(s + 1) * n],
                    floor,
                    &mut self.jac3[s * n * n..(s + 1) * n * n],
                    &mut self.tmp,
                    &mut self.tmp2,
                    &mut self.jcol,
                );
            }
            for bi in 0..3 {
                for bj in 0..3 {
                    let a = h * A[bi][bj];
                    let jb = &self.jac3[bj * n * n..(bj + 1) * n * n];
                    for i in 0..n {
                        let row = (bi * n + i) * m + bj * n;
                        for j in 0..n {
                            self.lu[row + j] = -a * jb[i * n + j];
                        }
                        if bi == bj {
                            self.lu[row + i] += 1.0;
                        }
                    }
                }
            }
            lu_factor(&mut self.lu, &mut self.piv, m);
            self.stats.factorizations += 1;
            let norm = self.newton_correction(h);
            if !norm.is_finite() {
                return (false, k + 1);
            }
            let Some(theta) = self.damped_update(t, t_new, h, f) else {
                return (false, k + 1);
            };
            if theta == 1.0 && norm < tol {
                return (true, k + 1);
            }
        }
        (false, 4 * NEWTON_MAXITER)
    }

    /// Step doubling for the step [t, t_new] whose solution is in `z` (end `ynew`): the scaled
    /// norm of the difference between `ynew` and the end of two half steps, each solved by full
    /// Newton; ∞ if a half step fails. Leaves `z`, `y`, `ynew` and `scale` as they were.
    fn doubling_error<F>(&mut self, t: f64, t_new: f64, h: f64, tol: f64, f: &mut F) -> f64
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        let n = self.n;
        self.zsave.copy_from_slice(&self.z);
        self.ysave.copy_from_slice(&self.y);
        let half = 0.5 * h;
        let t_mid = t + half;
        let mut result = f64::INFINITY;
        self.z.iter_mut().for_each(|v| *v = 0.0);
        if self.newton_full(t, t_mid, half, tol, f).0 {
            for i in 0..n {
                self.y[i] += self.z[2 * n + i];
            }
            self.z.iter_mut().for_each(|v| *v = 0.0);
            if self.newton_full(t_mid, t_new, half, tol, f).0 {
                for i in 0..n {
                    self.tmp[i] = (self.y[i] + self.z[2 * n + i]) - self.ynew[i];
                }
                result = rms_scaled(&self.tmp, &self.scale);
            }
        }
        self.z.copy_from_slice(&self.zsave);
        self.y.copy_from_slice(&self.ysave);
        self.lu_h = f64::NAN;
        result
    }

    /// One step of exactly `h` without error control (for measuring the method's order):
    /// Newton to its tolerance, the Jacobian re-evaluated once if Newton fails.
    pub fn step_fixed<F>(&mut self, h: f64, f: &mut F) -> Result<(), RadauError>
    where
        F: FnMut(f64, &[f64], &mut [f64]) -> bool,
    {
        let n = self.n;
        let (t, t_new) = (self.t, self.t + h);
        let tol = (10.0 * f64::EPSILON / self.cfg.rtol).max(0.03f64.min(self.cfg.rtol.sqrt()));
        for i in 0..n {
            self.scale[i] = self.cfg.atol + self.y[i].abs() * self.cfg.rtol;
        }
        self.z.iter_mut().for_each(|v| *v = 0.0);
        if self.lu_h != h {
            self.factor(h);
        }
        let (mut ok, _) = self.newton(t, t_new, h, tol, f);
        if !ok {
            self.eval_jacobian(f);
            self.factor(h);
            self.z.iter_mut().for_each(|v| *v = 0.0);
            ok = self.newton(t, t_new, h, tol, f).0;
        }
        if !ok {
            return Err(RadauError::StepTooSmall { t, h });
        }
        self.sol_t0 = t;
        self.sol_h = h;
        self.sol_y0.copy_from_slice(&self.y);
        self.sol_z.copy_from_slice(&self.z);
        self.have_sol = true;
        for i in 0..n {
            self.y[i] += self.z[2 * n + i];
        }
        self.t = t_new;
        f(t_new, &self.y, &mut self.f);
        self.stats.f_evals += 1;
        Ok(())
    }

    /// The last accepted step's interval [t0, t0 + h].
    pub fn last_step(&self) -> Option<(f64, f64)> {
        self.have_sol.then_some((self.sol_t0, self.sol_h))
    }

    /// The dense output at time `tq` (inside the last accepted step, or an extrapolation
    /// outside it) into `out`: the collocation polynomial through (t0, y0), (t0 + c_i h,
    /// y0 + Z_i), in Lagrange form.
    pub fn dense(&self, tq: f64, out: &mut [f64]) {
        assert!(self.have_sol, "dense output before the first accepted step");
        let n = self.n;
        let l = lagrange((tq - self.sol_t0) / self.sol_h);
        for i in 0..n {
            out[i] = self.sol_y0[i]
                + l[0] * self.sol_z[i]
                + l[1] * self.sol_z[n + i]
                + l[2] * self.sol_z[2 * n + i];
        }
    }

    /// Newton's start: the previous step's collocation polynomial extrapolated to the stages
    /// of a step h from t, or 0 before the first step.
    fn start_stages(&mut self, t: f64, h: f64) {
        if self.have_sol {
            for i in 0..3 {
                self.dense_into(t + C[i] * h, i);
            }
        } else {
            self.z.iter_mut().for_each(|v| *v = 0.0);
        }
    }

    /// Newton's start for stage `s` at time `tc`: the old polynomial at tc minus the current y.
    fn dense_into(&mut self, tc: f64, s: usize) {
        let n = self.n;
        let l = lagrange((tc - self.sol_t0) / self.sol_h);
        for i in 0..n {
            self.z[s * n + i] = self.sol_y0[i]
                + l[0] * self.sol_z[i]
                + l[1] * self.sol_z[n + i]
                + l[2] * self.sol_z[2 * n + i]
                - self.y[i];
        }
    }
}

/// Forward-difference Jacobian ∂f/∂y at (t, y) with f(t, y) = `fy` into `jac` (row-major
/// n×n); returns the evaluations of f it took. Column j's step starts at
/// δ = √ε_mach · max(|y_j|, `floor`) and is divided by 16 until two successive columns agree to
/// 5 % (beyond their rounding noise, 64 ε_mach |f|/δ): near a barrier the rates vary on the
/// scale of the gap ε − |s|, which may be far below any fixed δ, and a difference across that
/// scale (or across the barrier, outside f's domain) would give Newton the wrong matrix.
#[allow(clippy::too_many_arguments)]
fn fd_jacobian<F>(
    f: &mut F,
    t: f64,
    y: &[f64],
    fy: &[f64],
    floor: f64,
    jac: &mut [f64],
    tmp: &mut [f64],
    tmp2: &mut [f64],
    jcol: &mut [f64],
) -> u64
where
    F: FnMut(f64, &[f64], &mut [f64]) -> bool,
{
    let n = y.len();
    let mut evals = 0;
    tmp.copy_from_slice(y);
    for j in 0..n {
        let yj = y[j];
        let mut d = f64::EPSILON.sqrt() * yj.abs().max(floor);
        let mut have_prev = false;
        for _ in 0..24 {
            tmp[j] = yj + d;
            let dd = tmp[j] - yj; // the step actually represented
            if dd == 0.0 {
                break;
            }
            let inside = f(t, tmp, tmp2);
            evals += 1;
            d /= 16.0;
            if !inside || !tmp2.iter().all(|v| v.is_finite()) {
                continue;
            }
            let (prev, cur) = jcol.split_at_mut(n);
            let mut agree = have_prev;
            for i in 0..n {
                cur[i] = (tmp2[i] - fy[i]) / dd;
                let noise = 64.0 * f64::EPSILON * (fy[i].abs() + tmp2[i].abs()) / dd;
                agree &= (prev[i] - cur[i]).abs() <= 0.05 * cur[i].abs() + noise;
            }
            prev.copy_from_slice(cur);
            have_prev = true;
            if agree {
                break;
            }
        }
        for i in 0..n {
            jac[i * n + j] = if have_prev { jcol[i] } else { 0.0 };
        }
        tmp[j] = yj;
    }
    evals
}

/// The Lagrange basis of the nodes (0, c1, c2, 1) at θ, for the nodes c1, c2, 1 (node 0's
/// weight multiplies y0 and is folded in: Σ L = 1).
#[inline]
fn lagrange(th: f64) -> [f64; 3] {
    let (c1, c2) = (C[0], C[1]);
    [
        th * (th - c2) * (th - 1.0) / (c1 * (c1 - c2) * (c1 - 1.0)),
        th * (th - c1) * (th - 1.0) / (c2 * (c2 - c1) * (c2 - 1.0)),
        th * (th - c1) * (th - c2) / ((1.0 - c1) * (1.0 - c2)),
    ]
}

/// Predictive step factor (Gustafsson 1994, as in RADAU5): min(1, (h/h_old)(‖err_old‖/‖err‖)^{1/4})
/// · ‖err‖^{−1/4}.
fn predict_factor(h: f64, h_old: Option<f64>, err: f64, err_old: Option<f64>) -> f64 {
    let mult = match (h_old, err_old) {
        (Some(ho), Some(eo)) if err > 0.0 => h / ho * (eo / err).powf(0.25),
        _ => 1.0,
    };
    if err == 0.0 {
        return MAX_FACTOR;
    }
    mult.min(1.0) * err.powf(-0.25)
}

fn rms_scaled(v: &[f64], scale: &[f64]) -> f64 {
    let s: f64 = v.iter().zip(scale).map(|(a, b)| (a / b) * (a / b)).sum();
    (s / v.len().max(1) as f64).sqrt()
}

fn next_up(t: f64) -> f64 {
    let t = t.abs();
    f64::from_bits(t.to_bits() + 1)
}

/// In-place LU with partial pivoting of the row-major m×m matrix `a` (Golub & Van Loan,
/// Algorithm 3.4.1). A zero pivot is replaced by a tiny one so that a singular iteration matrix
/// makes Newton fail (and the step shrink) instead of producing NaN silently.
fn lu_factor(a: &mut [f64], piv: &mut [usize], m: usize) {
    for k in 0..m {
        let mut p = k;
        let mut best = a[k * m + k].abs();
        for i in k + 1..m {
            let v = a[i * m + k].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        piv[k] = p;
        if p != k {
            for j in 0..m {
                a.swap(k * m + j, p * m + j);
            }
        }
        let mut d = a[k * m + k];
        if d == 0.0 {
            d = f64::MIN_POSITIVE;
            a[k * m + k] = d;
        }
        let inv = 1.0 / d;
        for i in k + 1..m {
            let l = a[i * m + k] * inv;
            a[i * m + k] = l;
            if l != 0.0 {
                for j in k + 1..m {
                    a[i * m + j] -= l * a[k * m + j];
                }
            }
        }
    }
}

/// Solves LU x = P b in place (b ← x) with the factors of [`lu_factor`].
fn lu_solve(a: &[f64], piv: &[usize], m: usize, b: &mut [f64]) {
    for k in 0..m {
        b.swap(k, piv[k]);
    }
    for i in 0..m {
        let mut s = b[i];
        for j in 0..i {
            s -= a[i * m + j] * b[j];
        }
        b[i] = s;
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for j in i + 1..m {
            s -= a[i * m + j] * b[j];
        }
        b[i] = s / a[i * m + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The coefficients are Radau IIA's: row sums are c (consistency), the last row is b with
    /// Σ b_i c_i^{k−1} = 1/k for k = 1…5 (order 5), and the error weights annihilate
    /// polynomials: Σ e_i Z_i vanishes for Z_i = (c_i h) (the estimate is zero on ẏ = const).
    #[test]
    fn coefficients_satisfy_the_order_conditions() {
        for i in 0..3 {
            let s: f64 = A[i].iter().sum();
            assert!((s - C[i]).abs() < 1e-15, "row {i}: {s} vs c = {}", C[i]);
        }
        for k in 1..=5 {
            let s: f64 = (0..3).map(|i| A[2][i] * C[i].powi(k - 1)).sum();
            assert!((s - 1.0 / k as f64).abs() < 1e-14, "k = {k}: {s}");
        }
        // On ẏ = 1, Z_i = c_i h: the estimate f0 + Σ e_i c_i must vanish, i.e. Σ e_i c_i = −1.
        let s: f64 = (0..3).map(|i| E[i] * C[i]).sum();
        assert!((s + 1.0).abs() < 1e-14, "{s}");
        // γ is an eigenvalue of A⁻¹: det(A − I/γ) = 0.
        let g = 1.0 / gamma();
        let m = |i: usize, j: usize| A[i][j] - if i == j { g } else { 0.0 };
        let det = m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1))
            - m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0))
            + m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0));
        assert!(det.abs() < 1e-14, "det {det}");
    }

    #[test]
    fn lu_solves_a_pivoting_system() {
        // [[0, 2, 1], [1, 1, 1], [2, 1, 0]] x = [5, 4, 4] has x = (1, 2, 1): the zero in the
        // corner forces a row swap.
        let mut a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0, 0.0];
        let mut p = vec![0; 3];
        lu_factor(&mut a, &mut p, 3);
        let mut b = vec![5.0, 4.0, 4.0];
        lu_solve(&a, &p, 3, &mut b);
        for (x, e) in b.iter().zip([1.0, 2.0, 1.0]) {
            assert!((x - e).abs() < 1e-14, "{b:?}");
        }
    }

    /// A linear system ẏ = M y with known eigenvalues: M = S D S⁻¹, D = diag(λ1, [[σ, ω], [−ω, σ]])
    /// (λ1 real, σ ± iω a complex pair), and its exact solution y(t) = S e^{Dt} S⁻¹ y0.
    struct Linear {
        m: [[f64; 3]; 3],
        s: [[f64; 3]; 3],
        sinv_y0: [f64; 3],
        lam: f64,
        sigma: f64,
        omega: f64,
    }

    impl Linear {
        fn new(lam: f64, sigma: f64, omega: f64, y0: [f64; 3]) -> Self {
            let s = [[1.0, 0.5, 0.2], [0.3, 1.0, -0.4], [-0.2, 0.6, 1.0]];
            let mut lu: Vec<f64> = s.iter().flatten().copied().collect();
            let mut p = vec![0; 3];
            lu_factor(&mut lu, &mut p, 3);
            let mut sinv = [[0.0; 3]; 3];
            for j in 0..3 {
                let mut e = vec![0.0; 3];
                e[j] = 1.0;
                lu_solve(&lu, &p, 3, &mut e);
                for i in 0..3 {
                    sinv[i][j] = e[i];
                }
            }
            let d = [[lam, 0.0, 0.0], [0.0, sigma, omega], [0.0, -omega, sigma]];
            let mut m = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    for k in 0..3 {
                        for l in 0..3 {
                            m[i][j] += s[i][k] * d[k][l] * sinv[l][j];
                        }
                    }
                }
            }
            let mut sinv_y0 = [0.0; 3];
            for i in 0..3 {
                for j in 0..3 {
                    sinv_y0[i] += sinv[i][j] * y0[j];
                }
            }
            Linear {
                m,
                s,
                sinv_y0,
                lam,
                sigma,
                omega,
            }
        }

        fn f(&self, y: &[f64], dy: &mut [f64]) {
            for i in 0..3 {
                dy[i] = (0..3).map(|j| self.m[i][j] * y[j]).sum();
            }
        }

        fn exact(&self, t: f64) -> [f64; 3] {
            let w = self.sinv_y0;
            let (c, s) = ((self.omega * t).cos(), (self.omega * t).sin());
            let e = (self.sigma * t).exp();
            let v = [
                (self.lam * t).exp() * w[0],
                e * (c * w[1] + s * w[2]),
                e * (-s * w[1] + c * w[2]),
            ];
            let mut y = [0.0; 3];
            for i in 0..3 {
                y[i] = (0..3).map(|k| self.s[i][k] * v[k]).sum();
            }
            y
        }
    }

    fn max_err(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    }

    /// Radau IIA converges at its stated order 5 on a linear system with eigenvalues −1 and
    /// −2 ± 3i: halving h divides the error at t = 1 by 2⁵ = 32. Accepted 28–36: at
    /// h = 0.05…0.0125 (h|λ| ≤ 0.18) the next term of the error expansion is below 12 %, and
    /// the errors (1e-8…1e-11) are far above rounding.
    #[test]
    fn radau_converges_at_order_five_on_a_linear_system() {
        let sys = Linear::new(-1.0, -2.0, 3.0, [1.0, -0.5, 0.25]);
        let cfg = RadauConfig {
            rtol: 1e-13,
            atol: 1e-15,
            max_step: 1.0,
        };
        let err = |h: f64| {
            let mut r = Radau5::new(3, cfg);
            let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| {
                sys.f(y, dy);
                true
            };
            r.restart(0.0, &[1.0, -0.5, 0.25], 1.0, &mut f).unwrap();
            let n = (1.0 / h).round() as usize;
            for _ in 0..n {
                r.step_fixed(h, &mut f).unwrap();
            }
            max_err(r.y(), &sys.exact(1.0))
        };
        let e = [err(0.05), err(0.025), err(0.0125)];
        for w in e.windows(2) {
            let ratio = w[0] / w[1];
            assert!((28.0..36.0).contains(&ratio), "errors {e:?}: ratio {ratio}");
        }
    }

    /// On a stiff linear system (eigenvalues −1e6 and −1 ± 2i) the adaptive method meets its
    /// tolerance with steps far above the stiff mode's 2.8e-6 s explicit limit: the error at
    /// t = 5 is within 10·rtol of the solution's size (the global error of a locally controlled
    /// method is a small multiple of the tolerance), in fewer than 2,000 steps (RK4 would need
    /// 1.8e6).
    #[test]
    fn radau_takes_large_steps_on_a_stiff_linear_system() {
        let sys = Linear::new(-1e6, -1.0, 2.0, [1.0, 1.0, 1.0]);
        let cfg = RadauConfig {
            rtol: 1e-8,
            atol: 1e-12,
            max_step: 1.0,
        };
        let mut r = Radau5::new(3, cfg);
        let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| {
            sys.f(y, dy);
            true
        };
        r.restart(0.0, &[1.0, 1.0, 1.0], 1.0, &mut f).unwrap();
        while r.t() < 5.0 {
            r.step(5.0, &mut f).unwrap();
        }
        assert_eq!(r.t(), 5.0);
        let exact = sys.exact(5.0);
        let size = exact.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let e = max_err(r.y(), &exact);
        assert!(
            e < 10.0 * cfg.rtol * size.max(1e-3),
            "error {e:e}, size {size:e}"
        );
        assert!(r.stats.accepted < 2000, "{:?}", r.stats);
    }

    /// The dense output is the collocation polynomial: it passes through the step's end and,
    /// inside a step of ẏ = −y, is within O(h⁴) of e^{−t} (h = 0.1: bound 1e-5).
    #[test]
    fn dense_output_interpolates_inside_the_step() {
        let cfg = RadauConfig {
            rtol: 1e-12,
            atol: 1e-14,
            max_step: 0.1,
        };
        let mut r = Radau5::new(1, cfg);
        let mut f = |_t: f64, y: &[f64], dy: &mut [f64]| {
            dy[0] = -y[0];
            true
        };
        r.restart(0.0, &[1.0], 0.1, &mut f).unwrap();
        r.step_fixed(0.1, &mut f).unwrap();
        let mut out = [0.0];
        r.dense(0.1, &mut out);
        assert!((out[0] - r.y()[0]).abs() < 1e-15);
        for k in 1..10 {
            let t = 0.01 * k as f64;
            r.dense(t, &mut out);
            assert!((out[0] - (-t).exp()).abs() < 1e-5, "t = {t}: {}", out[0]);
        }
    }
}
