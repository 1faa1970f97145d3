//! The linear analysis of a scenario's closed loop (`flexarm analyze`, `docs/ANALYSIS.md`).
//!
//! The closed loop of a scenario (its plant's ODE, its law with the law's internal states:
//! integrators, surfaces, the sliding mode differentiator, filters) is linearized about a point
//! in two forms:
//! - the continuous loop ẇ = F(w), w = (x, z), F = (plant ẋ = f(t, x, u(x, r, z)), law ż):
//!   the Jacobian J = ∂F/∂w (s⁻¹), stable when every eigenvalue λ of J has Re λ < 0;
//! - the sampled loop's one-period map w_k → w_{k+1} at T = `timing.period_s`: u_k from the
//!   sample, held while the plant advances over T with its own integrator (`Plant::advance`)
//!   and the law's states are integrated with the sample held (forward Euler or RK4 substeps,
//!   as `timing.controller_integrator` says, `src/sim/sampled.rs`): the Jacobian Φ = ∂w_{k+1}/∂w_k,
//!   stable when every eigenvalue μ of Φ has |μ| < 1.
//!
//! Both Jacobians are central differences of the code's own functions
//! ([`crate::plant::OdePlant::derivative`], [`crate::plant::Plant::advance`],
//! [`crate::control::Controller::eval`]), never a hand copy of the equations: column k is
//! (G(w + h_k e_k) − G(w − h_k e_k)) / (2 h_k) with h_k = [`STEP`]·max(1, |w_k|). The
//! truncation error is O(h²) on the smooth terms; the barrier −λ s/(ε − |s|) is odd in s, so
//! its difference is −λ/(ε − |δs|), 1e-5 relative off its slope −λ/ε for ε = 0.01; the
//! round-off is about ε_mach·|G|/h ≈ 1e-9·|G|: for the SMD's rows (|∂F/∂w| ≈ 1e5 s⁻¹) a few
//! 1e-4 s⁻¹. All far below every margin this analysis reports (`docs/ANALYSIS.md`).
//!
//! What the linear model leaves out, and says so in its notes: saturation (the unsaturated law
//! is linearized; a point where the input is at its limit is flagged), a barrier law's clamp
//! (linearized inside its band |s| < ε, where the barrier −λ s/(ε − |s|) is smooth; its
//! slope at s = 0 is −λ/ε), sensors and actuator models (the exact state is fed back), and
//! the disturbance (an additive input: it does not enter the Jacobian). A rapier scenario has
//! no ODE: the analytic model of the same true arm is linearized in its place.
//!
//! Each eigenvalue's states are its participation factors p_i = |u_i v_i| / Σ|u_j v_j| (v the
//! right eigenvector, u the left one, both by inverse iteration on J − λI with complex
//! arithmetic): unit-free, unlike the eigenvector's own entries (rad beside V/s).

mod bands;
mod linearize;
mod plot;

pub use bands::{bands, e3_gain, BandRule, Bands, StageBands, UNSTABLE_NOTE};
use linearize::modes;
pub use linearize::{linearize, state_names, Linearization};

use std::path::Path;

use nalgebra::{Complex, DMatrix};

use crate::error::{Error, Result};
use crate::scenario::{Integrator, Scenario};
use crate::sim::Coupling;

/// Relative step of the central differences (see the module doc).
pub const STEP: f64 = 1e-7;

/// A participation share below this is not listed among a mode's states.
pub const SHARE_SHOWN: f64 = 0.1;

/// A mode whose rate is within this of the boundary (1/s) is on it: an open loop's rigid-body
/// mode (λ = 0, μ = 1) comes out at ±1e-15 from round-off, and no stable loop analysed here has
/// a margin this small (the slowest, motor PD on the vertical chain, has −0.08 1/s).
pub const MARGINAL_RATE: f64 = 1e-4;

/// The stability verdict at one point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Stable,
    /// A mode on the boundary within [`MARGINAL_RATE`] (an integrator, a rigid-body mode).
    Marginal,
    Unstable,
}

impl Verdict {
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Stable => "stable",
            Verdict::Marginal => "marginal",
            Verdict::Unstable => "unstable",
        }
    }
}

/// What to analyze besides the point at rest.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    /// Vary one field over a range (the locus).
    pub vary: Option<Vary>,
    /// Linearize at this many frozen points along the reference (t = i·duration/N,
    /// i = 1…N) instead of at rest.
    pub along: Option<usize>,
}

