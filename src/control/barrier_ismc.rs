//! The paper's controller: two integral sliding mode controllers with positive semi-definite
//! barrier functions, coupled by back-stepping, with a sliding mode differentiator for u̇
//! (paper Eqs. 14–46; `docs/CONTROLLER.md` writes them out and resolves the paper's gaps).

use serde::{Deserialize, Serialize};

use super::{stage0, Controller, Description, Eval, StageEval};
use crate::model::Coefficients;
use crate::model::State;
use crate::reference::RefSample;

/// Gains of the barrier ISMC + SMD; defaults are the paper's Table 2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BarrierIsmcGains {
    /// ε1: band of s1 (rad/s).
    pub eps1: f64,
    /// λ1: barrier gain of the link loop (rad/s²).
    pub lambda1: f64,
    /// c1 (s⁻²), c2 (s⁻¹): nominal link-loop feedback uo = ẍd − c1 e1 − c2 e2.
    pub c1: f64,
    pub c2: f64,
    /// ε2: band of s2 (rad/s).
    pub eps2: f64,
    /// λ2: barrier gain of the motor loop (rad/s²).
    pub lambda2: f64,
    /// c3 (s⁻²), c4 (s⁻¹): nominal motor-loop feedback on (e3, e4).
    pub c3: f64,
    pub c4: f64,
    /// ko: SMD gain (rad/s).
    pub ko: f64,
    /// γo: SMD slope (rad⁻¹).
    pub gamma_o: f64,
    /// τo: SMD low-pass time constant (s).
    pub tau_o: f64,
}

impl Default for BarrierIsmcGains {
    /// Paper Table 2.
    fn default() -> Self {
        BarrierIsmcGains {
            eps1: 0.01,
            lambda1: 1.0,
            c1: 16.0,
            c2: 8.0,
            eps2: 0.01,
            lambda2: 0.01,
            c3: 12.0,
            c4: 7.0,
            ko: 1000.0,
            gamma_o: 100.0,
            tau_o: 1e-4,
        }
    }
}

impl BarrierIsmcGains {
    /// The first gain that is not a finite number > 0, as (name, value).
    pub fn first_invalid(&self) -> Option<(&'static str, f64)> {
        [
            ("eps1", self.eps1),
            ("lambda1", self.lambda1),
            ("c1", self.c1),
            ("c2", self.c2),
            ("eps2", self.eps2),
            ("lambda2", self.lambda2),
            ("c3", self.c3),
            ("c4", self.c4),
            ("ko", self.ko),
            ("gamma_o", self.gamma_o),
            ("tau_o", self.tau_o),
        ]
        .into_iter()
        .find(|(_, v)| !(v.is_finite() && *v > 0.0))
    }
}

/// How the SMD's states start (`docs/CONTROLLER.md` §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SmdStart {
    /// η(0) = vo(0) = 0, as the paper writes it.
    Zero,
    /// vo(0) = u̇(0) and η(0) = u(0) − tan(u̇(0)/ko)/γo (u̇ from the nominal model without
    /// disturbance), so that the differentiator starts at its equilibrium: η̇(0) = u̇(0), v̇o(0) = 0.
    Consistent,
}

