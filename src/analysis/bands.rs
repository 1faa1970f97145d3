//! The band rule of the barrier laws under a stiffness uncertainty (`flexarm analyze --bands`,
//! `docs/NLINK.md` §3): how wide the bands ε1, ε2 must be for the barrier to hold a ±δ error
//! of every spring, computed from the nominal model and the reference alone.
//!
//! The barrier −λ s/(ε − |s|) (paper Eqs. 21, 35) against a constant perturbation D of ṡ
//! settles at |s*| = ε D/(λ + D), where its slope is (λ/ε)(1 + D/λ)²; its slope at s = 0,
//! k = λ/ε, places the linear loop's poles (`flexarm analyze`). The rule keeps each loop's k of
//! the scenario's law (a linearly stable design) and makes λ large enough that the worst
//! perturbation fills at most the fraction ρ of the band (|s*| ≤ ρ ε, so the local slope stays
//! within k/(1 − ρ)² of the design's):
//! ```text
//! λ = max(λ°, D (1 − ρ)/ρ),   ε = λ/k
//! ```
//! with λ° the scenario's own λ (the rule only widens). The perturbations, per stage j, on the
//! nominal arm at the reference's points x_ref(t) (each link on its reference, yj = xd,j,
//! ẏj = ẋd,j, with the deflection the nominal model needs there, αj = α0,j − τflex,j/Kj,
//! τflex = M(yd) ẍd + h(yd, ẏd) as the vector law computes it) and the true springs K(1 ± δ):
//! - motor loop: D2,j = max_t |Δα̈j|, the deflection acceleration the spring error ΔK α adds
//!   (Δα̈ = Δÿ − Δθ̈ of the plant's own derivative, true minus nominal, at the same x and u);
//! - link loop: D1,j = max_t |Δÿj| plus what the motor loop's error feeds it. Inside its band
//!   the motor loop's error e3 = α − αd obeys ë3 + c4 ė3 + c3 e3 = ṡ2 (paper Eqs. 31, 34 with
//!   the SMD exact), so |e3| ≤ ‖h‖₁ ρ ε2 with h the impulse response of s/(s² + c4 s + c3)
//!   (a bound for any |s2| ≤ ρ ε2, in s); the links feel it through G = max_t ‖∂ÿ/∂α‖∞ (1/s²),
//!   so D1,j += G max_i ‖h_i‖₁ ρ ε2,i.
//!
//! Left out: the differentiator's lag (its error enters ṡ2 as v̇o − α̈d), the sampled loop (at
//! s* one held period changes s by T (λ/ε)(1 + D/λ)² s*; with ρ = ½ that is 4kT, 4e-3 at
//! k = 100 1/s and T = 1e-5 s) and the barrier's clamp. Everything is in SI: D in rad/s², λ in
//! rad/s², ε in rad/s.

use std::fmt::Write as _;

use nalgebra::Complex;

use super::linearize::ode_plant;
use super::set_number;
use crate::control::BarrierIsmcGains;
use crate::dynamics::{ChainModel, ControlModel};
use crate::error::{Error, Result};
use crate::plant::OdePlant;
use crate::scenario::{ControllerSpec, Scenario};

/// The rule's two choices; everything else comes from the scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BandRule {
    /// δ: the relative stiffness error to cover (0.2 for ±20 %), in (0, 1).
    pub delta: f64,
    /// ρ: the largest fraction of a band the worst perturbation may fill, in (0, 1).
    /// Default ½: the barrier's local slope stays within 4× its slope at s = 0.
    pub fill: f64,
    /// Reference points per second of the scenario's duration (at least 2 points). Default
    /// 200: every reference here is band-limited below 1 Hz.
    pub points_per_s: f64,
}

impl Default for BandRule {
    fn default() -> Self {
        BandRule {
            delta: 0.2,
            fill: 0.5,
            points_per_s: 200.0,
        }
    }
}

/// The rule's inputs and gains for one stage.
#[derive(Clone, Debug, PartialEq)]
pub struct StageBands {
    /// The scenario's gains of the stage (λ°, ε°, c3, c4 are read from them).
    pub given: BarrierIsmcGains,
    /// D1 without the motor-loop term: max |Δÿj| (rad/s²), and where along the reference (s).
    pub d1_spring: f64,
    pub d1_spring_t: f64,
    /// D2 = max |Δα̈j| (rad/s²) and its time (s).
    pub d2: f64,
    pub d2_t: f64,
    /// ‖h‖₁ of s/(s² + c4 s + c3) (s).
    pub h1: f64,
    /// D1 = d1_spring + G · max over stages i of ‖h_i‖₁ ρ ε2,i (rad/s²).
    pub d1: f64,
    /// The rule's gains: the scenario's with λ1, ε1, λ2, ε2 replaced.
    pub gains: BarrierIsmcGains,
}

