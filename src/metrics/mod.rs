//! Performance metrics, each defined once and accumulated at every controller tick (so a spike
//! between recorded samples is not missed). Angles are reported in degrees, as in the paper.
//! With the stiff integrator (`timing.integrator = "stiff"`) the samples are every recorded
//! sample (the dense output at each `period_s`) and every accepted step's end, merged in time,
//! and the integrals below run over those times (`docs/CONTROLLER.md` §9).
//!
//! Definitions, for tick samples (t_k, e1_k, α_k, Vm_k), k = 0..N, t_N = T_end:
//! - `max_abs_e1_deg` = max_k |e1_k|; `max_abs_e1_deg_after_<a>s` the same over t_k ≥ a
//!   (a = [`MetricsConfig::e1_after`], default 0.5 s, written `0p5`; null if the run ends
//!   before a);
//! - `rms_e1_deg` = sqrt(∫ e1² dt / T_end);  `iae_e1` = ∫ |e1| dt (deg s);
//!   `ise_e1` = ∫ e1² dt (deg² s);  `itae_e1` = ∫ t |e1| dt (deg s²); integrals by the
//!   trapezoidal rule over the ticks;
//! - `max_abs_alpha_deg`, `max_abs_alpha_deg_after_<b>s` (b = [`MetricsConfig::alpha_after`],
//!   default 1 s, null if the run ends before b) for the deflection α = y − θ;
//! - `max_abs_vm` (V); `vm_total_variation_per_s` = Σ_k |Vm_k − Vm_{k−1}| / T_end (V/s, a
//!   chattering index: a smooth signal's is its mean |V̇m|); `vm_energy` = ∫ Vm² dt (V² s);
//! - `max_abs_s1_ratio`, `max_abs_s2_ratio` = max_k |s_i|/ε_i for barrier controllers, null
//!   otherwise;
//! - `barrier_escapes`: the number of escape episodes, an episode being a run of consecutive
//!   controller periods in which some evaluation of the law (RK4 stages included) found
//!   |s1| ≥ ε1 or |s2| ≥ ε2; `first_barrier_escape_s` the time of the first such evaluation
//!   (null if none).

use serde::{Deserialize, Serialize};

/// Thresholds of the metrics that exclude the initial transient.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Start (s) of the window of `max_abs_e1_deg_after_*`.
    pub e1_after: f64,
    /// Start (s) of the window of `max_abs_alpha_deg_after_*`.
    pub alpha_after: f64,
}

impl Default for MetricsConfig {
    /// 0.5 s and 1 s: after the smoothed references' onset transient (Tr = 1 s) has passed its
    /// steepest part, as the paper's zoomed figures do.
    fn default() -> Self {
        MetricsConfig {
            e1_after: 0.5,
            alpha_after: 1.0,
        }
    }
}

/// Formats a threshold for a metric's key: 0.5 → `0p5`, 1 → `1` (as `metrics.json` writes
/// `max_abs_e1_deg_after_0p5s`; the comparison builds the same keys with it).
pub fn key_seconds(v: f64) -> String {
    let s = format!("{v}");
    s.replace('.', "p").replace('-', "m")
}

/// The accumulated metrics of one run (see the module doc for the definitions).
#[derive(Clone, Debug, PartialEq)]
pub struct Metrics {
    pub config: MetricsConfig,
    pub max_abs_e1_deg: f64,
    /// `None` when the run ends before the window starts.
    pub max_abs_e1_deg_after: Option<f64>,
    pub rms_e1_deg: f64,
    pub iae_e1: f64,
    pub ise_e1: f64,
    pub itae_e1: f64,
    pub max_abs_alpha_deg: f64,
    /// `None` when the run ends before the window starts.
    pub max_abs_alpha_deg_after: Option<f64>,
    pub max_abs_vm: f64,
    pub vm_total_variation_per_s: f64,
    pub vm_energy: f64,
    pub max_abs_s1_ratio: Option<f64>,
    pub max_abs_s2_ratio: Option<f64>,
    pub barrier_escapes: u64,
    pub first_barrier_escape_s: Option<f64>,
    /// Simulated time covered, s.
    pub duration: f64,
}