/// Barrier ISMC + SMD, evaluated on the nominal coefficients only.
///
/// Internal states z = [z1, z2, η, vo]. With x = [y, ẏ, θ, θ̇], reference (xd, ẋd, ẍd) and the
/// nominal a1n, b1n, F1n, F2n (`docs/CONTROLLER.md` §2–4, paper Eqs. 15–46):
/// ```text
/// e1 = x1 − xd,  e2 = x2 − ẋd                       (Eq. 15)
/// uo = ẍd − c1 e1 − c2 e2                           (Eq. 25)
/// s1 = e2 + z1,  ż1 = c1 e1 + c2 e2                 (Eqs. 18, 21)
/// us = −λ1 s1 / (ε1 − |s1|)                         (Eq. 26, PSBF)
/// u  = (uo + us) / a1n                              (Eq. 17)
/// so = u − η,  η̇ = ko atan(γo so),  v̇o = (−vo + ko atan(γo so)) / τo,  u̇̂ = vo   (Eq. 46)
/// vc = x1 − x3,  e3 = vc − u,  e4 = (x2 − x4) − u̇̂  (Eqs. 12, 27)
/// Fn = (a1n − b1n) vc + F1n x4                      (Eq. 29)
/// Vmn = −Fn − c3 e3 − c4 e4                         (Eqs. 37, 45, K on (e3, e4) only)
/// s2 = e4 + z2,  ż2 = c3 e3 + c4 e4                 (Eqs. 31, 34)
/// Vms = −λ2 s2 / (ε2 − |s2|)                        (Eq. 35)
/// Vm = −(Vmn + Vms) / F2n                           (Eq. 30)
/// ```
/// Start: z1(0) = −e2(0), z2(0) = −e4(0) (so s1(0) = s2(0) = 0), SMD per [`SmdStart`].
///
/// Barrier escape: the law above holds for |s| < ε. At |s| ≥ ε (which the continuous law
/// forbids but a discrete integration can reach) the evaluation is flagged `escaped` and s is
/// replaced by sign(s)·κ·ε, κ = `barrier_clamp` (default 0.999), so the output stays finite
/// (1/(1 − κ) = 1000 times the unit barrier gain) and pushes back with the right sign. This
/// keeps a run finite and reportable, not on track: with the paper's gains the clamped push
/// (999·λ2 = 9.99 rad/s², about 0.14 V) is far too weak to bring s2 back, and the raw-reference
/// scenarios diverge after their escape. The simulator counts escapes and stops the run if the
/// scenario asks it to.
///
/// Stiffness: the SMD linearised about so = 0 has the eigenvalue −ko·γo = −1e5 s⁻¹ (paper
/// gains), so explicit RK4 (stability limit h·|λ| ≤ 2.785) needs h ≤ 2.78e-5 s; see
/// [`Controller::max_stable_step`].
#[derive(Clone, Debug)]
pub struct BarrierIsmc {
    gains: BarrierIsmcGains,
    /// The controller's nominal model.
    nominal: Coefficients,
    smd_start: SmdStart,
    /// κ of the escape clamp, in (0, 1).
    pub barrier_clamp: f64,
    /// 1/a1n, 1/F2n, 1/τo: the law's divisions by constants, done once (the gains and the
    /// nominal model are fixed at construction for this reason).
    inv: [f64; 3],
}

/// Index of each internal state in z.
const Z1: usize = 0;
const Z2: usize = 1;
const ETA: usize = 2;
const VO: usize = 3;

/// −λ s/(ε − |s|) for |s| < ε; past the band s is clamped to sign(s)·κ·ε. Returns the value
/// and whether s had escaped.
#[inline]
pub(crate) fn barrier(s: f64, eps: f64, lambda: f64, kappa: f64) -> (f64, bool) {
    if s.abs() < eps {
        (-lambda * s / (eps - s.abs()), false)
    } else {
        let sc = s.signum() * kappa * eps;
        (-lambda * sc / (eps - kappa * eps), true)
    }
}

impl BarrierIsmc {
    pub fn new(gains: BarrierIsmcGains, nominal: Coefficients, smd_start: SmdStart) -> Self {
        BarrierIsmc {
            gains,
            nominal,
            smd_start,
            barrier_clamp: 0.999,
            inv: [1.0 / nominal.a1, 1.0 / nominal.f2, 1.0 / gains.tau_o],
        }
    }

    /// The gains (fixed at construction).
    pub fn gains(&self) -> &BarrierIsmcGains {
        &self.gains
    }

    /// The nominal model the law uses (fixed at construction).
    pub fn nominal(&self) -> &Coefficients {
        &self.nominal
    }

    /// Virtual control u and its link-loop pieces (e1, e2, s1, escaped) at (x, r, z1).
    #[inline]
    fn virtual_control(&self, x: &State, r: &RefSample, z1: f64) -> (f64, f64, f64, f64, bool) {
        let g = &self.gains;
        let e1 = x[0] - r.xd;
        let e2 = x[1] - r.xd_dot;
        let uo = r.xd_ddot - g.c1 * e1 - g.c2 * e2;
        let s1 = e2 + z1;
        let (us, esc) = barrier(s1, g.eps1, g.lambda1, self.barrier_clamp);
        ((uo + us) * self.inv[0], e1, e2, s1, esc)
    }
}