/// The rule's result for a scenario.
#[derive(Clone, Debug)]
pub struct Bands {
    pub scenario: String,
    pub rule: BandRule,
    pub stages: Vec<StageBands>,
    /// G = max_t ‖∂ÿ/∂α‖∞ over the rows (1/s²): how the links feel the deflection error.
    pub g: f64,
    /// How many reference points the maxima are taken over.
    pub points: usize,
    /// Whether the scenario's loop is linearly stable at rest ([`super::analyze`]): the rule
    /// keeps its slopes λ/ε, so it presumes they stabilize the loop.
    pub linear_stable: bool,
}

impl Bands {
    /// One gain set for every stage: each of λ1, ε1, λ2, ε2 the largest the stages need (the
    /// slopes λ/ε are the stages' own, equal when the scenario gives one set of gains).
    pub fn envelope(&self) -> BarrierIsmcGains {
        let mut g = self.stages[0].gains.clone();
        for s in &self.stages[1..] {
            g.lambda1 = g.lambda1.max(s.gains.lambda1);
            g.eps1 = g.eps1.max(s.gains.eps1);
            g.lambda2 = g.lambda2.max(s.gains.lambda2);
            g.eps2 = g.eps2.max(s.gains.eps2);
        }
        g
    }

    /// The envelope's four gains, rounded up to four significant digits as `bands.md` gives
    /// them: `lambda1 = 15.62, eps1 = 0.1562, lambda2 = 19.5, eps2 = 0.195`.
    pub fn summary(&self) -> String {
        let e = self.envelope();
        format!(
            "lambda1 = {}, eps1 = {}, lambda2 = {}, eps2 = {}",
            sig(e.lambda1),
            sig(e.eps1),
            sig(e.lambda2),
            sig(e.eps2)
        )
    }

    /// `bands.md`: the inputs per stage, the gains, and a `[controller.gains]` table.
    pub fn markdown(&self) -> String {
        let r = &self.rule;
        let mut s = format!(
            "# Barrier bands for ±{:.0} % stiffness: {}\n\n\
             The rule (`docs/NLINK.md` §3): keep each loop's slope k = λ/ε of the scenario's law, and \
             make λ ≥ D (1 − ρ)/ρ so that the worst perturbation D fills at most ρ = {} of the band; \
             ε = λ/k. D from the nominal model along the reference ({} points), the true springs ×{} and ×{}.\n\n\
             | stage | D2 = max abs Δα̈ (rad/s²) at t (s) | spring part of D1 = max abs Δÿ (rad/s²) at t (s) | G (1/s²) | ‖h‖₁ (s) | D1 (rad/s²) | λ1 | ε1 (rad/s) | λ2 | ε2 (rad/s) |\n\
             |---|---|---|---:|---:|---:|---:|---:|---:|---:|\n",
            100.0 * r.delta,
            self.scenario,
            r.fill,
            self.points,
            1.0 - r.delta,
            1.0 + r.delta,
        );
        for (j, b) in self.stages.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {:.4} at {:.3} | {:.4} at {:.3} | {:.1} | {:.4} | {:.4} | {:.4} | {:.5} | {:.4} | {:.5} |",
                j + 1,
                b.d2,
                b.d2_t,
                b.d1_spring,
                b.d1_spring_t,
                self.g,
                b.h1,
                b.d1,
                b.gains.lambda1,
                b.gains.eps1,
                b.gains.lambda2,
                b.gains.eps2
            );
        }
        if !self.linear_stable {
            s.push_str(UNSTABLE_NOTE);
        }
        let e = self.envelope();
        let _ = write!(
            s,
            "\nOne set for every stage (the largest of each):\n\n```toml\n[controller.gains]\n\
             lambda1 = {}\neps1 = {}\nlambda2 = {}\neps2 = {}\n```\n\n\
             Left out (see the rule's derivation): the differentiator's lag, the sampling (one held \
             period changes s by 4kT·s* at ρ = ½), the barrier's clamp.\n",
            sig(e.lambda1),
            sig(e.eps1),
            sig(e.lambda2),
            sig(e.eps2)
        );
        s
    }
}