impl Metrics {
    /// Key/value pairs in the order of `metrics.json` (null for absent values).
    pub fn entries(&self) -> Vec<(String, serde_json::Value)> {
        use serde_json::Value;
        let num = |v: f64| serde_json::Number::from_f64(v).map_or(Value::Null, Value::Number);
        let opt = |v: Option<f64>| v.map_or(Value::Null, num);
        vec![
            ("max_abs_e1_deg".into(), num(self.max_abs_e1_deg)),
            (
                format!(
                    "max_abs_e1_deg_after_{}s",
                    key_seconds(self.config.e1_after)
                ),
                opt(self.max_abs_e1_deg_after),
            ),
            ("rms_e1_deg".into(), num(self.rms_e1_deg)),
            ("iae_e1".into(), num(self.iae_e1)),
            ("ise_e1".into(), num(self.ise_e1)),
            ("itae_e1".into(), num(self.itae_e1)),
            ("max_abs_alpha_deg".into(), num(self.max_abs_alpha_deg)),
            (
                format!(
                    "max_abs_alpha_deg_after_{}s",
                    key_seconds(self.config.alpha_after)
                ),
                opt(self.max_abs_alpha_deg_after),
            ),
            ("max_abs_vm".into(), num(self.max_abs_vm)),
            (
                "vm_total_variation_per_s".into(),
                num(self.vm_total_variation_per_s),
            ),
            ("vm_energy".into(), num(self.vm_energy)),
            ("max_abs_s1_ratio".into(), opt(self.max_abs_s1_ratio)),
            ("max_abs_s2_ratio".into(), opt(self.max_abs_s2_ratio)),
            ("barrier_escapes".into(), Value::from(self.barrier_escapes)),
            (
                "first_barrier_escape_s".into(),
                opt(self.first_barrier_escape_s),
            ),
            ("duration_s".into(), num(self.duration)),
        ]
    }

    /// The metrics of a run from its stages' (N = 1: the stage's own, exactly): every metric's
    /// maximum over the stages, except `barrier_escapes` = the episodes in which any stage
    /// escaped (`escapes_any`) and `first_barrier_escape_s` = the earliest (`first_any`).
    pub fn over_stages(stages: &[Metrics], escapes_any: u64, first_any: Option<f64>) -> Metrics {
        let Some((first, rest)) = stages.split_first() else {
            return MetricsAcc::new(MetricsConfig::default(), false).finish();
        };
        if rest.is_empty() {
            return first.clone();
        }
        let max =
            |f: &dyn Fn(&Metrics) -> f64| stages.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
        let max_opt =
            |f: &dyn Fn(&Metrics) -> Option<f64>| stages.iter().filter_map(f).reduce(f64::max);
        Metrics {
            config: first.config,
            max_abs_e1_deg: max(&|m| m.max_abs_e1_deg),
            max_abs_e1_deg_after: max_opt(&|m| m.max_abs_e1_deg_after),
            rms_e1_deg: max(&|m| m.rms_e1_deg),
            iae_e1: max(&|m| m.iae_e1),
            ise_e1: max(&|m| m.ise_e1),
            itae_e1: max(&|m| m.itae_e1),
            max_abs_alpha_deg: max(&|m| m.max_abs_alpha_deg),
            max_abs_alpha_deg_after: max_opt(&|m| m.max_abs_alpha_deg_after),
            max_abs_vm: max(&|m| m.max_abs_vm),
            vm_total_variation_per_s: max(&|m| m.vm_total_variation_per_s),
            vm_energy: max(&|m| m.vm_energy),
            max_abs_s1_ratio: max_opt(&|m| m.max_abs_s1_ratio),
            max_abs_s2_ratio: max_opt(&|m| m.max_abs_s2_ratio),
            barrier_escapes: escapes_any,
            first_barrier_escape_s: first_any,
            duration: first.duration,
        }
    }

    /// The entries of an N-stage run's `metrics.json`: for N = 1 the stage's own
    /// ([`Metrics::entries`]); for N > 1 the run's metrics under the same keys (maxima over
    /// stages, [`Metrics::over_stages`]), then every stage's metric j = 1…N under `<key>_j`
    /// (python-control's MIMO convention: one stage reads as before), then
    /// `max_tip_position_error_mm` when the run measured it.
    pub fn run_entries(
        overall: &Metrics,
        stages: &[Metrics],
        max_tip_error_m: Option<f64>,
    ) -> Vec<(String, serde_json::Value)> {
        let mut e = overall.entries();
        if stages.len() > 1 {
            for (j, m) in stages.iter().enumerate() {
                e.extend(
                    m.entries()
                        .into_iter()
                        .filter(|(k, _)| k != "duration_s")
                        .map(|(k, v)| (format!("{k}_{}", j + 1), v)),
                );
            }
            if let Some(tip) = max_tip_error_m {
                let v = serde_json::Number::from_f64(tip * 1e3)
                    .map_or(serde_json::Value::Null, serde_json::Value::Number);
                e.push(("max_tip_position_error_mm".into(), v));
            }
        }
        e
    }

    /// `metrics.json`'s text: one object, keys in [`Metrics::entries`] order.
    pub fn to_json(&self) -> String {
        let map: serde_json::Map<String, serde_json::Value> = self.entries().into_iter().collect();
        serde_json::to_string_pretty(&serde_json::Value::Object(map))
            .expect("a JSON map serialises")
            + "\n"
    }
}