impl BarrierIsmc {
    /// Internal states at the first sample (see the type's doc), for the SRV02 state x.
    pub fn init_states(&self, x: &State, r: &RefSample) -> [f64; 4] {
        let g = &self.gains;
        let n = &self.nominal;
        let mut z = [0.0; 4];
        let e2 = x[1] - r.xd_dot;
        z[Z1] = -e2;
        if self.smd_start == SmdStart::Consistent {
            // u(0) with s1(0) = 0 (us = 0), and u̇(0) from the nominal model without TL:
            // ė1 = e2, ė2 = a1n vc − ẍd, ṡ1 = ė2 + c1 e1 + c2 e2,
            // u̇ = (x⃛d − c1 ė1 − c2 ė2 + ∂us/∂s1 · ṡ1) / a1n, ∂us/∂s1 = −λ1/ε1 at s1 = 0.
            let (u, e1, _, _, _) = self.virtual_control(x, r, z[Z1]);
            let vc = x[0] - x[2];
            let e2_dot = n.a1 * vc - r.xd_ddot;
            let s1_dot = e2_dot + g.c1 * e1 + g.c2 * e2;
            let u_dot =
                (r.xd_dddot - g.c1 * e2 - g.c2 * e2_dot - g.lambda1 / g.eps1 * s1_dot) / n.a1;
            // On the SMD's manifold η̇ = ko atan(γo so) = u̇ and v̇o = 0: so(0) = tan(u̇/ko)/γo.
            // Past |u̇| ≥ ko·π/2 the differentiator cannot follow; start it at its limit.
            let ratio = (u_dot / g.ko).clamp(
                -0.999 * std::f64::consts::FRAC_PI_2,
                0.999 * std::f64::consts::FRAC_PI_2,
            );
            z[ETA] = u - ratio.tan() / g.gamma_o;
            z[VO] = u_dot;
        }
        let e4 = (x[1] - x[3]) - z[VO];
        z[Z2] = -e4;
        z
    }

    /// The law of the type's doc for one stage's state x = [y, ẏ, θ, θ̇], reference sample and
    /// internal states z = [z1, z2, η, vo]: writes ż into `zdot` (4 entries) and returns the
    /// input, the surfaces and their escape flags. [`Controller::eval`] is this for stage 0;
    /// the decentralized N-stage law ([`super::DecentralizedIsmc`]) runs it per stage.
    #[inline(always)]
    pub(crate) fn eval_stage(
        &self,
        x: &State,
        r: &RefSample,
        z: &[f64],
        zdot: &mut [f64],
    ) -> StageEval {
        let g = &self.gains;
        let n = &self.nominal;
        let (u, e1, e2, s1, esc1) = self.virtual_control(x, r, z[Z1]);
        // Sliding mode differentiator (Eq. 46).
        let phi = g.ko * (g.gamma_o * (u - z[ETA])).atan();
        let u_dot_hat = z[VO];
        // Motor loop.
        let vc = x[0] - x[2];
        let e3 = vc - u;
        let e4 = (x[1] - x[3]) - u_dot_hat;
        let fn_ = (n.a1 - n.b1) * vc + n.f1 * x[3];
        let vmn = -fn_ - g.c3 * e3 - g.c4 * e4;
        let s2 = e4 + z[Z2];
        let (vms, esc2) = barrier(s2, g.eps2, g.lambda2, self.barrier_clamp);
        let vm = -(vmn + vms) * self.inv[1];

        zdot[Z1] = g.c1 * e1 + g.c2 * e2;
        zdot[Z2] = g.c3 * e3 + g.c4 * e4;
        zdot[ETA] = phi;
        zdot[VO] = (phi - z[VO]) * self.inv[2];
        StageEval {
            u: vm,
            s: [s1, s2],
            escaped: [esc1, esc2],
        }
    }
}

