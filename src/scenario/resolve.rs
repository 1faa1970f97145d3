//! Resolution: a parsed [`ScenarioSpec`] is checked field by field (every error names the
//! file, the field and what is allowed) and turned into the runtime objects of a [`Scenario`].
//! Each part of the file has its own function, in the order of the file.

use std::path::Path;
use std::sync::Arc;

use super::arms::ArmCache;
use super::check::Check;
use super::factory;
use super::spec::*;
use super::Scenario;
use crate::error::Result;
use crate::model::{ArmDescription, Disturbance};
use crate::numerics::whole_multiple;
use crate::plant::RapierOptions;
use crate::reference::Reference;
use crate::sim::sensors::{smd_euler_poles, SmdGains, VelocityEstimate};
use crate::sim::{ActuatorConfig, Coupling, CtrlIntegrator, SensorConfig, SimConfig};

/// The name of the `i`-th entry of a per-stage field (`reference` for a single table,
/// `reference[2]` for the third entry of an array).
fn indexed(field: &str, i: Option<usize>) -> String {
    match i {
        Some(i) => format!("{field}[{i}]"),
        None => field.to_string(),
    }
}

impl Scenario {
    /// Validates a spec and builds the runtime objects.
    pub fn resolve(spec: ScenarioSpec, source: &str, dir: &Path) -> Result<Self> {
        Self::resolve_sharing(spec, source, dir, Arc::default())
    }

    /// [`Scenario::resolve`] with the arm descriptions of `arms`: a URDF another scenario of
    /// the group has loaded is shared, not parsed again (`plant.urdf` is the embedded SRV02 or
    /// a file relative to `dir`).
    pub fn resolve_sharing(
        spec: ScenarioSpec,
        source: &str,
        dir: &Path,
        arms: Arc<ArmCache>,
    ) -> Result<Self> {
        let file_spec = spec.clone();
        let mut spec = spec;
        let mut notes = Vec::new();
        let c = Check { source };
        if let Some(n) = arms.options().max_steps {
            spec.timing.max_steps = n;
        }
        resolve_integrator(&mut spec, &c, &mut notes)?;
        if spec.plant.kind != PlantKind::Analytic && spec.timing.coupling == Coupling::Continuous {
            spec.timing.coupling = Coupling::Sampled;
            notes.push(format!(
                "timing.coupling: continuous coupling exists only for the analytic plant; this {} run is sampled (zero-order hold) at the same period_s = {} s",
                spec.plant.kind.name(),
                spec.timing.period_s
            ));
        }
        if spec.name.is_empty() || spec.name.contains(['/', '\\']) || spec.name.starts_with('.') {
            return Err(c.bad(
                "name",
                format!(
                    "'{}': must be a non-empty file name without '/' (it names the output folder)",
                    spec.name
                ),
            ));
        }
        let (arm, urdf) = arms.load(&spec.plant.urdf, dir, &c)?;
        spec.plant.urdf = urdf;
        let n = arm.n_stages();
        let disturbances = resolve_plant(&mut spec.plant, &c, n)?;
        let true_arm = super::physics::true_arm(&arm, &spec.plant, &c)?;
        let physics = super::physics::Physics {
            end_stops: super::physics::end_stops(&true_arm, &spec.plant.end_stops, &c)?,
        };
        if spec.plant.kind == PlantKind::Analytic {
            let field = if !spec.plant.end_stops.is_empty() {
                Some("plant.end_stops")
            } else if spec.plant.flex_range_deg.is_some() {
                Some("plant.flex_range_deg")
            } else {
                None
            };
            if let Some(field) = field {
                return Err(c.bad(
                    field,
                    "contacts and mechanical stops exist only in the physics engine, and the analytic model has no approximation of them: set plant.kind = \"rapier\" (or run with --plant rapier)".into(),
                ));
            }
        }
        for w in &arm.warnings {
            notes.push(format!("plant.urdf: {w}"));
        }
        let (references, has_reference) = resolve_references(&spec, &c, n)?;
        let sim = resolve_timing(&spec, &c, &arm)?;
        if let Some(wt) = sim
            .sensors
            .as_ref()
            .filter(|s| s.velocity == VelocityEstimate::Filtered)
            .map(|s| s.cutoff * spec.timing.period_s)
            .filter(|&wt| wt >= 2.0)
        {
            notes.push(format!(
                "sensors.velocity_cutoff_hz: {} Hz is at or above the Nyquist frequency of period_s = {} s (ωc T = {wt:.3} ≥ 2): the discretized filter's pole is ≤ 0 and its estimate oscillates",
                spec.sensors.velocity_cutoff_hz,
                spec.timing.period_s,
            ));
        }
        let chain = factory::chain_model(&true_arm, &spec)?;
        check_friction_step(&spec, &true_arm, chain.as_deref(), &c)?;
        let file_plant = file_spec.plant.kind;
        let scenario = Scenario {
            spec,
            source: source.to_string(),
            dir: dir.to_path_buf(),
            file_plant,
            file_spec,
            notes,
            arm,
            arms,
            true_arm,
            physics,
            references,
            has_reference,
            disturbances,
            sim,
            chain,
        };
        check_controller(&scenario, &c)?;
        factory::check_plant(&scenario)?;
        Ok(scenario)
    }
}