/// `FIELD=FROM..TO[:STEPS]`: a field path (as in sweep files) and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    pub field: String,
    pub values: Vec<f64>,
}

impl Vary {
    /// Parses `FIELD=FROM..TO[:STEPS]` (STEPS ≥ 2 values evenly spaced from FROM to TO
    /// inclusive, default 11).
    pub fn parse(s: &str) -> Result<Vary> {
        let bad = |why: &str| {
            Error::Usage(format!(
                "--vary '{s}': {why}; write FIELD=FROM..TO[:STEPS], e.g. plant.stiffness_scale=0.7..1.3:13"
            ))
        };
        let (field, range) = s.split_once('=').ok_or_else(|| bad("no '='"))?;
        let (range, steps) = match range.split_once(':') {
            Some((r, n)) => (
                r,
                n.trim()
                    .parse::<usize>()
                    .map_err(|_| bad("STEPS is not a whole number"))?,
            ),
            None => (range, 11),
        };
        let (a, b) = range.split_once("..").ok_or_else(|| bad("no '..'"))?;
        let num = |v: &str| v.trim().parse::<f64>().ok().filter(|x| x.is_finite());
        let (a, b) = match (num(a), num(b)) {
            (Some(a), Some(b)) => (a, b),
            _ => return Err(bad("FROM and TO must be finite numbers")),
        };
        if steps < 2 {
            return Err(bad("STEPS must be at least 2"));
        }
        if a == b {
            return Err(bad("FROM equals TO"));
        }
        let field = field.trim().to_string();
        if field.is_empty() {
            return Err(bad("no FIELD"));
        }
        let values = (0..steps)
            .map(|i| {
                // a(1 − f) + b f: FROM and TO exactly at the ends.
                let f = i as f64 / (steps - 1) as f64;
                a * (1.0 - f) + b * f
            })
            .collect();
        Ok(Vary { field, values })
    }
}

/// Which linearization decides stability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// The continuous loop's ODE (eigenvalues λ, s⁻¹; stable when Re λ < 0).
    Continuous,
    /// The sampled loop's one-period map (eigenvalues μ; stable when |μ| < 1).
    Sampled,
}

impl Form {
    pub fn name(self) -> &'static str {
        match self {
            Form::Continuous => "continuous",
            Form::Sampled => "sampled",
        }
    }
}

/// One eigenvalue of a linearization.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// λ (continuous, s⁻¹) or μ (sampled map, dimensionless).
    pub value: Complex<f64>,
    /// The continuous-time equivalent s⁻¹: λ itself, or ln(μ)/T (`None` for μ = 0).
    pub rate: Option<Complex<f64>>,
    /// The participation factors (share per state, summing to 1).
    pub participation: Vec<f64>,
}

impl Mode {
    /// Frequency |Im s|/2π (Hz) of the continuous equivalent.
    pub fn freq_hz(&self) -> Option<f64> {
        self.rate.map(|s| s.im.abs() / std::f64::consts::TAU)
    }

    /// Damping ratio −Re s/|s| of the continuous equivalent (`None` for s = 0).
    pub fn damping(&self) -> Option<f64> {
        self.rate
            .filter(|s| s.norm() > 0.0)
            .map(|s| -s.re / s.norm())
    }

    /// The distance past the stability boundary: Re λ (continuous) or |μ| − 1 (sampled);
    /// positive = unstable.
    pub fn margin(&self, form: Form) -> f64 {
        match form {
            Form::Continuous => self.value.re,
            Form::Sampled => self.value.norm() - 1.0,
        }
    }

    /// The states with a participation share of at least [`SHARE_SHOWN`], largest first.
    pub fn states<'a>(&self, names: &'a [String]) -> Vec<(&'a str, f64)> {
        let mut v: Vec<(&str, f64)> = names
            .iter()
            .zip(&self.participation)
            .filter(|(_, &p)| p >= SHARE_SHOWN)
            .map(|(n, &p)| (n.as_str(), p))
            .collect();
        v.sort_by(|a, b| b.1.total_cmp(&a.1));
        v
    }
}

