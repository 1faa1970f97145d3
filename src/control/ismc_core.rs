//! The back-stepping integral sliding mode structure of the paper (`docs/CONTROLLER.md`), with the two
//! switching terms left open, so that the sliding-mode baselines use exactly the barrier
//! ISMC's sliding surfaces, nominal feedback and sliding mode differentiator and differ only
//! in the switching law. A test checks that this core, closed with the barrier function,
//! reproduces [`super::BarrierIsmc`] to round-off.
//!
//! With x = [y, ẏ, θ, θ̇], the reference (xd, ẋd, ẍd) and the nominal a1n, b1n, F1n, F2n:
//! ```text
//! e1 = x1 − xd,  e2 = x2 − ẋd,  uo = ẍd − c1 e1 − c2 e2,  s1 = e2 + z1,  ż1 = c1 e1 + c2 e2
//! u  = (uo + us(s1)) / a1n                                 us: link switching term, rad/s²
//! η̇ = ko atan(γo (u − η)),  v̇o = (−vo + ko atan(γo (u − η)))/τo,  u̇̂ = vo          (SMD)
//! vc = x1 − x3,  e3 = vc − u,  e4 = (x2 − x4) − u̇̂
//! Vmn = −(a1n − b1n) vc − F1n x4 − c3 e3 − c4 e4,  s2 = e4 + z2,  ż2 = c3 e3 + c4 e4
//! Vm = −(Vmn + Vms(s2)) / F2n                              Vms: motor switching term, rad/s²
//! ```
//! On the sliding surfaces ṡ1 = us + δ1 and ṡ2 = Vms + δ2 with the matched perturbations
//! δ1 = TL + (a1 − a1n) vc + a1n e3 and δ2 = TL + (a1 − a1n − b1 + b1n) vc − d(u̇̂)/dt.
//! States z = [z1, z2, η, vo] in slots 0..4 of z; z1(0) = −e2(0),
//! z2(0) = −e4(0) (s1(0) = s2(0) = 0: no reaching phase), η(0) = vo(0) = 0 (the paper's SMD
//! start).

use serde::{Deserialize, Serialize};

use super::Eval;
use crate::model::Coefficients;
use crate::model::State;
use crate::reference::RefSample;

/// The surfaces' and the SMD's gains; defaults are the paper's Table 2 (as for the barrier
/// ISMC: the baselines keep them so that only the switching law differs). A law's gains
/// flatten it into their own table, which refuses unknown keys (serde supports that
/// combination only when the flattened struct does not refuse them itself, hence no
/// `deny_unknown_fields` here; `tests/baselines.rs` pins the refusal).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SurfaceGains {
    /// c1 (s⁻²), c2 (s⁻¹): nominal link-loop feedback uo = ẍd − c1 e1 − c2 e2 and the
    /// integral ż1 = c1 e1 + c2 e2 (paper Eqs. 21, 25).
    pub c1: f64,
    pub c2: f64,
    /// c3 (s⁻²), c4 (s⁻¹): the same on the motor loop's (e3, e4) (paper Eqs. 34, 37).
    pub c3: f64,
    pub c4: f64,
    /// ko (rad/s), γo (rad⁻¹), τo (s): the SMD's gain, slope and low-pass time constant
    /// (paper Eq. 46).
    pub ko: f64,
    pub gamma_o: f64,
    pub tau_o: f64,
}

impl Default for SurfaceGains {
    fn default() -> Self {
        SurfaceGains {
            c1: 16.0,
            c2: 8.0,
            c3: 12.0,
            c4: 7.0,
            ko: 1000.0,
            gamma_o: 100.0,
            tau_o: 1e-4,
        }
    }
}

impl SurfaceGains {
    /// Every gain must be a finite number > 0; returns the first offending (name, value).
    pub fn first_invalid(&self) -> Option<(&'static str, f64)> {
        self.first_invalid_with(&[])
    }