/// The period a stiff scenario falls back to on a plant without the continuous coupling, s.
const STIFF_FALLBACK_PERIOD: f64 = 1e-5;

/// `timing.integrator` and its tolerances: the stiff integrator couples the analytic plant
/// continuously (a rapier run falls back to RK4, noted); its tolerances get their defaults
/// written out and are refused without it.
fn resolve_integrator(spec: &mut ScenarioSpec, c: &Check, notes: &mut Vec<String>) -> Result<()> {
    let t = &mut spec.timing;
    if t.integrator == Integrator::Stiff && t.coupling == Coupling::Sampled {
        return Err(c.bad(
            "timing.integrator",
            "\"stiff\" integrates the continuous coupling: set timing.coupling = \"continuous\", or drop timing.integrator for the sampled loop".into(),
        ));
    }
    if t.integrator == Integrator::Stiff && spec.plant.kind != PlantKind::Analytic {
        t.integrator = Integrator::Rk4;
        t.rtol = None;
        t.atol = None;
        t.max_step_s = None;
        // A stiff scenario's period_s is only its recording grid: sample at most at the
        // paper's 1e-5 s, within the law's explicit stability limit.
        let period = t.period_s.min(STIFF_FALLBACK_PERIOD);
        let note = if period < t.period_s {
            format!(", sampled at {period:e} s (the stiff file's period_s = {} s is only its recording grid)", t.period_s)
        } else {
            String::new()
        };
        t.period_s = period;
        notes.push(format!(
            "timing.integrator: the stiff integrator couples the analytic plant only; this {} run uses the sampled loop{note}",
            spec.plant.kind.name()
        ));
        return Ok(());
    }
    if t.integrator == Integrator::Rk4 {
        for (field, v) in [
            ("timing.rtol", t.rtol),
            ("timing.atol", t.atol),
            ("timing.max_step_s", t.max_step_s),
        ] {
            if v.is_some() {
                return Err(c.bad(
                    field,
                    "applies only to timing.integrator = \"stiff\"; remove it or set the integrator".into(),
                ));
            }
        }
        return Ok(());
    }
    let rtol = *t.rtol.get_or_insert(STIFF_RTOL);
    let atol = *t.atol.get_or_insert(STIFF_ATOL);
    let max_step = *t.max_step_s.get_or_insert(STIFF_MAX_STEP);
    if !(rtol.is_finite() && (1e-14..=1e-2).contains(&rtol)) {
        return Err(c.bad(
            "timing.rtol",
            format!("{rtol}: must be in [1e-14, 1e-2] (below 1e-14 the error test asks for more than f64 holds)"),
        ));
    }
    if !(atol.is_finite() && atol > 0.0) {
        return Err(c.bad(
            "timing.atol",
            format!("{atol}: must be a finite number > 0"),
        ));
    }
    c.positive("timing.max_step_s", max_step, "s")?;
    Ok(())
}

