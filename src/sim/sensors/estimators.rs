//! The velocity estimators on a measured angle y (rad): the courseware's filtered difference
//! and the paper's sliding mode differentiator, each one step per control period T (s).
//!
//! The paper: a barrier-function integral sliding mode controller with a sliding mode
//! differentiator for the Quanser rotary flexible joint robot, *International Journal on
//! Smart Sensing and Intelligent Systems* (title and authors not confirmed; `docs/CONTROLLER.md`
//! gives what is known). Its differentiator is Eq. 46 there, (C6) in `docs/CONTROLLER.md` §3.

/// Gains of the sliding mode differentiator used as a velocity estimator (the paper's Eq. 46,
/// as the controller's own SMD, `docs/CONTROLLER.md` §3 (C6), here on a measured angle y, rad):
/// ```text
/// so = y − η,   η̇ = ko atan(γo so),   v̇ = (−v + ko atan(γo so)) / τo,   ŷ̇ = v
/// ```
/// (η, rad: the differentiator's tracking of y; v, rad/s: the estimate). The paper's
/// ko = 1000 rad/s, γo = 100 rad⁻¹, τo = 1e-4 s are for its 1e-5 s loop; forward Euler at a
/// period T is stable only for ko γo T < 2 and T/τo < 2 ([`smd_euler_poles`]), so the
/// estimator has its own gains (`[sensors] smd_*`; defaults [`SmdGains::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmdGains {
    /// ko, rad/s: the largest rate η can follow is ko π/2 (atan's limit).
    pub ko: f64,
    /// γo, rad⁻¹: the slope of the atan; |γo so| ≪ 1 is its linear region.
    pub gamma: f64,
    /// τo, s: the output low-pass's time constant.
    pub tau: f64,
}

impl Default for SmdGains {
    /// Gains for a 1 kHz rig and the SRV02's motion. ko = 50 rad/s: η follows rates up to
    /// ko π/2 = 79 rad/s, 4.6× the 17 rad/s the SRV02's load shaft reaches at 10 V (a faster
    /// rate leaves the estimate at ko π/2). γo = 10 rad⁻¹: ko γo = 500 s⁻¹, so the η loop's
    /// linearised Euler pole 1 − ko γo T is 0.5 at 1 kHz (0 at 500 Hz; stable for T < 4 ms),
    /// and its linear region |so| ≲ 1/γo = 0.1 rad holds 65 counts of a 4096-count encoder, so
    /// a count's step is differentiated linearly and smoothed by that pole. τo = 1/(2π·50) s =
    /// 3.18 ms: the output low-pass at the courseware filter's 50 Hz (pole 1 − T/τo = 0.69 at
    /// 1 kHz; stable for T < 6.4 ms). Of the gains tried on the 1 kHz rig with 4096-count
    /// encoders these gave LQR its smoothest voltage (docs/HARDWARE.md); the price is lag,
    /// 1/(ko γo) = 2 ms in the η loop on top of τo.
    fn default() -> Self {
        SmdGains {
            ko: 50.0,
            gamma: 10.0,
            tau: 1.0 / (std::f64::consts::TAU * 50.0),
        }
    }
}

/// The poles of the estimator's forward-Euler recursion (`smd_step`) at period T (s),
/// linearised about so = 0 (atan(γo so) ≈ γo so): [1 − ko γo T, 1 − T/τo] (dimensionless).
/// The recursion is triangular (η does not depend on v), so these are its eigenvalues, and it
/// is stable iff both lie in (−1, 1): 0 < ko γo T < 2 and τo > T/2. For ko γo T < 2 the η
/// loop also converges from any so on a held y, not only near 0: |so − ko T atan(γo so)| <
/// |so| for every so ≠ 0, as 0 < atan(x) < x for x > 0.
pub fn smd_euler_poles(g: &SmdGains, period: f64) -> [f64; 2] {
    [1.0 - g.ko * g.gamma * period, 1.0 - period / g.tau]
}