/// What `bands.md` and the command say when the rule's premise fails.
pub const UNSTABLE_NOTE: &str = "\n**Warning:** the scenario's loop is linearly unstable at rest (`flexarm analyze`): the rule keeps its slopes λ/ε, which do not stabilize it, so these bands do not make it robust. Raise the slope first (e.g. λ2 = 1 with ε2 = 0.01, `docs/NLINK.md` §1) and size the bands again.\n";

/// Four significant digits, rounded up (a band the rule gives is a lower bound).
fn sig(x: f64) -> String {
    let e = x.abs().log10().floor() as i32 - 3;
    let q = 10f64.powi(e);
    format!("{:.*}", (-e).max(0) as usize, (x / q).ceil() * q)
}

/// ‖h‖₁ = ∫|h(t)| dt of the impulse response of s/(s² + c4 s + c3) (s), by the trapezoid rule
/// on 2e5 steps over 40 time constants of the slower pole (truncation and quadrature below
/// 1e-8 relative).
pub fn e3_gain(c3: f64, c4: f64) -> f64 {
    let disc = Complex::new(c4 * c4 - 4.0 * c3, 0.0).sqrt();
    let p1 = (-c4 + disc) / 2.0;
    let p2 = (-c4 - disc) / 2.0;
    let slow = p1.re.abs().min(p2.re.abs());
    let t_end = 40.0 / slow;
    let n = 200_000;
    let dt = t_end / n as f64;
    let repeated = (p1 - p2).norm() < 1e-9 * p1.norm();
    let h = |t: f64| -> f64 {
        if repeated {
            ((1.0 + p1 * t) * (p1 * t).exp()).re
        } else {
            ((p1 * (p1 * t).exp() - p2 * (p2 * t).exp()) / (p1 - p2)).re
        }
    };
    let mut sum = 0.5 * (h(0.0).abs() + h(t_end).abs());
    for i in 1..n {
        sum += h(i as f64 * dt).abs();
    }
    sum * dt
}

/// The scenario's barrier-law gains per stage (vector, decentralized or single-stage barrier
/// ISMC), or an error naming the law.
fn law_gains(sc: &Scenario) -> Result<Vec<BarrierIsmcGains>> {
    let n = sc.n_stages();
    let per = match &sc.spec.controller {
        ControllerSpec::VectorIsmc(c) => c.gains.for_stages(n),
        ControllerSpec::DecentralizedIsmc(c) => c.gains.for_stages(n),
        ControllerSpec::BarrierIsmc(c) => Some(vec![c.gains.clone()]),
        _ => {
            return Err(Error::Usage(format!(
                "{}: --bands sizes the bands of a barrier law; the scenario's controller is '{}' (set controller.kind to vector_ismc, decentralized_ismc or barrier_ismc)",
                sc.source,
                sc.controller()?.name()
            )))
        }
    };
    per.ok_or_else(|| {
        Error::Usage(format!(
            "{}: controller.gains: give one table or one per stage ({n})",
            sc.source
        ))
    })
}

/// The analytic plant of `sc`'s arm with its springs ×`scale` (the URDF's nominal at 1).
fn plant_at(sc: &Scenario, scale: f64) -> Result<Box<dyn OdePlant>> {
    ode_plant(&set_number(sc, "plant.stiffness_scale", scale)?)
}