impl Controller for BarrierIsmc {
    fn name(&self) -> String {
        "barrier_ismc".into()
    }

    fn describe(&self) -> Description {
        let g = &self.gains;
        let default = *g == BarrierIsmcGains::default()
            && self.smd_start == SmdStart::Zero
            && self.barrier_clamp == 0.999;
        Description {
            law: "the paper's barrier-function ISMC (back-stepping, two PSBF integral sliding surfaces) + sliding mode differentiator".into(),
            tuning: format!(
                "paper Table 2 ({}): ε1 = {}, λ1 = {}, c1 = {}, c2 = {}, ε2 = {}, λ2 = {}, c3 = {}, c4 = {}, ko = {}, γo = {}, τo = {}; SMD started {}",
                super::defaults_word(default),
                g.eps1,
                g.lambda1,
                g.c1,
                g.c2,
                g.eps2,
                g.lambda2,
                g.c3,
                g.c4,
                g.ko,
                g.gamma_o,
                g.tau_o,
                match self.smd_start {
                    SmdStart::Zero => "at zero (as the paper writes it)",
                    SmdStart::Consistent => "at its equilibrium (vo(0) = u̇(0), η̇(0) = vo(0))",
                }
            ),
        }
    }

    fn n_states(&self) -> usize {
        4
    }

    fn init(&self, _t0: f64, x: &[f64], r: &[RefSample], z: &mut [f64]) {
        z[..4].copy_from_slice(&self.init_states(&stage0(x), &r[0]));
    }