/// The filtered difference's coefficients at period T (s) for the cutoff ωc (rad/s):
/// a = (2 − ωc T)/(2 + ωc T) (dimensionless), b = 2 ωc/(2 + ωc T) (1/s) ([`filter_step`]).
#[derive(Clone, Copy, Debug)]
pub(super) struct FilterCoeffs {
    a: f64,
    b: f64,
}

impl FilterCoeffs {
    pub(super) fn new(cutoff: f64, period: f64) -> Self {
        let wt = cutoff * period;
        FilterCoeffs {
            a: (2.0 - wt) / (2.0 + wt),
            b: 2.0 * cutoff / (2.0 + wt),
        }
    }
}

/// One tick of the filtered difference of Quanser's courseware, H(s) = ωc s/(s + ωc)
/// (ωc = 2π·50 rad/s by default), discretized by the bilinear (Tustin) transform at the
/// period T, on the measured angle y (rad) with state [y_{k−1} (rad), v_{k−1} (rad/s)]:
/// ```text
/// v_k = a v_{k−1} + b (y_k − y_{k−1}),   a = (2 − ωc T)/(2 + ωc T),   b = 2 ωc/(2 + ωc T)
/// ```
/// Returns v_k. Its DC gain on a ramp is exactly 1 (b T/(1 − a) = 1), its gain at ω is
/// |H(e^{jωT})| (both tested). Source: the filter of Quanser's SRV02 courseware, as
/// `docs/HARDWARE.md` describes it.
#[inline]
pub(super) fn filter_step(st: &mut [f64; 2], y: f64, c: &FilterCoeffs) -> f64 {
    st[1] = c.a * st[1] + c.b * (y - st[0]);
    st[0] = y;
    st[1]
}

/// The differentiator's constants at period T: ko (rad/s), γo (rad⁻¹), ko T (rad), T/τo (1).
#[derive(Clone, Copy, Debug)]
pub(super) struct SmdStep {
    ko: f64,
    gamma: f64,
    ko_t: f64,
    t_tau: f64,
}

impl SmdStep {
    pub(super) fn new(g: &SmdGains, period: f64) -> Self {
        SmdStep {
            ko: g.ko,
            gamma: g.gamma,
            ko_t: g.ko * period,
            t_tau: period / g.tau,
        }
    }
}

/// One forward-Euler step of the paper's differentiator (Eq. 46; `docs/CONTROLLER.md` §3, C6;
/// [`SmdGains`]) at the period T, on the measured angle y_k (rad) with state
/// [η_{k−1} (rad), v_{k−1} (rad/s)]:
/// ```text
/// so,k = y_k − η_{k−1},   φ_k = ko atan(γo so,k)                      (rad/s)
/// η_k = η_{k−1} + T φ_k,   v_k = v_{k−1} + (T/τo)(φ_k − v_{k−1}),   ŷ̇_k = v_k
/// ```
/// Returns v_k. The step from t_{k−1} takes the sample y_k as soon as it arrives, so the
/// estimate has no extra period of lag. Linearised (atan(γo so) ≈ γo so) the recursion is
/// stable iff ko γo T < 2 and τo > T/2 ([`smd_euler_poles`]; the resolver refuses gains
/// outside). On a ramp y = w t with |w| < ko π/2 its steady state is exact: φ = w, so v = w,
/// with η lagging by so = tan(w/ko)/γo (tested); faster ramps leave v at most ko π/2.
#[inline]
pub(super) fn smd_step(st: &mut [f64; 2], y: f64, g: &SmdStep) -> f64 {
    let at = (g.gamma * (y - st[0])).atan();
    st[0] += g.ko_t * at;
    st[1] += g.t_tau * (g.ko * at - st[1]);
    st[1]
}

#[cfg(test)]
mod tests {
    use super::super::{SensorConfig, Sensors, VelocityEstimate};
    use super::*;

    fn filtered(cutoff: f64) -> SensorConfig {
        SensorConfig {
            encoder_counts: 0,
            noise: 0.0,
            seed: 0,
            velocity: VelocityEstimate::Filtered,
            cutoff,
            smd: SmdGains::default(),
        }
    }