/// The linearization at one point (one value of the varied field, or one frozen time).
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The varied field's value, the frozen time (s) along the reference, or 0 at rest.
    pub at: f64,
    /// The Jacobian of the continuous loop, J = ∂F/∂w (s⁻¹).
    pub jacobian: DMatrix<f64>,
    /// The Jacobian of the sampled loop's one-period map, Φ = ∂w_{k+1}/∂w_k.
    pub map: DMatrix<f64>,
    /// The period T of the map (s).
    pub period: f64,
    /// Eigenvalues of J, rightmost first.
    pub continuous: Vec<Mode>,
    /// Eigenvalues of Φ, largest modulus first.
    pub sampled: Vec<Mode>,
}

impl Point {
    /// The modes of `form`.
    pub fn modes(&self, form: Form) -> &[Mode] {
        match form {
            Form::Continuous => &self.continuous,
            Form::Sampled => &self.sampled,
        }
    }

    /// The least stable mode of `form` (largest margin).
    pub fn critical(&self, form: Form) -> &Mode {
        &self.modes(form)[0]
    }

    /// The stability margin of `form`: the largest [`Mode::margin`] (negative = stable).
    pub fn margin(&self, form: Form) -> f64 {
        self.critical(form).margin(form)
    }

    /// The band around the boundary within which a mode counts as on it ([`Verdict::Marginal`]):
    /// [`MARGINAL_RATE`] in 1/s, i.e. T·[`MARGINAL_RATE`] in |μ| − 1 for the map.
    pub fn marginal_band(&self, form: Form) -> f64 {
        match form {
            Form::Continuous => MARGINAL_RATE,
            Form::Sampled => MARGINAL_RATE * self.period,
        }
    }
}

/// What the points are laid along.
#[derive(Clone, Debug, PartialEq)]
pub enum Axis {
    /// One point, at rest.
    Rest,
    /// A field's values (at rest).
    Field(String),
    /// Frozen times along the reference (s).
    Time,
}

/// A scenario's linear analysis.
#[derive(Clone, Debug, PartialEq)]
pub struct Analysis {
    /// The scenario's name.
    pub scenario: String,
    /// The law's name.
    pub controller: String,
    /// The form that decides stability: the scenario's coupling.
    pub form: Form,
    pub axis: Axis,
    pub points: Vec<Point>,
    /// The state names: per stage y, ẏ, θ, θ̇ (stage number appended for N > 1), then the
    /// law's states.
    pub states: Vec<String>,
    /// What the linear model leaves out or assumes, for the report.
    pub notes: Vec<String>,
}

/// A boundary crossing along the axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Crossing {
    /// The axis value where the margin crosses zero (linear interpolation between the points).
    pub at: f64,
    /// Whether the loop becomes unstable (true) or stable (false) there.
    pub to_unstable: bool,
    /// The point past the crossing and its mode that crosses.
    pub point: usize,
}

impl Analysis {
    /// The first crossing of the stability boundary along the axis, if any.
    pub fn first_crossing(&self) -> Option<Crossing> {
        let m: Vec<f64> = self.points.iter().map(|p| p.margin(self.form)).collect();
        (1..m.len()).find_map(|i| {
            let (a, b) = (m[i - 1], m[i]);
            ((a < 0.0) != (b < 0.0)).then(|| {
                let (x0, x1) = (self.points[i - 1].at, self.points[i].at);
                Crossing {
                    at: x0 + (x1 - x0) * a / (a - b),
                    to_unstable: b >= 0.0,
                    point: if b >= 0.0 { i } else { i - 1 },
                }
            })
        })
    }

    /// Whether every point is stable in the deciding form (every margin below
    /// −[`Point::marginal_band`]).
    pub fn stable(&self) -> bool {
        self.points
            .iter()
            .all(|p| p.margin(self.form) < -p.marginal_band(self.form))
    }

    /// The verdict over every point: unstable if any point is, else marginal if any is.
    pub fn overall(&self) -> Verdict {
        let v: Vec<Verdict> = (0..self.points.len()).map(|i| self.verdict(i)).collect();
        if v.contains(&Verdict::Unstable) {
            Verdict::Unstable
        } else if v.contains(&Verdict::Marginal) {
            Verdict::Marginal
        } else {
            Verdict::Stable
        }
    }

    /// The verdict at point `i`.
    pub fn verdict(&self, i: usize) -> Verdict {
        let p = &self.points[i];
        let (m, band) = (p.margin(self.form), p.marginal_band(self.form));
        if m < -band {
            Verdict::Stable
        } else if m <= band {
            Verdict::Marginal
        } else {
            Verdict::Unstable
        }
    }