/// The rest of `[plant]` for an `n`-stage arm: stiffness scale, initial state (filled with
/// zeros when absent), and one disturbance per stage.
fn resolve_plant(plant: &mut PlantSpec, c: &Check, n: usize) -> Result<Vec<Disturbance>> {
    c.positive(
        "plant.stiffness_scale",
        plant.stiffness_scale,
        "a factor on the URDF's stiffness",
    )?;
    if plant.initial_state_deg.is_empty() {
        plant.initial_state_deg = vec![0.0; 4 * n];
    }
    if plant.initial_state_deg.len() != 4 * n {
        return Err(c.bad(
            "plant.initial_state_deg",
            format!(
                "{} numbers for a {n}-stage arm: give 4 per stage, [y (deg), ẏ (deg/s), θ (deg), θ̇ (deg/s)] for stage 1, then stage 2, … ({} in all)",
                plant.initial_state_deg.len(),
                4 * n
            ),
        ));
    }
    for (i, v) in plant.initial_state_deg.iter().enumerate() {
        c.finite(&format!("plant.initial_state_deg[{i}]"), *v)?;
    }
    let given = if plant.disturbances.is_empty() {
        let mut d = vec![DisturbanceSpec::default(); n];
        d[0] = plant.disturbance;
        d
    } else {
        if plant.disturbance != DisturbanceSpec::default() {
            return Err(c.bad(
                "plant.disturbance",
                "given together with plant.disturbances: keep one (disturbances has one entry per stage)".into(),
            ));
        }
        if plant.disturbances.len() != n {
            return Err(c.bad(
                "plant.disturbances",
                format!(
                    "{} entries for a {n}-stage arm: give one per stage",
                    plant.disturbances.len()
                ),
            ));
        }
        plant.disturbances.clone()
    };
    given
        .iter()
        .enumerate()
        .map(|(j, d)| {
            let f = if plant.disturbances.is_empty() {
                "plant.disturbance".to_string()
            } else {
                format!("plant.disturbances[{j}]")
            };
            c.finite(&format!("{f}.amplitude"), d.amplitude)?;
            c.finite(&format!("{f}.omega"), d.omega)?;
            c.finite(&format!("{f}.phase"), d.phase)?;
            Ok(Disturbance {
                amplitude: d.amplitude,
                omega: d.omega,
                phase: d.phase,
            })
        })
        .collect()
}

/// One reference per stage (`[reference]` for all, `[[reference]]` one each); without any,
/// xd ≡ 0 for an open-loop run (no tracking, no tip error), an error otherwise.
fn resolve_references(spec: &ScenarioSpec, c: &Check, n: usize) -> Result<(Vec<Reference>, bool)> {
    let Some(given) = &spec.reference else {
        if matches!(spec.controller, ControllerSpec::OpenLoop(_)) {
            return Ok((vec![Reference::zero(); n], false));
        }
        return Err(c.bad(
            "reference",
            "missing: a closed-loop controller needs a [reference] (see scenarios/README.md)"
                .into(),
        ));
    };
    let Some(each) = given.for_stages(n) else {
        return Err(c.bad(
            "reference",
            format!(
                "{} [[reference]] entries for a {n}-stage arm: give one per stage, or one [reference] table for every stage",
                given.items().len()
            ),
        ));
    };
    let fields: Vec<String> = match given {
        PerStage::One(_) => vec!["reference".into(); n],
        PerStage::Each(_) => (0..n).map(|j| indexed("reference", Some(j))).collect(),
    };
    let refs = each
        .iter()
        .zip(&fields)
        .map(|(r, f)| resolve_reference(r, c, f))
        .collect::<Result<Vec<_>>>()?;
    Ok((refs, true))
}