    fn smd(smd: SmdGains) -> SensorConfig {
        SensorConfig {
            velocity: VelocityEstimate::Smd,
            smd,
            ..filtered(1.0)
        }
    }

    /// The differentiator on θ = w t (exact angles, α ≡ 0) for `ticks` ticks of T: the last
    /// measurement, and so = y − η entering the last tick.
    fn smd_on_ramp(g: SmdGains, w: f64, t: f64, ticks: u64) -> ([f64; 4], f64) {
        let mut s = Sensors::new(smd(g), 1, t);
        let (mut xm, mut so) = ([0.0; 4], 0.0);
        for k in 0..=ticks {
            let th = w * k as f64 * t;
            so = th - s.state[0][0][0];
            s.measure(k, &[th, w, th, w], &mut xm);
        }
        (xm, so)
    }

    /// On a ramp θ = w t with |w| < ko π/2 the discretized differentiator's steady state is
    /// exact: η advances by w T a tick, so ko atan(γo so) = w, so = tan(w/ko)/γo, and v (fed
    /// φ = w) settles at w. Checked with the default gains at 1 kHz in the linear region
    /// (w = 2 rad/s: γo so = 0.04) and deep in the nonlinear one (w = 60 rad/s, 76 % of the
    /// rate limit: γo so = 2.57), after 20 000 ticks (the slowest mode, so's, contracts by
    /// 1 − ko γo T/(1 + (γo so)²) = 0.93 a tick there, to e^-1300). v is within 1e-9 of w and
    /// so within 1e-9 of its value, relative (the recursion's round-off, ~1e-16 relative a
    /// tick, is damped, not accumulated); the linear law's so = w/(ko γo) = 0.12 rad would miss
    /// the nonlinear case's 0.257 rad by half. Past the limit (w = 100 > ko π/2 = 78.5) so
    /// grows without bound and v stays below ko π/2, within 0.1 %: the rate the estimator
    /// cannot follow.
    #[test]
    fn smd_steady_state_on_a_ramp_is_exact() {
        let (g, t) = (SmdGains::default(), 1e-3);
        for w in [2.0, -2.0, 60.0] {
            let (xm, so) = smd_on_ramp(g, w, t, 20_000);
            let want = (w / g.ko).tan() / g.gamma;
            assert!((xm[3] - w).abs() < 1e-9 * w.abs(), "w {w}: v = {}", xm[3]);
            assert!(
                (so - want).abs() < 1e-9 * want.abs(),
                "w {w}: so {so} vs {want}"
            );
            assert_eq!(xm[1], xm[3], "vα = 0 exactly on α ≡ 0");
        }
        let limit = g.ko * std::f64::consts::FRAC_PI_2;
        let (xm, so) = smd_on_ramp(g, 100.0, t, 20_000);
        assert!(xm[3] < limit && xm[3] > 0.999 * limit, "v {}", xm[3]);
        assert!(so > 100.0, "so {so}");
    }