    #[inline]
    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], z: &[f64], out: &mut Eval) {
        out.stages[0] = self.eval_stage(&stage0(x), &r[0], &z[..4], &mut out.zdot[..4]);
    }

    fn bands(&self) -> Option<Vec<[f64; 2]>> {
        Some(vec![[self.gains.eps1, self.gains.eps2]])
    }

    fn max_stable_step(&self) -> Option<f64> {
        // RK4's real-axis stability limit over the fastest linearised rate of the
        // SMD (ko γo for η, 1/τo for vo).
        let rate = (self.gains.ko * self.gains.gamma_o).max(1.0 / self.gains.tau_o);
        Some(crate::numerics::RK4_REAL_STABILITY / rate)
    }

    /// s1 = z1 + e2 and s2 = z2 + e4 (`docs/CONTROLLER.md` C5, C12).
    fn surface_coordinates(&self) -> Vec<super::SurfaceCoordinate> {
        vec![
            super::SurfaceCoordinate {
                state: Z1,
                eps: self.gains.eps1,
            },
            super::SurfaceCoordinate {
                state: Z2,
                eps: self.gains.eps2,
            },
        ]
    }

    /// φ1 = e2 = ẏ − ẋd, φ2 = e4 = (ẏ − θ̇) − vo, as `BarrierIsmc::eval_stage` computes them.
    #[inline]
    fn surface_offset(&self, i: usize, x: &[f64], r: &[RefSample], z: &[f64]) -> f64 {
        if i == 0 {
            x[1] - r[0].xd_dot
        } else {
            (x[1] - x[3]) - z[VO]
        }
    }

    /// φ̇1 = ÿ − ẍd, φ̇2 = (ÿ − θ̈) − v̇o.
    #[inline]
    fn surface_offset_rate(&self, i: usize, xdot: &[f64], r: &[RefSample], zdot: &[f64]) -> f64 {
        if i == 0 {
            xdot[1] - r[0].xd_ddot
        } else {
            (xdot[1] - xdot[3]) - zdot[VO]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ArmParams;

    /// The states at the first sample and the law's evaluation there.
    fn eval_at(c: &BarrierIsmc, x: &State, r: &RefSample) -> (Eval, Vec<f64>) {
        let mut z = vec![0.0; c.n_states()];
        c.init(0.0, x.as_slice(), std::slice::from_ref(r), &mut z);
        let mut e = Eval::for_controller(c);
        c.eval(0.0, x.as_slice(), std::slice::from_ref(r), &z, &mut e);
        (e, z)
    }

    fn ctrl(start: SmdStart) -> BarrierIsmc {
        BarrierIsmc::new(
            BarrierIsmcGains::default(),
            ArmParams::paper().coefficients(),
            start,
        )
    }

    /// The integral states start so that s1(0) = s2(0) = 0: no reaching phase (`docs/CONTROLLER.md` §5).
    #[test]
    fn initial_states_put_both_surfaces_at_zero() {
        let x = State::new(0.01, 0.2, -0.03, 0.5);
        let r = RefSample {
            xd: 0.1,
            xd_dot: 0.3,
            xd_ddot: -0.2,
            xd_dddot: 0.7,
            xd_ddddot: 0.0,
        };
        for start in [SmdStart::Zero, SmdStart::Consistent] {
            let c = ctrl(start);
            let (e, _) = eval_at(&c, &x, &r);
            assert!(
                e.stages[0].s[0].abs() < 1e-15 && e.stages[0].s[1].abs() < 1e-12,
                "{start:?}: s = {:?}",
                e.stages[0].s
            );
        }
    }

    /// The consistent SMD start puts the differentiator at its equilibrium (η̇ = vo, v̇o = 0)
    /// with vo(0) = u̇(0): checked against a central difference of u
    /// along the nominal, disturbance-free motion. The barrier's |s1| kink makes the central
    /// difference O(h·|ṡ1|/ε1) accurate (≈ 4e-7 at h = 1e-9 s with |ṡ1| ≈ 4 rad/s²) and
    /// cancellation adds ~1e-8, hence the relative tolerance 1e-5.
    #[test]
    fn consistent_smd_start_estimates_u_dot() {
        let c = ctrl(SmdStart::Consistent);
        let n = c.nominal;
        let x = State::new(0.02, 0.1, 0.01, -0.4);
        let reference = crate::reference::Reference::Sine {
            amplitude: 0.6,
            freq_hz: 0.1,
            phase: 0.3,
            onset: 0.0,
        };
        let (e, z0) = eval_at(&c, &x, &reference.sample(0.0));
        assert!(
            (e.zdot[ETA] - z0[VO]).abs() < 1e-9 * z0[VO].abs().max(1.0),
            "η̇(0) = {} vs vo(0) = {}",
            e.zdot[ETA],
            z0[VO]
        );
        assert!(
            e.zdot[VO].abs() < 1e-6 * z0[VO].abs().max(1.0) / c.gains.tau_o,
            "v̇o(0) = {}",
            e.zdot[VO]
        );
        // u along the nominal trajectory: x advanced by h with the nominal link dynamics
        // (only x1, x2 enter u), z1 advanced by h ż1.
        let u_at = |h: f64| {
            let mut xh = x;
            xh[0] += h * x[1];
            xh[1] += h * n.a1 * (x[0] - x[2]);
            xh[2] += h * x[3];
            let z1 = z0[Z1] + h * e.zdot[Z1];
            c.virtual_control(&xh, &reference.sample(h), z1).0
        };
        let h = 1e-9;
        let fd = (u_at(h) - u_at(-h)) / (2.0 * h);
        assert!(
            ((z0[VO] - fd) / fd).abs() < 1e-5,
            "vo(0) = {} vs du/dt = {fd}",
            z0[VO]
        );
    }

    /// At |s| ≥ ε the evaluation is flagged and the barrier term is the clamped finite value
    /// with the sign that pushes s back.
    #[test]
    fn barrier_escape_is_flagged_and_finite() {
        let (v, esc) = barrier(0.02, 0.01, 1.0, 0.999);
        assert!(esc && v.is_finite() && v < 0.0 && (v + 999.0).abs() < 1e-9);
        let (v, esc) = barrier(-0.01, 0.01, 1.0, 0.999);
        assert!(esc && v > 0.0);
        let (v, esc) = barrier(0.005, 0.01, 1.0, 0.999);
        assert!(
            !esc && (v + 1.0).abs() < 1e-12,
            "inside: −λ s/(ε−|s|) = −1 at s = ε/2"
        );
    }
}