/// One reference table, its fields named under `field`.
fn resolve_reference(r: &ReferenceSpec, c: &Check, field: &str) -> Result<Reference> {
    let f = |name: &str| format!("{field}.{name}");
    Ok(match *r {
        ReferenceSpec::Sine {
            amplitude_deg,
            frequency_hz,
            phase_deg,
            onset_s,
        } => {
            c.finite(&f("amplitude_deg"), amplitude_deg)?;
            if !(frequency_hz.is_finite() && frequency_hz >= 0.0) {
                return Err(c.bad(
                    &f("frequency_hz"),
                    format!("{frequency_hz}: must be ≥ 0 (Hz)"),
                ));
            }
            c.finite(&f("phase_deg"), phase_deg)?;
            if !(onset_s.is_finite() && onset_s >= 0.0) {
                return Err(c.bad(
                    &f("onset_s"),
                    format!("{onset_s}: must be ≥ 0 (s; 0 = raw sine)"),
                ));
            }
            Reference::Sine {
                amplitude: amplitude_deg.to_radians(),
                freq_hz: frequency_hz,
                phase: phase_deg.to_radians(),
                onset: onset_s,
            }
        }
        ReferenceSpec::Square {
            amplitude_deg,
            period_s,
        } => {
            c.finite(&f("amplitude_deg"), amplitude_deg)?;
            c.positive(&f("period_s"), period_s, "s")?;
            Reference::Square {
                amplitude: amplitude_deg.to_radians(),
                period: period_s,
            }
        }
        ReferenceSpec::PrefilteredSquare {
            amplitude_deg,
            period_s,
            omega_f,
        } => {
            c.finite(&f("amplitude_deg"), amplitude_deg)?;
            c.positive(&f("period_s"), period_s, "s")?;
            c.positive(&f("omega_f"), omega_f, "rad/s")?;
            // Each sample sums the switches of the last 60 filter time constants; keep
            // that under 1000 terms (P/2 ≥ 0.06/ωf), or a run would crawl.
            if omega_f * period_s / 2.0 < 0.06 {
                return Err(c.bad(
                    &f("period_s"),
                    format!("{period_s} s with omega_f = {omega_f} rad/s: the half period must be at least 0.06/omega_f = {:.3e} s (each sample sums the switches of the last 60 filter time constants); use a longer period or a larger omega_f", 0.06 / omega_f),
                ));
            }
            Reference::PrefilteredSquare {
                amplitude: amplitude_deg.to_radians(),
                period: period_s,
                omega_f,
            }
        }
    })
}

/// `[timing]`, `[output]`, `[plant.rapier]`, `[saturation]` and `[metrics]` → the loop's
/// configuration.
fn resolve_timing(spec: &ScenarioSpec, c: &Check, arm: &ArmDescription) -> Result<SimConfig> {
    let t = &spec.timing;
    c.positive("timing.period_s", t.period_s, "s")?;
    c.positive("timing.duration_s", t.duration_s, "s")?;
    if t.substeps == 0 {
        return Err(c.bad("timing.substeps", "0: must be ≥ 1".into()));
    }
    let ticks = whole_multiple(t.duration_s, t.period_s).ok_or_else(|| {
        c.bad(
            "timing.duration_s",
            format!(
                "{}: must be a whole multiple of timing.period_s = {}",
                t.duration_s, t.period_s
            ),
        )
    })?;
    // Bounded work: refuse a run whose integration steps exceed the scenario's limit before it
    // starts (a 1e-12 s period over 0.01 s would otherwise run 1e10 steps for hours).
    let steps = ticks as f64 * t.substeps as f64;
    if !(t.max_steps.is_finite() && t.max_steps >= 1.0) {
        return Err(c.bad(
            "timing.max_steps",
            format!("{}: must be a finite number ≥ 1", t.max_steps),
        ));
    }
    if steps > t.max_steps {
        return Err(c.bad(
            "timing.period_s",
            format!(
                "{:e} s over {} s with {} substep(s) is {steps:.3e} integration steps, above timing.max_steps = {:.3e} (the paper's 20 s run is 2e6): lengthen the period, shorten the run, or raise timing.max_steps (or pass --max-steps)",
                t.period_s, t.duration_s, t.substeps, t.max_steps
            ),
        ));
    }
    c.positive("output.record_every_s", spec.output.record_every_s, "s")?;
    let record_every = whole_multiple(spec.output.record_every_s, t.period_s)
        .filter(|&n| n >= 1)
        .ok_or_else(|| {
            c.bad(
                "output.record_every_s",
                format!(
                    "{}: must be a whole multiple of timing.period_s = {}",
                    spec.output.record_every_s, t.period_s
                ),
            )
        })?;
    // The recorder keeps 9 f64 columns per stage (plus time and the tip) in memory: cap them at
    // 1e8 values (0.8 GB).
    let n = arm.n_stages() as u64;
    let rows = ticks / record_every + 2;
    let columns = 9 * n + if n > 1 { 4 } else { 1 };
    if rows * columns > 100_000_000 {
        return Err(c.bad(
            "output.record_every_s",
            format!(
                "{} s over {} s would record {rows} samples of {columns} columns (limit 1e8 values); record less often",
                spec.output.record_every_s, t.duration_s
            ),
        ));
    }
    if spec.plant.kind == PlantKind::Rapier {
        resolve_rapier(&spec.plant.rapier, t.period_s, c)?;
    }
    let saturation = if spec.saturation.enabled {
        let limits: Vec<f64> = arm
            .stages
            .iter()
            .map(|s| {
                if spec.saturation.limit_v == 0.0 {
                    s.motor.input_limit
                } else {
                    spec.saturation.limit_v
                }
            })
            .collect();
        for l in &limits {
            c.positive("saturation.limit_v", *l, "V, or A for a current drive")?;
        }
        Some(limits)
    } else {
        None
    };
    let (sensors, actuator) = resolve_io(spec, c, arm)?;
    c.finite("metrics.e1_after", spec.metrics.e1_after)?;
    c.finite("metrics.alpha_after", spec.metrics.alpha_after)?;
    Ok(SimConfig {
        period: t.period_s,
        substeps: t.substeps,
        ctrl_integrator: t.controller_integrator,
        ticks,
        record_every,
        coupling: t.coupling,
        saturation,
        sensors,
        actuator,
        on_escape: spec.barrier.on_escape,
        metrics: spec.metrics,
        x0: spec
            .plant
            .initial_state_deg
            .iter()
            .map(|v| v.to_radians())
            .collect(),
    })
}