    /// Writes `eigenvalues.csv`, `locus.png` and `analysis.md` into `dir` (each atomically);
    /// returns the file names.
    pub fn write(&self, dir: &Path) -> Result<Vec<String>> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        crate::report::write_atomic(&dir.join("eigenvalues.csv"), self.csv().as_bytes())?;
        plot::locus(self, &dir.join("locus.png"))?;
        crate::report::write_atomic(&dir.join("analysis.md"), self.markdown().as_bytes())?;
        Ok(vec![
            "eigenvalues.csv".into(),
            "locus.png".into(),
            "analysis.md".into(),
        ])
    }

    /// The axis column's name in the CSV.
    fn axis_name(&self) -> &str {
        match &self.axis {
            Axis::Rest => "at",
            Axis::Field(f) => f,
            Axis::Time => "t_s",
        }
    }

    /// eigenvalues.csv: one row per eigenvalue of each form at each point.
    pub fn csv(&self) -> String {
        let mut s = format!(
            "{},form,index,re,im,modulus,rate_re_per_s,rate_im_per_s,freq_hz,damping,stable,states\n",
            csv_field(self.axis_name())
        );
        for p in &self.points {
            for form in [Form::Continuous, Form::Sampled] {
                for (i, m) in p.modes(form).iter().enumerate() {
                    let opt = |v: Option<f64>| v.map(|x| format!("{x:e}")).unwrap_or_default();
                    let states: Vec<String> = m
                        .states(&self.states)
                        .iter()
                        .map(|(n, p)| format!("{n}:{p:.2}"))
                        .collect();
                    s += &format!(
                        "{:e},{},{},{:e},{:e},{:e},{},{},{},{},{},{}\n",
                        p.at,
                        form.name(),
                        i,
                        m.value.re,
                        m.value.im,
                        m.value.norm(),
                        opt(m.rate.map(|r| r.re)),
                        opt(m.rate.map(|r| r.im)),
                        opt(m.freq_hz()),
                        opt(m.damping()),
                        m.margin(form) < -p.marginal_band(form),
                        csv_field(&states.join(" "))
                    );
                }
            }
        }
        s
    }

    /// analysis.md: the verdict, the margin, the least stable modes, the crossing, the notes.
    pub fn markdown(&self) -> String {
        let f = self.form;
        let mut s = format!(
            "# Linear analysis: {} ({})\n\n",
            self.scenario, self.controller
        );
        let boundary = match f {
            Form::Continuous => "Re λ < 0",
            Form::Sampled => "|μ| < 1",
        };
        s += &format!(
            "Deciding form: the **{}** loop (the scenario's coupling; stable when {boundary}). Both forms are in eigenvalues.csv.\n\n",
            f.name()
        );
        let at = |p: &Point| match &self.axis {
            Axis::Rest => "at rest".to_string(),
            Axis::Field(name) => format!("{name} = {}", fmt(p.at)),
            Axis::Time => format!("frozen at t = {} s", fmt(p.at)),
        };
        let verdicts: Vec<Verdict> = (0..self.points.len()).map(|i| self.verdict(i)).collect();
        let all = |v: Verdict| verdicts.iter().all(|&x| x == v);
        s += &format!(
            "**{}**",
            if all(Verdict::Stable) {
                "Stable at every point."
            } else if all(Verdict::Unstable) {
                "Unstable at every point."
            } else if all(Verdict::Marginal) {
                "Marginal at every point: a mode on the boundary (within 1e-4 1/s), such as an open loop's rigid-body mode."
            } else {
                "The verdict changes along the axis."
            }
        );
        s += "\n\n| point | verdict | margin | least stable mode | freq (Hz) | damping | states |\n|---|---|---|---|---|---|---|\n";
        for (p, v) in self.points.iter().zip(&verdicts) {
            let m = p.critical(f);
            s += &format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                at(p),
                v.name(),
                fmt_margin(m.margin(f), f),
                fmt_mode(m, f),
                m.freq_hz().map(|x| format!("{x:.3}")).unwrap_or_default(),
                m.damping().map(|x| format!("{x:.3}")).unwrap_or_default(),
                states_text(m, &self.states)
            );
        }
        s += "\nMargin: the largest Re λ (s⁻¹) of the continuous loop, or the largest |μ| − 1 of the sampled map; negative is stable, within 1e-4 s⁻¹ of zero (T·1e-4 for the map) marginal.\n";
        if let Some(c) = self.first_crossing() {
            let p = &self.points[c.point];
            let m = p.critical(f);
            s += &format!(
                "\n## Crossing\n\nThe loop becomes **{}** at {} ≈ {} (linear interpolation of the margin between the points). The mode that crosses: {} ({} Hz), in {}.\n",
                if c.to_unstable { "unstable" } else { "stable" },
                self.axis_name(),
                fmt(c.at),
                fmt_mode(m, f),
                m.freq_hz().map(|x| format!("{x:.3}")).unwrap_or_default(),
                states_text(m, &self.states)
            );
        } else if self.points.len() > 1 {
            s += "\nNo crossing of the stability boundary over the range.\n";
        }
        if let Some(p) = self.points.first() {
            s += &format!(
                "\n## Every eigenvalue ({}; one line per conjugate pair)\n\n| {} | freq (Hz) | damping | states |\n|---|---|---|---|\n",
                at(p),
                if f == Form::Continuous { "λ (s⁻¹)" } else { "μ" }
            );
            for m in p.modes(f).iter().filter(|m| m.value.im >= 0.0) {
                s += &format!(
                    "| {} | {} | {} | {} |\n",
                    fmt_mode(m, f),
                    m.freq_hz().map(|x| format!("{x:.3}")).unwrap_or_default(),
                    m.damping().map(|x| format!("{x:.3}")).unwrap_or_default(),
                    states_text(m, &self.states)
                );
            }
        }
        s += "\n## What the linear model assumes\n\n";
        for n in &self.notes {
            s += &format!("- {n}\n");
        }
        s += &format!(
            "- Jacobians: central differences of the code's own plant and law, relative step {STEP:e} (docs/ANALYSIS.md). States of a mode: participation factors |u_i v_i| (shares ≥ {SHARE_SHOWN}).\n"
        );
        s
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn fmt(x: f64) -> String {
    crate::text::fmt_num(x)
}