/// Running accumulator of [`Metrics`], fed once per tick. No allocation. Sums are kept in SI
/// units (rad, V) and without the trapezoid's ½ and the degree factors, which are applied once
/// in [`MetricsAcc::finish`].
#[derive(Clone, Debug)]
pub struct MetricsAcc {
    config: MetricsConfig,
    n: u64,
    t0: f64,
    /// The previous sample: t, |e1|, Vm.
    tp: f64,
    ep: f64,
    vp: f64,
    max_e1: f64,
    /// −1 until the window starts (a sentinel: |e1| ≥ 0), so no branch on an Option per tick.
    max_e1_after: f64,
    iae: f64,
    ise: f64,
    itae: f64,
    max_alpha: f64,
    max_alpha_after: f64,
    max_vm: f64,
    tv_vm: f64,
    energy_vm: f64,
    max_s: [f64; 2],
    with_surfaces: bool,
    escapes: u64,
    first_escape: Option<f64>,
}

impl MetricsAcc {
    /// `with_surfaces`: whether s-ratios will be given (barrier controllers).
    pub fn new(config: MetricsConfig, with_surfaces: bool) -> Self {
        MetricsAcc {
            config,
            n: 0,
            t0: 0.0,
            tp: 0.0,
            ep: 0.0,
            vp: 0.0,
            max_e1: 0.0,
            max_e1_after: -1.0,
            iae: 0.0,
            ise: 0.0,
            itae: 0.0,
            max_alpha: 0.0,
            max_alpha_after: -1.0,
            max_vm: 0.0,
            tv_vm: 0.0,
            energy_vm: 0.0,
            max_s: [0.0; 2],
            with_surfaces,
            escapes: 0,
            first_escape: None,
        }
    }

    /// One tick: time t (s), tip error e1 (rad), deflection α (rad), applied voltage (V) and
    /// the sliding variables' ratios |s_i|/ε_i.
    #[inline]
    pub fn push(&mut self, t: f64, e1: f64, alpha: f64, vm: f64, s_ratio: [f64; 2]) {
        // Plain comparisons, not f64::max: the loop has already stopped on any NaN, and these
        // compile to one compare-and-move each.
        let e = e1.abs();
        let a = alpha.abs();
        let v = vm.abs();
        if e > self.max_e1 {
            self.max_e1 = e;
        }
        if t >= self.config.e1_after && e > self.max_e1_after {
            self.max_e1_after = e;
        }
        if a > self.max_alpha {
            self.max_alpha = a;
        }
        if t >= self.config.alpha_after && a > self.max_alpha_after {
            self.max_alpha_after = a;
        }
        if v > self.max_vm {
            self.max_vm = v;
        }
        // Ratios are 0 for controllers without surfaces; whether they are reported is decided
        // in `finish`, so no branch on that here.
        let (r0, r1) = (s_ratio[0].abs(), s_ratio[1].abs());
        if r0 > self.max_s[0] {
            self.max_s[0] = r0;
        }
        if r1 > self.max_s[1] {
            self.max_s[1] = r1;
        }
        if self.n == 0 {
            self.t0 = t;
        } else {
            let (dt, ep, vp) = (t - self.tp, self.ep, self.vp);
            self.iae += dt * (ep + e);
            self.ise += dt * (ep * ep + e * e);
            self.itae += dt * (self.tp * ep + t * e);
            self.tv_vm += (vm - vp).abs();
            self.energy_vm += dt * (vp * vp + vm * vm);
        }
        self.n += 1;
        (self.tp, self.ep, self.vp) = (t, e, vm);
    }

    /// Records a barrier escape (an evaluation entering |s| ≥ ε) at time t.
    #[inline]
    pub fn escape(&mut self, t: f64) {
        self.escapes += 1;
        if self.first_escape.is_none() {
            self.first_escape = Some(t);
        }
    }