/// The longest computation delay, in periods (a queue of that many inputs per stage, 8 MB).
const MAX_DELAY_PERIODS: u64 = 1_000_000;

/// `[sensors]` and `[actuator]`: checked, and refused outside the sampled coupling (a real
/// controller is sampled; the continuous loop evaluates the law on the exact state).
fn resolve_io(
    spec: &ScenarioSpec,
    c: &Check,
    arm: &ArmDescription,
) -> Result<(Option<SensorConfig>, Option<ActuatorConfig>)> {
    let (s, a) = (&spec.sensors, &spec.actuator);
    if (!s.is_exact() || !a.is_ideal()) && spec.timing.coupling != Coupling::Sampled {
        let field = if s.is_exact() { "actuator" } else { "sensors" };
        return Err(c.bad(
            field,
            "sensor and actuator models act on a sampled controller: set timing.coupling = \"sampled\" (with the rig's period_s)".into(),
        ));
    }
    let sensors = if s.is_exact() {
        None
    } else {
        if !(s.noise_deg.is_finite() && s.noise_deg >= 0.0) {
            return Err(c.bad(
                "sensors.noise_deg",
                format!("{}: must be a finite number ≥ 0 (degrees)", s.noise_deg),
            ));
        }
        c.positive("sensors.velocity_cutoff_hz", s.velocity_cutoff_hz, "Hz")?;
        c.positive("sensors.smd_ko", s.smd_ko, "rad/s")?;
        c.positive("sensors.smd_gamma", s.smd_gamma, "1/rad")?;
        c.positive("sensors.smd_tau_s", s.smd_tau_s, "s")?;
        let smd = SmdGains {
            ko: s.smd_ko,
            gamma: s.smd_gamma,
            tau: s.smd_tau_s,
        };
        if s.velocity == VelocityEstimate::Smd {
            check_smd_step(&smd, spec.timing.period_s, c)?;
        }
        Some(SensorConfig {
            encoder_counts: s.encoder_counts,
            noise: s.noise_deg.to_radians(),
            seed: s.seed,
            velocity: s.velocity,
            cutoff: std::f64::consts::TAU * s.velocity_cutoff_hz,
            smd,
        })
    };
    let actuator = if a.is_ideal() {
        None
    } else {
        if a.dac_bits == 0 && a.dac_range != 0.0 {
            return Err(c.bad(
                "actuator.dac_range",
                format!(
                    "{}: a range without a DAC; set actuator.dac_bits (1…32) or drop dac_range",
                    a.dac_range
                ),
            ));
        }
        // The delay queue holds delay_periods inputs per stage.
        if a.delay_periods as u64 > MAX_DELAY_PERIODS {
            return Err(c.bad(
                "actuator.delay_periods",
                format!(
                    "{}: at most {MAX_DELAY_PERIODS} periods (the delay is a queue of that many inputs per stage)",
                    a.delay_periods
                ),
            ));
        }
        if a.dac_bits > 32 {
            return Err(c.bad(
                "actuator.dac_bits",
                format!("{}: must be 0 (no DAC) or 1…32", a.dac_bits),
            ));
        }
        if !(a.dac_range.is_finite() && a.dac_range >= 0.0) {
            return Err(c.bad(
                "actuator.dac_range",
                format!("{}: must be ≥ 0 (0: each stage's URDF limit)", a.dac_range),
            ));
        }
        Some(ActuatorConfig {
            delay: a.delay_periods,
            dac_bits: a.dac_bits,
            dac_range: arm
                .stages
                .iter()
                .map(|s| {
                    if a.dac_range == 0.0 {
                        s.motor.input_limit
                    } else {
                        a.dac_range
                    }
                })
                .collect(),
        })
    };
    Ok((sensors, actuator))
}