    /// The linearised forward-Euler recursion's stability boundary, on each side: the poles are
    /// 1 − ko γo T and 1 − T/τo. Just inside (ko γo T = 1.98, T/τo = 1.98: poles −0.98) a
    /// 1e-6 rad step (γo so ≤ 1e-5: linear) dies out, so to below 1e-6 of the step after 1000
    /// ticks (0.98¹⁰⁰⁰ = 2e-9) and v to 1e-6 of its first swing; just outside (2.02, poles
    /// −1.02) both grow, by more than 1.02¹⁰⁰ / 2 = 3.6 over 100 ticks (the linear region still
    /// holds: 1e-6 · 7.2 rad).
    #[test]
    fn smd_euler_stability_boundary() {
        let t = 1e-3;
        for (a, stable) in [(1.98, true), (2.02, false)] {
            // ko γo T = a with the rate limit far away (ko = 1e3 rad/s), and T/τo = a for the
            // output; each loop on its own (the other at its deadbeat 1).
            for (g, which) in [
                (
                    SmdGains {
                        ko: 1e3,
                        gamma: a / (1e3 * t),
                        tau: t,
                    },
                    "η",
                ),
                (
                    SmdGains {
                        ko: 1e3,
                        gamma: 1.0 / (1e3 * t),
                        tau: t / a,
                    },
                    "v",
                ),
            ] {
                let p = smd_euler_poles(&g, t);
                assert_eq!(p.iter().all(|p| p.abs() < 1.0), stable, "{which} {p:?}");
                let mut s = Sensors::new(smd(g), 1, t);
                let mut xm = [0.0; 4];
                let mut hist = vec![];
                for k in 0..=1000u64 {
                    let th = if k == 0 { 0.0 } else { 1e-6 };
                    s.measure(k, &[th, 0.0, th, 0.0], &mut xm);
                    let so = th - s.state[0][0][0];
                    hist.push(if which == "η" { so } else { xm[3] });
                }
                let first = hist[1].abs().max(hist[2].abs());
                if stable {
                    assert!(
                        hist[1000].abs() < 1e-6 * first,
                        "{which} a {a}: {}",
                        hist[1000]
                    );
                } else {
                    assert!(
                        hist[101].abs().max(hist[102].abs()) > 3.6 * first,
                        "{which} a {a}"
                    );
                }
            }
        }
    }

    /// On a ramp θ = c t the filtered difference converges to c exactly (DC gain 1:
    /// b T/(1 − a) = 1), with the filter's time constant 1/ωc (after 20/ωc, e^-20 is left).
    #[test]
    fn velocity_filter_passes_a_ramp_exactly() {
        let (wc, t) = (2.0 * std::f64::consts::PI * 50.0, 1e-3);
        let mut s = Sensors::new(filtered(wc), 1, t);
        let (c, mut xm) = (0.7, [0.0; 4]);
        let n = (20.0 / wc / t).ceil() as u64 + 1;
        for k in 0..=n {
            let th = c * k as f64 * t;
            s.measure(k, &[th, c, th, c], &mut xm);
        }
        assert!((xm[3] - c).abs() < 1e-8 * c, "vθ = {}", xm[3]);
        // ẏ = vθ + vα with vα = 0 exactly on α ≡ 0.
        assert_eq!(xm[1], xm[3]);
    }

    /// On θ = sin(ωt) the filter's steady amplitude is the Tustin filter's gain
    /// |H(e^{jωT})| = ωc |2(z − 1)/((2 + ωcT) z − (2 − ωcT))| (z = e^{jωT}) within 1e-4 (the
    /// sampled peak misses the true one by at most 1 − cos(ωT/2) ≈ 5e-5 at ωT = 0.02), and
    /// close to the continuous ωc ω/√(ω² + ωc²) (the bilinear warping at ωT = 0.02: 1e-4).
    #[test]
    fn velocity_filter_gain_is_the_tustin_filters() {
        let (wc, t, w) = (2.0 * std::f64::consts::PI * 50.0, 1e-3, 20.0);
        let mut s = Sensors::new(filtered(wc), 1, t);
        let mut xm = [0.0; 4];
        let mut peak: f64 = 0.0;
        let n = 40_000u64;
        for k in 0..n {
            let th = (w * k as f64 * t).sin();
            s.measure(k, &[th, 0.0, th, 0.0], &mut xm);
            if k > n / 2 {
                peak = peak.max(xm[3].abs());
            }
        }
        let (c, sn) = ((w * t).cos(), (w * t).sin());
        let num = 2.0 * ((c - 1.0).powi(2) + sn * sn).sqrt();
        let (p, q) = (2.0 + wc * t, 2.0 - wc * t);
        let den = ((p * c - q).powi(2) + (p * sn).powi(2)).sqrt();
        let want = wc * num / den;
        assert!((peak / want - 1.0).abs() < 1e-4, "{peak} vs {want}");
        let cont = wc * w / (w * w + wc * wc).sqrt();
        assert!((want / cont - 1.0).abs() < 1e-4, "{want} vs {cont}");
    }
}