/// The rule (module doc) for `sc`'s law, arm and reference.
pub fn bands(sc: &Scenario, rule: &BandRule) -> Result<Bands> {
    let bad = |what: &str| Error::Usage(format!("--bands: {what}"));
    if !(rule.delta > 0.0 && rule.delta < 1.0) {
        return Err(bad(&format!(
            "δ = {}: give the stiffness error to cover as a fraction in (0, 1), e.g. 0.2 for ±20 %",
            rule.delta
        )));
    }
    if !(rule.fill > 0.0 && rule.fill < 1.0) {
        return Err(bad(&format!("ρ = {}: must lie in (0, 1)", rule.fill)));
    }
    let given = law_gains(sc)?;
    let n = sc.n_stages();
    let model = ControlModel::new(&ChainModel::new(&sc.arm)?);
    let mut nominal = plant_at(sc, 1.0)?;
    let mut soft = plant_at(sc, 1.0 - rule.delta)?;
    let mut stiff = plant_at(sc, 1.0 + rule.delta)?;
    let duration = sc.spec.timing.duration_s;
    let points = ((duration * rule.points_per_s).ceil() as usize).max(2);
    let u = vec![0.0; n];
    let (mut f0, mut f1, mut fp, mut fm) = (
        vec![0.0; 4 * n],
        vec![0.0; 4 * n],
        vec![0.0; 4 * n],
        vec![0.0; 4 * n],
    );
    let mut d1 = vec![(0.0, 0.0); n];
    let mut d2 = vec![(0.0, 0.0); n];
    let mut g: f64 = 0.0;
    for i in 0..points {
        let t = duration * i as f64 / (points - 1) as f64;
        let r: Vec<_> = sc.references.iter().map(|rf| rf.sample(t)).collect();
        let mut x = vec![0.0; 4 * n];
        for (j, rs) in r.iter().enumerate() {
            x[4 * j..4 * j + 4].copy_from_slice(&[rs.xd, rs.xd_dot, rs.xd, rs.xd_dot]);
        }
        let accel: Vec<f64> = r.iter().map(|rs| rs.xd_ddot).collect();
        let tau = model.spring_torques(&x, &accel);
        for j in 0..n {
            let s = model.stage(j);
            let alpha = s.rest_angle - tau[j] / s.stiffness;
            x[4 * j + 2] = x[4 * j] - alpha;
        }
        nominal.derivative(t, &x, &u, &mut f0);
        for p in [&mut soft, &mut stiff] {
            p.derivative(t, &x, &u, &mut f1);
            for j in 0..n {
                let dy = f1[4 * j + 1] - f0[4 * j + 1];
                let da = dy - (f1[4 * j + 3] - f0[4 * j + 3]);
                if dy.abs() > d1[j].0 {
                    d1[j] = (dy.abs(), t);
                }
                if da.abs() > d2[j].0 {
                    d2[j] = (da.abs(), t);
                }
            }
        }
        // ∂ÿ/∂α at fixed y, ẏ, θ̇, u: α = y − θ, so a column is −∂ÿ/∂θ (central differences;
        // the springs are linear in α, so the difference is exact to round-off).
        let mut jac = vec![0.0; n * n];
        for k in 0..n {
            let h = 1e-6;
            let mut xp = x.clone();
            xp[4 * k + 2] -= h;
            nominal.derivative(t, &xp, &u, &mut fp);
            xp[4 * k + 2] += 2.0 * h;
            nominal.derivative(t, &xp, &u, &mut fm);
            for row in 0..n {
                jac[row * n + k] = (fp[4 * row + 1] - fm[4 * row + 1]) / (2.0 * h);
            }
        }
        for row in jac.chunks_exact(n) {
            g = g.max(row.iter().map(|v| v.abs()).sum());
        }
    }
    let ratio = (1.0 - rule.fill) / rule.fill;
    // The motor loops first: their bands bound the error e3 every link feels.
    let motor: Vec<(f64, f64, f64)> = given
        .iter()
        .zip(&d2)
        .map(|(gv, d)| {
            let lambda2 = gv.lambda2.max(d.0 * ratio);
            let eps2 = lambda2 / (gv.lambda2 / gv.eps2);
            (lambda2, eps2, e3_gain(gv.c3, gv.c4))
        })
        .collect();
    let e3_max = motor
        .iter()
        .map(|(_, eps2, h1)| h1 * rule.fill * eps2)
        .fold(0.0, f64::max);
    let stages = (0..n)
        .map(|j| {
            let gv = &given[j];
            let (lambda2, eps2, h1) = motor[j];
            let d1_total = d1[j].0 + g * e3_max;
            let lambda1 = gv.lambda1.max(d1_total * ratio);
            let mut gains = gv.clone();
            gains.eps1 = lambda1 / (gv.lambda1 / gv.eps1);
            gains.lambda1 = lambda1;
            gains.lambda2 = lambda2;
            gains.eps2 = eps2;
            StageBands {
                given: gv.clone(),
                d1_spring: d1[j].0,
                d1_spring_t: d1[j].1,
                d2: d2[j].0,
                d2_t: d2[j].1,
                h1,
                d1: d1_total,
                gains,
            }
        })
        .collect();
    let linear_stable = super::analyze(sc, &super::Options::default())?.stable();
    Ok(Bands {
        g,
        linear_stable,
        scenario: sc.spec.name.clone(),
        rule: *rule,
        stages,
        points,
    })
}