    pub fn finish(&self) -> Metrics {
        let duration = if self.n == 0 { 0.0 } else { self.tp - self.t0 };
        let per_s = |v: f64| if duration > 0.0 { v / duration } else { 0.0 };
        let d = 180.0 / std::f64::consts::PI;
        let ise = 0.5 * self.ise * d * d;
        Metrics {
            config: self.config,
            max_abs_e1_deg: self.max_e1 * d,
            max_abs_e1_deg_after: (self.max_e1_after >= 0.0).then(|| self.max_e1_after * d),
            rms_e1_deg: per_s(ise).sqrt(),
            iae_e1: 0.5 * self.iae * d,
            ise_e1: ise,
            itae_e1: 0.5 * self.itae * d,
            max_abs_alpha_deg: self.max_alpha * d,
            max_abs_alpha_deg_after: (self.max_alpha_after >= 0.0)
                .then(|| self.max_alpha_after * d),
            max_abs_vm: self.max_vm,
            vm_total_variation_per_s: per_s(self.tv_vm),
            vm_energy: 0.5 * self.energy_vm,
            max_abs_s1_ratio: self.with_surfaces.then_some(self.max_s[0]),
            max_abs_s2_ratio: self.with_surfaces.then_some(self.max_s[1]),
            barrier_escapes: self.escapes,
            first_barrier_escape_s: self.first_escape,
            duration,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Feeds e1 = A sin(2π t) (degrees given as radians), α = e1/2, Vm = V cos(2π t) over
    /// exactly one second at n ticks and checks each metric against its closed form:
    /// ∫|sin| = 2/π, ∫sin² = ½, ∫ t|sin(2πt)| dt = 1/π, total variation of cos over a period
    /// = 4, ∫cos² = ½. Tolerance 1e-5 relative: the trapezoidal rule's error on these smooth
    /// (or kink-at-sample) integrands at n = 20 000 is ~(2π/n)² ≈ 1e-7.
    #[test]
    fn metrics_on_sine_have_closed_forms() {
        let (a_deg, v) = (2.0f64, 3.0f64);
        let n = 20_000;
        let mut acc = MetricsAcc::new(
            MetricsConfig {
                e1_after: 0.5,
                alpha_after: 0.9,
            },
            true,
        );
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let e1 = a_deg.to_radians() * (2.0 * PI * t).sin();
            acc.push(
                t,
                e1,
                0.5 * e1,
                v * (2.0 * PI * t).cos(),
                [0.1 * t, -0.2 * t],
            );
        }
        let m = acc.finish();
        let close = |got: f64, want: f64, what: &str| {
            assert!(
                ((got - want) / want).abs() < 1e-5,
                "{what}: {got} vs {want}"
            )
        };
        close(m.max_abs_e1_deg, a_deg, "max e1");
        close(
            m.max_abs_e1_deg_after.unwrap(),
            a_deg,
            "max e1 after 0.5 s (the trough at 0.75 s)",
        );
        close(m.iae_e1, a_deg * 2.0 / PI, "IAE");
        close(m.ise_e1, a_deg * a_deg / 2.0, "ISE");
        close(m.rms_e1_deg, a_deg / 2f64.sqrt(), "RMS");
        close(m.itae_e1, a_deg / PI, "ITAE");
        close(m.max_abs_alpha_deg, a_deg / 2.0, "max alpha");
        // After 0.9 s, |sin(2πt)| peaks at t = 0.9: sin(1.8π) = −0.5878.
        close(
            m.max_abs_alpha_deg_after.unwrap(),
            a_deg / 2.0 * (1.8 * PI).sin().abs(),
            "max alpha after 0.9 s",
        );
        close(m.max_abs_vm, v, "max Vm");
        close(m.vm_total_variation_per_s, 4.0 * v, "TV");
        close(m.vm_energy, v * v / 2.0, "Vm energy");
        close(m.max_abs_s1_ratio.unwrap(), 0.1, "s1 ratio");
        close(m.max_abs_s2_ratio.unwrap(), 0.2, "s2 ratio");
        assert_eq!((m.barrier_escapes, m.first_barrier_escape_s), (0, None));
    }

    /// A run that ends before a window starts reports that window's maximum as null, not 0.
    #[test]
    fn window_after_the_run_is_null() {
        let mut acc = MetricsAcc::new(MetricsConfig::default(), false);
        for k in 0..=100 {
            acc.push(k as f64 * 1e-3, 0.01, 0.01, 0.0, [0.0; 2]);
        }
        let m = acc.finish();
        assert_eq!(
            (m.max_abs_e1_deg_after, m.max_abs_alpha_deg_after),
            (None, None)
        );
        assert!(m.to_json().contains("\"max_abs_e1_deg_after_0p5s\": null"));
    }

    /// The maximum is taken at every tick, so a one-tick spike is caught, and escapes keep the
    /// time of the first.
    #[test]
    fn spike_and_escapes_are_caught() {
        let mut acc = MetricsAcc::new(MetricsConfig::default(), false);
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let e = if k == 777 { 0.1 } else { 0.0 };
            acc.push(t, e, 0.0, 0.0, [0.0; 2]);
            if k == 300 || k == 600 {
                acc.escape(t);
            }
        }
        let m = acc.finish();
        assert!((m.max_abs_e1_deg - 0.1f64.to_degrees()).abs() < 1e-12);
        assert_eq!(m.barrier_escapes, 2);
        assert_eq!(m.first_barrier_escape_s, Some(0.3));
        assert_eq!(m.max_abs_s1_ratio, None);
        let json = m.to_json();
        assert!(
            json.contains("\"max_abs_e1_deg_after_0p5s\"")
                && json.contains("\"max_abs_alpha_deg_after_1s\"")
        );
        assert!(json.contains("\"max_abs_s1_ratio\": null"));
    }
}