/// The differentiator of `velocity = "smd"` runs by forward Euler at the period T, whose
/// linearised poles 1 − ko γo T and 1 − T/τo ([`smd_euler_poles`]) must lie inside (−1, 1):
/// gains outside are refused (with the field and the bound to meet), whatever
/// `timing.allow_unstable_step` says (that flag is about the controller's own states; an
/// unstable estimator only feeds the law garbage).
fn check_smd_step(g: &SmdGains, period: f64, c: &Check) -> Result<()> {
    use crate::text::fmt_num;
    let [eta, v] = smd_euler_poles(g, period);
    let bad = if eta <= -1.0 {
        Some((
            "sensors.smd_gamma",
            format!(
                "ko γo T = {} · {} · {period} = {} ≥ 2: the differentiator's forward-Euler step at period_s = {period} s is unstable (its linearised pole 1 − ko γo T = {} ≤ −1); set sensors.smd_gamma < {} (2/(ko T)) or lower sensors.smd_ko",
                g.ko,
                g.gamma,
                fmt_num(1.0 - eta),
                fmt_num(eta),
                fmt_num(2.0 / (g.ko * period)),
            ),
        ))
    } else if v <= -1.0 {
        Some((
            "sensors.smd_tau_s",
            format!(
                "{}: T/τo = {} ≥ 2: the differentiator's low-pass, forward Euler at period_s = {period} s, is unstable (its pole 1 − T/τo = {} ≤ −1); set sensors.smd_tau_s > {} (T/2)",
                g.tau,
                fmt_num(1.0 - v),
                fmt_num(v),
                fmt_num(0.5 * period),
            ),
        ))
    } else {
        None
    };
    match bad {
        Some((field, msg)) => Err(c.bad(field, msg)),
        None => Ok(()),
    }
}

/// The regularized Coulomb friction is resolved by the explicit integration step: near rest it
/// is a viscous slope Fc/ωs on the motor DoF, a real eigenvalue λ = −Fc/(ωs J) with J the DoF's
/// effective inertia 1/(M⁻¹)θθ at q = 0 (Jeq for a stage on the fixed base; for a later stage
/// less than its Jeq, because link j−1, which takes the reaction, is free on this time scale;
/// M from `chain`, the scenario's model of the true arm, when it has one).
/// RK4 (real-axis limit 2.785/|λ|) and rapier's semi-implicit Euler (2/|λ|) need h |λ| < 2;
/// rapier's `mid_step` input sampling extrapolates the rate (v + (h/2) a), a two-step recursion
/// stable for h |λ| < 1. The step h is period_s / substeps on the analytic plants and rapier's
/// physics step on rapier (the torque is held over its solver substeps). The stiff integrator
/// is implicit and needs no limit; `timing.allow_unstable_step` lifts the check, as it does the
/// controller's.
fn check_friction_step(
    spec: &ScenarioSpec,
    arm: &ArmDescription,
    chain: Option<&crate::dynamics::ChainModel>,
    c: &Check,
) -> Result<()> {
    let t = &spec.timing;
    if t.integrator == Integrator::Stiff
        || t.allow_unstable_step
        || !arm.stages.iter().any(|s| s.coulomb.is_active())
    {
        return Ok(());
    }
    let r = &spec.plant.rapier;
    let (h, what, limit) = match spec.plant.kind {
        PlantKind::Analytic => (t.period_s / t.substeps as f64, "period_s / substeps", 2.0),
        PlantKind::Rapier => (
            t.period_s / r.steps_per_period(t.period_s) as f64,
            "rapier's physics step",
            match r.inputs {
                crate::plant::rapier::InputSampling::MidStep => 1.0,
                crate::plant::rapier::InputSampling::StepStart => 2.0,
            },
        ),
    };
    // The motor DoFs' effective inertias: Jeq for one stage, 1/(M⁻¹)θθ of the chain else.
    let inertia: Vec<f64> = if arm.n_stages() == 1 {
        vec![arm.stages[0].lumped().jeq]
    } else {
        // The scenario's own model of the true arm (built for every chain), else one here.
        let owned;
        let model = match chain {
            Some(m) => m,
            None => {
                owned = crate::dynamics::ChainModel::new(arm)?;
                &owned
            }
        };
        let mut data = crate::dynamics::ChainData::new(model);
        let m = crate::dynamics::crba(model, &mut data, &vec![0.0; model.n_dof()]).clone();
        let inv = m.try_inverse().ok_or_else(|| {
            c.bad(
                "plant.urdf",
                "the arm's mass matrix at q = 0 is singular".into(),
            )
        })?;
        (0..arm.n_stages())
            .map(|j| 1.0 / inv[(2 * j, 2 * j)])
            .collect()
    };
    let from_scenario = |k: usize| {
        spec.plant
            .friction
            .as_ref()
            .is_some_and(|f| f.stages.is_empty() || f.stages.contains(&(k + 1)))
    };
    for (k, s) in arm.stages.iter().enumerate() {
        let f = s.coulomb;
        if !f.is_active() {
            continue;
        }
        let rate = f.torque / (f.velocity_scale * inertia[k]);
        if h * rate >= limit {
            let min = h * f.torque / (limit * inertia[k]);
            let field = if from_scenario(k) {
                "plant.friction.velocity_scale_rad_s".to_string()
            } else {
                format!(
                    "plant.urdf: joint '{}' <dynamics friction>",
                    s.motor_joint.name
                )
            };
            return Err(c.bad(
                &field,
                format!(
                    "ωs = {} rad/s on stage {}: the Coulomb friction's slope Fc/(ωs J) = {rate:.3e} s⁻¹ is too stiff for the integration step {h:e} s ({what}); set [plant.friction] velocity_scale_rad_s > {min:.2e}, use a smaller step, or set timing.allow_unstable_step = true",
                    f.velocity_scale,
                    k + 1
                ),
            ));
        }
    }
    Ok(())
}