fn fmt_margin(m: f64, f: Form) -> String {
    match f {
        Form::Continuous => format!("{m:+.4} s⁻¹"),
        Form::Sampled => format!("{m:+.3e}"),
    }
}

fn fmt_mode(m: &Mode, f: Form) -> String {
    let v = m.value;
    match f {
        Form::Continuous => {
            if v.im == 0.0 {
                format!("{:.4} s⁻¹", v.re)
            } else {
                format!("{:.4} ± {:.4}i s⁻¹", v.re, v.im.abs())
            }
        }
        Form::Sampled => {
            let r = m
                .rate
                .map(|r| format!(" (ln μ/T = {:.4} ± {:.4}i s⁻¹)", r.re, r.im.abs()))
                .unwrap_or_default();
            // No '|' here: the text goes into Markdown table cells.
            format!(
                "μ = {:.8} ± {:.8}i, modulus {:.8}{r}",
                v.re,
                v.im.abs(),
                v.norm()
            )
        }
    }
}

fn states_text(m: &Mode, names: &[String]) -> String {
    m.states(names)
        .iter()
        .map(|(n, p)| format!("{n} {:.0} %", 100.0 * p))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Analyzes `sc`: at rest, along `opts.vary`'s values (at rest), or at `opts.along` frozen
/// points along the reference. An error for a law that runs in the sampled coupling only (a
/// digital law: its state is not the analysis's to hold) and for `vary` with `along`.
pub fn analyze(sc: &Scenario, opts: &Options) -> Result<Analysis> {
    if opts.vary.is_some() && opts.along.is_some() {
        return Err(Error::Usage(
            "--vary and --along: give one (a field's locus at rest, or frozen points along the reference)".into(),
        ));
    }
    if opts.along == Some(0) {
        return Err(Error::Usage(
            "--along 0: give the number of frozen points along the reference, at least 1".into(),
        ));
    }
    let (axis, cases): (Axis, Vec<(f64, Scenario, f64, bool)>) = match (&opts.vary, opts.along) {
        (Some(v), _) => {
            let cases = v
                .values
                .iter()
                .map(|&x| Ok((x, set_number(sc, &v.field, x)?, 0.0, false)))
                .collect::<Result<Vec<_>>>()?;
            (Axis::Field(v.field.clone()), cases)
        }
        (None, Some(n)) => {
            let d = sc.spec.timing.duration_s;
            let cases = (1..=n)
                .map(|i| {
                    let t = d * i as f64 / n as f64;
                    (t, sc.clone(), t, true)
                })
                .collect();
            (Axis::Time, cases)
        }
        (None, None) => (Axis::Rest, vec![(0.0, sc.clone(), 0.0, false)]),
    };
    let mut notes = Vec::new();
    let mut points = Vec::new();
    let mut states = Vec::new();
    let mut controller = String::new();
    for (at, case, t, along) in &cases {
        let lin = linearize(case, *t, *along)?;
        for n in lin.notes {
            if !notes.contains(&n) {
                notes.push(n);
            }
        }
        states = lin.states;
        controller = lin.controller;
        let period = lin.period;
        let continuous = modes(&lin.jacobian, None);
        let sampled = modes(&lin.map, Some(period));
        points.push(Point {
            at: *at,
            jacobian: lin.jacobian,
            map: lin.map,
            period,
            continuous,
            sampled,
        });
    }
    let form = match (sc.sim.coupling, sc.spec.timing.integrator) {
        (Coupling::Sampled, _) => Form::Sampled,
        (Coupling::Continuous, _) => Form::Continuous,
    };
    if sc.spec.timing.integrator == Integrator::Stiff {
        notes.push("timing.integrator = \"stiff\": the continuous loop is the ODE the stiff integrator solves; the sampled map uses the RK4/Euler loop at timing.period_s".into());
    }
    Ok(Analysis {
        scenario: sc.spec.name.clone(),
        controller,
        form,
        axis,
        points,
        states,
        notes,
    })
}

/// `sc` with the number `x` at `field` (a float, or an integer when the field wants one).
fn set_number(sc: &Scenario, field: &str, x: f64) -> Result<Scenario> {
    match sc.set(field, toml::Value::Float(x)) {
        Ok(s) => Ok(s),
        Err(e) if x.fract() == 0.0 && x.abs() < 9e15 => {
            sc.set(field, toml::Value::Integer(x as i64)).map_err(|_| e)
        }
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// The participation factors of a diagonal matrix put each eigenvalue in its own state
    /// (exactly, up to round-off of the inverse iteration: 1e-9).
    #[test]
    fn participation_of_a_diagonal_system_is_its_own_state() {
        let a = DMatrix::from_diagonal(&DVector::from_vec(vec![-1.0, -5.0, 2.0]));
        let m = modes(&a, None);
        assert_eq!(m[0].value.re, 2.0);
        assert!((m[0].participation[2] - 1.0).abs() < 1e-9, "{:?}", m[0]);
        assert!((m[2].participation[1] - 1.0).abs() < 1e-9, "{:?}", m[2]);
    }

    /// A lightly damped oscillator [[0, 1], [−ω², −2ζω]]: eigenvalues −ζω ± iω√(1−ζ²), the
    /// frequency and damping read back (1e-12: eigenvalue round-off of a 2×2).
    #[test]
    fn frequency_and_damping_of_an_oscillator() {
        let (w, z) = (30.0, 0.05);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * z * w]);
        let m = &modes(&a, None)[0];
        assert!((m.damping().unwrap() - z).abs() < 1e-12);
        let fd = w * (1.0 - z * z).sqrt() / std::f64::consts::TAU;
        assert!((m.freq_hz().unwrap() - fd).abs() < 1e-12);
        // Both states take part equally in an oscillator's mode (|u_i v_i| equal: 1e-9).
        assert!(
            (m.participation[0] - 0.5).abs() < 1e-9,
            "{:?}",
            m.participation
        );
    }

    #[test]
    fn vary_parses_and_refuses() {
        let v = Vary::parse("timing.period_s=1e-5..3e-5:5").unwrap();
        assert_eq!(v.field, "timing.period_s");
        assert_eq!(v.values.len(), 5);
        assert_eq!(v.values[4], 3e-5);
        assert_eq!(Vary::parse("a=0..1").unwrap().values.len(), 11);
        for bad in ["a", "a=1", "a=0..1:1", "a=x..1", "=0..1", "a=1..1"] {
            assert!(Vary::parse(bad).is_err(), "{bad}");
        }
    }
}