    /// As [`SurfaceGains::first_invalid`], then over a controller's own switching gains.
    pub fn first_invalid_with(&self, extra: &[(&'static str, f64)]) -> Option<(&'static str, f64)> {
        [
            ("c1", self.c1),
            ("c2", self.c2),
            ("c3", self.c3),
            ("c4", self.c4),
            ("ko", self.ko),
            ("gamma_o", self.gamma_o),
            ("tau_o", self.tau_o),
        ]
        .iter()
        .chain(extra)
        .copied()
        .find(|(_, v)| !(v.is_finite() && *v > 0.0))
    }

    /// RK4's stability limit for the SMD's fast linearised rates (as the barrier ISMC).
    pub fn max_stable_step(&self) -> f64 {
        crate::numerics::RK4_REAL_STABILITY / (self.ko * self.gamma_o).max(1.0 / self.tau_o)
    }
}

pub(crate) const Z1: usize = 0;
pub(crate) const Z2: usize = 1;
pub(crate) const ETA: usize = 2;
pub(crate) const VO: usize = 3;

/// Initial states: s1(0) = s2(0) = 0, SMD at zero (written into slots 0..4 of `z`).
pub(crate) fn init(x: &State, r: &RefSample, z: &mut [f64]) {
    z[Z1] = -(x[1] - r.xd_dot);
    z[Z2] = -(x[1] - x[3]);
}

/// Evaluates the structure with the switching terms `us(s1)` (rad/s²) and `vms(s2)`
/// (rad/s²), written into `out` (rates of slots 0..4, stage 0's u and (s1, s2)).
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn eval(
    g: &SurfaceGains,
    n: &Coefficients,
    x: &State,
    r: &RefSample,
    z: &[f64],
    us: impl FnOnce(f64) -> f64,
    vms: impl FnOnce(f64) -> f64,
    out: &mut Eval,
) {
    let e1 = x[0] - r.xd;
    let e2 = x[1] - r.xd_dot;
    let uo = r.xd_ddot - g.c1 * e1 - g.c2 * e2;
    let s1 = e2 + z[Z1];
    let u = (uo + us(s1)) / n.a1;
    let phi = g.ko * (g.gamma_o * (u - z[ETA])).atan();
    let vc = x[0] - x[2];
    let e3 = vc - u;
    let e4 = (x[1] - x[3]) - z[VO];
    let fn_ = (n.a1 - n.b1) * vc + n.f1 * x[3];
    let vmn = -fn_ - g.c3 * e3 - g.c4 * e4;
    let s2 = e4 + z[Z2];
    let vm = -(vmn + vms(s2)) / n.f2;
    let zdot = &mut out.zdot[..4];
    zdot[Z1] = g.c1 * e1 + g.c2 * e2;
    zdot[Z2] = g.c3 * e3 + g.c4 * e4;
    zdot[ETA] = phi;
    zdot[VO] = (-z[VO] + phi) / g.tau_o;
    out.set_stage0(vm, [s1, s2], [false, false]);
}

/// The design envelope both sliding-mode baselines take their gains from: twice the link
/// deflection and deflection rate that the paper's references demand of the nominal model,
/// α_ref = (ẍd − TL)/a1n and α̇_ref = (x⃛d − ṪL)/a1n, in the worst case over the references:
/// ```text
/// ᾱ = 2 (max|ẍd| + max|TL|)/|a1n|,   ᾱ̇ = 2 (max|x⃛d| + max|ṪL|)/|a1n|
/// ```
/// With the paper's sine and prefiltered square and TL = 0.35 sin(0.63 t): max|ẍd| = 2.598
/// rad/s² and max|x⃛d| = 20.31 rad/s³, both in the sine's 1 s C4 onset window (the square's
/// prefilter gives 2.553 and 13.15 after a ±35° switch), so ᾱ = 0.01496 rad (0.857°) and
/// ᾱ̇ = 0.1042 rad/s. `refs` are sampled every `dt` over
/// [0, `t_end`]; returns (ᾱ, ᾱ̇).
pub fn design_envelope(
    refs: &[crate::reference::Reference],
    tl_amplitude: f64,
    tl_omega: f64,
    a1n: f64,
    t_end: f64,
    dt: f64,
) -> (f64, f64) {
    let (mut x2, mut x3) = (0.0f64, 0.0f64);
    let n = (t_end / dt).round() as u64;
    for r in refs {
        for k in 0..=n {
            let s = r.sample(k as f64 * dt);
            x2 = x2.max(s.xd_ddot.abs());
            x3 = x3.max(s.xd_dddot.abs());
        }
    }
    (
        2.0 * (x2 + tl_amplitude) / a1n.abs(),
        2.0 * (x3 + tl_amplitude * tl_omega) / a1n.abs(),
    )
}

/// The paper's two references (smoothed sine, prefiltered square) and disturbance, for
/// [`design_envelope`] in the tuning tests.
#[cfg(test)]
pub(crate) fn paper_envelope(a1n: f64) -> (f64, f64) {
    use crate::reference::Reference;
    let a = 35f64.to_radians();
    let refs = [
        Reference::Sine {
            amplitude: a,
            freq_hz: 0.1,
            phase: 0.0,
            onset: 1.0,
        },
        Reference::PrefilteredSquare {
            amplitude: a,
            period: 10.0,
            omega_f: 4.0,
        },
    ];
    design_envelope(&refs, 0.35, 0.63, a1n, 20.0, 1e-5)
}

/// sign(s) with sign(0) = 0 (`f64::signum` gives ±1 at ±0, which would switch at s = 0).
#[inline]
pub(crate) fn sign(s: f64) -> f64 {
    if s > 0.0 {
        1.0
    } else if s < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{eval_single, init_single, BarrierIsmc, BarrierIsmcGains, SmdStart};
    use crate::model::ArmParams;

    /// The core closed with the barrier terms −λ s/(ε − |s|) is the paper's controller:
    /// voltage and every rate equal [`BarrierIsmc`]'s to 1e-12 relative (the same
    /// floating-point operations in the same order up to the association of Fn, so equal
    /// to a few ulps), at states inside the bands.
    #[test]
    fn core_with_barrier_terms_reproduces_the_barrier_ismc() {
        let bg = BarrierIsmcGains::default();
        let n = ArmParams::paper().coefficients();
        let b = BarrierIsmc::new(bg, n, SmdStart::Zero);
        let g = SurfaceGains::default();
        let r = RefSample {
            xd: 0.1,
            xd_dot: 0.3,
            xd_ddot: -0.2,
            xd_dddot: 0.7,
            xd_ddddot: 0.0,
        };
        for (i, x) in [
            State::new(0.1, 0.3, 0.1, 0.3),
            State::new(0.102, 0.301, 0.0995, 0.2),
            State::new(0.09, 0.299, 0.1, 0.31),
        ]
        .iter()
        .enumerate()
        {
            let mut z = init_single(&b, 0.0, x, &r);
            z[ETA] = 1e-4 * i as f64;
            z[VO] = -0.003 * i as f64;
            let want = eval_single(&b, 0.0, x, &r, &z);
            assert!(!want.any_escaped(), "test states must be inside the bands");
            let mut got = Eval::new(1, 4);
            eval(
                &g,
                &n,
                x,
                &r,
                &z,
                |s| -bg.lambda1 * s / (bg.eps1 - s.abs()),
                |s| -bg.lambda2 * s / (bg.eps2 - s.abs()),
                &mut got,
            );
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-9);
            assert!(
                close(got.stages[0].u, want.stages[0].u),
                "vm {} vs {}",
                got.stages[0].u,
                want.stages[0].u
            );
            for k in 0..4 {
                assert!(
                    close(got.zdot[k], want.zdot[k]),
                    "zdot[{k}] {} vs {}",
                    got.zdot[k],
                    want.zdot[k]
                );
            }
            assert_eq!(got.stages[0].s, want.stages[0].s);
        }
    }

    /// The envelope: for the prefiltered square alone it matches the closed forms of the
    /// prefilter's extrema (max|ẍd| = 2A·ωf²·e^{−q}(q²/2 − q³/6) at q = 3 − √3, = 2A·ωf²·0.130602;
    /// max|x⃛d| = 2A·ωf³·0.168181, from a dense scan of e^{−q}(q − q² + q³/6)) to 1e-5 relative
    /// (sampling at 1e-5 s misses a smooth maximum by ~(ωf·dt)² ≈ 2e-9; the constants carry 6
    /// digits); for both paper references it is the documented ᾱ = 0.01496 rad, ᾱ̇ = 0.1042
    /// rad/s (the sine's onset window dominates), to the 4 digits the docs give.
    #[test]
    fn design_envelope_of_the_paper_references() {
        use crate::reference::Reference;
        let n = ArmParams::paper().coefficients();
        let a = 35f64.to_radians();
        let square = [Reference::PrefilteredSquare {
            amplitude: a,
            period: 10.0,
            omega_f: 4.0,
        }];
        let (al, ald) = design_envelope(&square, 0.35, 0.63, n.a1, 20.0, 1e-5);
        let want_al = 2.0 * (2.0 * a * 16.0 * 0.130602 + 0.35) / n.a1.abs();
        let want_ald = 2.0 * (2.0 * a * 64.0 * 0.168181 + 0.35 * 0.63) / n.a1.abs();
        assert!((al / want_al - 1.0).abs() < 1e-5, "ᾱ {al} vs {want_al}");
        assert!((ald / want_ald - 1.0).abs() < 1e-5, "ᾱ̇ {ald} vs {want_ald}");
        let (al, ald) = paper_envelope(n.a1);
        assert!(
            (al / 0.01496 - 1.0).abs() < 5e-4 && (ald / 0.1042 - 1.0).abs() < 5e-4,
            "ᾱ = {al}, ᾱ̇ = {ald}"
        );
    }

    #[test]
    fn sign_is_zero_at_zero() {
        assert_eq!(
            (sign(0.0), sign(-0.0), sign(1e-300), sign(-3.0)),
            (0.0, 0.0, 1.0, -1.0)
        );
    }
}