/// The controller builds (its gains are valid), drives this arm, and its internal states are
/// stable at the integration step in use.
fn check_controller(sc: &Scenario, c: &Check) -> Result<()> {
    let ctrl = factory::controller(sc)?;
    let t = &sc.spec.timing;
    if t.integrator == Integrator::Stiff {
        // Implicit and L-stable: no step limit from the controller's fast modes.
        return Ok(());
    }
    // RK4's real-axis stability limit is 2.785/|λ|, forward Euler's 2/|λ| (the continuous
    // coupling always uses RK4; `controller_integrator` applies to the sampled one).
    let euler = t.coupling == Coupling::Sampled && t.controller_integrator == CtrlIntegrator::Euler;
    let factor = if euler {
        crate::numerics::EULER_REAL_STABILITY / crate::numerics::RK4_REAL_STABILITY
    } else {
        1.0
    };
    if let Some(hmax) = ctrl.max_stable_step().map(|h| h * factor) {
        let h = t.period_s / t.substeps as f64;
        if h > hmax && !t.allow_unstable_step {
            return Err(c.bad(
                "timing.period_s",
                format!(
                    "integration step {h:e} s (period_s / substeps) exceeds the {} controller's stability limit {hmax:.3e} s with this integrator (its SMD's eigenvalue); use period_s ≤ {hmax:.2e}, more substeps, or set timing.allow_unstable_step = true",
                    ctrl.name()
                ),
            ));
        }
    }
    Ok(())
}

/// `[plant.rapier]` against the control period `timing.period_s` (`period`, s): the physics
/// step divides the period, the substeps are in range.
fn resolve_rapier(r: &RapierOptions, period: f64, c: &Check) -> Result<()> {
    let h = r.physics_step_s;
    if !(h.is_finite() && h >= 0.0) {
        return Err(c.bad(
            "plant.rapier.physics_step_s",
            format!("{h}: must be ≥ 0 (s; 0 = one step per control period)"),
        ));
    }
    if h > 0.0 && whole_multiple(period, h).is_none() {
        return Err(c.bad(
            "plant.rapier.physics_step_s",
            format!(
                "{h} s must divide the control period timing.period_s = {period} s (e.g. {:e})",
                period / (period / h).ceil().max(1.0)
            ),
        ));
    }
    if !(1..=1000).contains(&r.solver_substeps) {
        return Err(c.bad(
            "plant.rapier.solver_substeps",
            format!("{}: must be in 1..=1000", r.solver_substeps),
        ));
    }
    Ok(())
}
