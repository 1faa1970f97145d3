//! Plants and controllers from a resolved [`Scenario`], and the run that couples them: which
//! plant model serves which arm, and the one place that decides it.

use super::spec::*;
use super::Scenario;
use crate::control::{
    BarrierIsmc, BarrierIsmcGains, ClassicalIsmc, Controller, DecentralizedIsmc, DecoupledLqr, Lqr,
    MotorPd, MotorPdGains, OpenLoop, Pid, PolePlacement, QuanserWeights, SuperTwisting, VectorIsmc,
};
use crate::error::{Error, Result};
use std::sync::Arc;

use crate::dynamics::{ChainModel, ControlModel};
use crate::model::{ArmDescription, ArmParams, Drive};
use crate::plant::chain::ChainTip;
use crate::plant::{AnalyticChainPlant, AnalyticPlant, Plant, RapierPlant, TaskSpace};
use crate::sim::{self, Coupling, Inputs, RunOutput};

/// Which analytic model integrates an arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AnalyticModel {
    /// The paper's 4-state model (paper Eq. 9, `docs/MODEL.md`): exact for a single voltage-
    /// driven stage on a fixed base on which gravity does no work (gravity along the joint axis,
    /// or every centre of mass on it).
    FourState,
    /// The articulated-body model of the N-stage chain (`docs/MODEL.md`).
    Chain,
}

impl AnalyticModel {
    /// The model for `arm`.
    pub fn for_arm(arm: &ArmDescription) -> Self {
        let [s] = arm.stages.as_slice() else {
            return AnalyticModel::Chain;
        };
        let axis = s.motor_joint.origin_rot * s.motor_joint.axis;
        let g = arm.gravity;
        // Gravity does no work on a body turning about `axis` if it is parallel to the axis or
        // the body's COM is on the axis (1e-12: round-off of unit vectors and metres).
        let still = |c: &nalgebra::Vector3<f64>, a: &nalgebra::Vector3<f64>| {
            g.cross(&axis).norm() <= 1e-12 * g.norm() || (c - a * c.dot(a)).norm() <= 1e-12
        };
        let flex_axis = s.flex_joint.axis;
        if s.motor.drive == Drive::Voltage
            && still(&s.hub.com, &s.motor_joint.axis)
            && still(&s.link.com, &flex_axis)
        {
            AnalyticModel::FourState
        } else {
            AnalyticModel::Chain
        }
    }
}

impl Scenario {
    /// The nominal lumped parameters of the (single-stage) arm, as the controllers know them.
    pub fn nominal_params(&self) -> ArmParams {
        self.arm.stages[0].lumped()
    }

    /// The true lumped parameters of the simulated (single-stage) arm (stiffness scaled, and
    /// the payload merged into the link).
    pub fn true_params(&self) -> ArmParams {
        self.true_arm.stages[0].lumped()
    }

    /// The true arm: the URDF's, with the scenario's stiffness scale, payload, tilt and flex
    /// range ([`super::physics`]).
    pub fn true_arm(&self) -> ArmDescription {
        self.true_arm.clone()
    }

    /// The paper's 4-state plant with the true parameters (single-stage arms).
    pub fn analytic_plant(&self) -> AnalyticPlant {
        let p = self.true_params();
        AnalyticPlant::new(p.coefficients(), self.disturbance(), self.sim.substeps)
            .with_coulomb(self.true_arm.stages[0].coulomb, p.jeq)
    }

    /// The rapier plant with the true arm (stiffness scaled), the URDF's geometry and
    /// `[plant.rapier]`.
    pub fn rapier_plant(&self) -> Result<RapierPlant> {
        RapierPlant::new(
            &self.true_arm,
            &self.disturbances,
            self.spec.plant.rapier.clone(),
        )
        .and_then(|mut p| {
            p.set_end_stops(&self.physics.end_stops)?;
            Ok(p)
        })
    }

    /// The analytic N-stage chain plant with the true arm (any arm).
    pub fn chain_plant(&self) -> Result<AnalyticChainPlant> {
        let model = match &self.chain {
            Some(m) => m.clone(),
            None => Arc::new(ChainModel::new(&self.true_arm())?),
        };
        AnalyticChainPlant::new(model, self.disturbances.clone(), self.sim.substeps)
    }

    /// The plant named by `plant.kind`.
    pub fn plant(&self) -> Result<Box<dyn Plant>> {
        match self.spec.plant.kind {
            PlantKind::Analytic => match AnalyticModel::for_arm(&self.true_arm) {
                AnalyticModel::FourState => Ok(Box::new(self.analytic_plant())),
                AnalyticModel::Chain => Ok(Box::new(self.chain_plant()?)),
            },
            PlantKind::Rapier => Ok(Box::new(self.rapier_plant()?)),
        }
    }

    /// The tip's kinematics for the tip trace and error: chains only (the SRV02's outputs
    /// stay as they were).
    pub fn tip_kinematics(&self) -> Option<ChainTip> {
        self.chain
            .as_ref()
            .filter(|_| self.n_stages() > 1)
            .map(|m| ChainTip::new(m.clone()))
    }

    /// The controller, with the URDF's nominal parameters (and, for the PID's anti-windup,
    /// the scenario's saturation limit).
    pub fn controller(&self) -> Result<Box<dyn Controller>> {
        controller(self)
    }
}

/// The articulated-body model of the true arm `arm` (stiffness scaled, payload, tilt), when a
/// run needs it: the analytic plant of an arm the 4-state model does not describe, or the tip
/// kinematics of a chain. Built (and its description checked) once at resolution.
pub(super) fn chain_model(
    arm: &ArmDescription,
    spec: &ScenarioSpec,
) -> Result<Option<Arc<ChainModel>>> {
    let needed = arm.n_stages() > 1
        || (spec.plant.kind == PlantKind::Analytic
            && AnalyticModel::for_arm(arm) == AnalyticModel::Chain);
    if !needed {
        return Ok(None);
    }
    Ok(Some(Arc::new(ChainModel::new(arm)?)))
}

/// The plant can be built for this scenario (checked at resolution, so that a bad pairing
/// stops before any run).
pub(super) fn check_plant(sc: &Scenario) -> Result<()> {
    match sc.spec.plant.kind {
        PlantKind::Analytic => Ok(()),
        // The rapier plant checks the description when it is built: build it once here.
        PlantKind::Rapier => sc.rapier_plant().map(|_| ()),
    }
}

/// The controller of `sc` (see [`Scenario::controller`]).
pub(super) fn controller(sc: &Scenario) -> Result<Box<dyn Controller>> {
    let bad = |field: &str, msg: String| Error::scenario(&sc.source, field, msg);
    // A law's own check of its gains, `Err((gain, why))`, as the error naming the field.
    fn field_error<F: std::fmt::Display>(
        bad: &impl Fn(&str, String) -> Error,
        table: &str,
        check: std::result::Result<(), (F, String)>,
    ) -> Result<()> {
        check.map_err(|(f, m)| bad(&format!("controller.{table}.{f}"), m))
    }
    // The check of a gain set whose gains must all be finite numbers > 0.
    fn positive(
        invalid: Option<(&'static str, f64)>,
    ) -> std::result::Result<(), (&'static str, String)> {
        match invalid {
            Some((name, v)) => Err((name, format!("{v}: must be a finite number > 0"))),
            None => Ok(()),
        }
    }
    // A failed LQR design: the Riccati solver's failure, or weights it refuses.
    let lqr_error = |e: Error| match e {
        Error::Failed(m) => Error::Failed(format!(
            "{}: controller.weights: the LQR design failed: {m}",
            sc.source
        )),
        e => bad("controller.weights", format!("{e}")),
    };
    let n = sc.n_stages();
    // The single-stage laws drive a voltage-driven SRV02-like stage.
    let single = |kind: &str| -> Result<crate::model::Coefficients> {
        let s = &sc.arm.stages[0];
        if n != 1 || s.motor.drive != Drive::Voltage {
            return Err(bad(
                "controller.kind",
                format!(
                    "\"{kind}\" is a single-stage law for a voltage-driven arm; this arm has {n} stage(s) with a {:?} drive: use one of the N-stage laws (\"vector_ismc\", \"decentralized_ismc\", \"motor_pd\", \"decoupled_lqr\") or \"open_loop\"",
                    s.motor.drive
                ),
            ));
        }
        Ok(sc.nominal_params().coefficients())
    };
    let clamp_check = |clamp: f64| {
        if clamp > 0.0 && clamp < 1.0 {
            Ok(())
        } else {
            Err(bad(
                "controller.barrier_clamp",
                format!("{clamp}: must lie in (0, 1)"),
            ))
        }
    };
    // The N-stage laws: the nominal arm's model and the initial link angles.
    let control_model = || -> Result<std::sync::Arc<ControlModel>> {
        Ok(ControlModel::new(&ChainModel::new(&sc.arm)?))
    };
    let y0: Vec<f64> = sc.sim.x0.chunks_exact(4).map(|s| s[0]).collect();
    // One value per stage from `[controller.<what>]` or `[[controller.<what>]]`, each checked
    // by `check` (a bad entry is named with its index: controller.gains[1].kp).
    fn per_stage<T: Clone>(
        g: &PerStage<T>,
        n: usize,
        what: &str,
        check: impl Fn(&T) -> std::result::Result<(), (&'static str, String)>,
        bad: &impl Fn(&str, String) -> Error,
    ) -> Result<Vec<T>> {
        let values = g.for_stages(n).ok_or_else(|| {
            bad(
                &format!("controller.{what}"),
                format!("{} [[controller.{what}]] entries for a {n}-stage arm: give one per stage, or one [controller.{what}] for every stage", g.items().len()),
            )
        })?;
        for (i, v) in g.items() {
            if let Err((name, msg)) = check(v) {
                let at = i.map(|i| format!("[{i}]")).unwrap_or_default();
                return Err(bad(&format!("controller.{what}{at}.{name}"), msg));
            }
        }
        Ok(values)
    }
    let ismc_check = |g: &BarrierIsmcGains| positive(g.first_invalid());
    Ok(match &sc.spec.controller {
        ControllerSpec::VectorIsmc(c) => {
            let gains = per_stage(&c.gains, n, "gains", ismc_check, &bad)?;
            clamp_check(c.barrier_clamp)?;
            let mut v = VectorIsmc::new(control_model()?, gains);
            v.barrier_clamp = c.barrier_clamp;
            Box::new(v)
        }
        ControllerSpec::DecentralizedIsmc(c) => {
            let gains = per_stage(&c.gains, n, "gains", ismc_check, &bad)?;
            clamp_check(c.barrier_clamp)?;
            Box::new(DecentralizedIsmc::new(
                control_model()?.as_ref(),
                &gains,
                c.smd_start,
                c.barrier_clamp,
                &y0,
            ))
        }
        ControllerSpec::MotorPd(c) => match &c.gains {
            None => Box::new(MotorPd::tuned(control_model()?, &y0)),
            Some(g) => {
                let gains = per_stage(g, n, "gains", MotorPdGains::validate, &bad)?;
                Box::new(MotorPd::new(control_model()?, gains))
            }
        },
        ControllerSpec::DecoupledLqr(c) => {
            let weights = match &c.weights {
                None => (0..n).map(QuanserWeights::quanser).collect(),
                Some(w) => per_stage(w, n, "weights", |_| Ok(()), &bad)?,
            };
            Box::new(
                DecoupledLqr::new(control_model()?.as_ref(), &weights, c.feedforward, &y0)
                    .map_err(lqr_error)?,
            )
        }
        ControllerSpec::BarrierIsmc(c) => {
            let nominal = single("barrier_ismc")?;
            field_error(&bad, "gains", positive(c.gains.first_invalid()))?;
            clamp_check(c.barrier_clamp)?;
            let mut b = BarrierIsmc::new(c.gains, nominal, c.smd_start);
            b.barrier_clamp = c.barrier_clamp;
            Box::new(b)
        }
        ControllerSpec::Lqr(c) => {
            let nominal = single("lqr")?;
            Box::new(Lqr::new(c.weights, nominal, c.feedforward).map_err(lqr_error)?)
        }
        ControllerSpec::PolePlacement(c) => {
            let nominal = single("pole_placement")?;
            field_error(&bad, "poles", c.poles.validate())?;
            Box::new(
                PolePlacement::new(c.poles, nominal, c.feedforward)
                    .map_err(|e| bad("controller.poles", format!("{e}")))?,
            )
        }
        ControllerSpec::Pid(c) => {
            let nominal = single("pid")?;
            field_error(&bad, "gains", c.gains.validate())?;
            let limit = sc.sim.saturation.as_ref().map(|l| l[0]);
            Box::new(Pid::new(c.gains, limit, nominal))
        }
        ControllerSpec::ClassicalIsmc(c) => {
            let nominal = single("classical_ismc")?;
            field_error(&bad, "gains", positive(c.gains.first_invalid()))?;
            Box::new(ClassicalIsmc::new(c.gains, c.switching, nominal))
        }
        ControllerSpec::SuperTwisting(c) => {
            let nominal = single("super_twisting")?;
            field_error(&bad, "gains", positive(c.gains.first_invalid()))?;
            Box::new(SuperTwisting::new(c.gains, nominal))
        }
        ControllerSpec::User(u) => {
            let law = sc
                .arms
                .law(&u.name)
                .map_err(|e| bad("controller.name", e))?;
            (law.0)(sc)?
        }
        ControllerSpec::OpenLoop(o) => {
            let Some(profiles) = o.profile.for_stages(n) else {
                return Err(bad(
                    "controller.profile",
                    format!(
                        "{} [[controller.profile]] entries for a {n}-stage arm: give one per stage, or one [controller.profile] for every stage",
                        o.profile.items().len()
                    ),
                ));
            };
            for (i, p) in o.profile.items() {
                let field = match i {
                    Some(i) => format!("controller.profile[{i}]"),
                    None => "controller.profile".to_string(),
                };
                for (name, v) in p.fields() {
                    if !v.is_finite() {
                        return Err(bad(
                            &format!("{field}.{name}"),
                            format!("{v}: must be a finite number"),
                        ));
                    }
                    if name.ends_with("_hz") && v < 0.0 {
                        return Err(bad(
                            &format!("{field}.{name}"),
                            format!("{v}: must be ≥ 0 (Hz)"),
                        ));
                    }
                    if name == "sweep_s" && v <= 0.0 {
                        return Err(bad(
                            &format!("{field}.{name}"),
                            format!("{v}: must be > 0 (s)"),
                        ));
                    }
                }
            }
            Box::new(OpenLoop { profiles })
        }
    })
}

/// Runs `sc` on its plant (see [`Scenario::run`]).
pub(super) fn run(sc: &Scenario, progress: &mut dyn FnMut(u64)) -> Result<RunOutput> {
    run_with(sc, sc.controller()?.as_ref(), progress)
}

/// Runs `sc` on its plant with the law `c` in place of the scenario's `[controller]` (see
/// [`Scenario::run_with`]). A law that runs in the sampled coupling only
/// ([`Controller::sampled_only`]) refuses a continuous-coupled scenario.
pub(super) fn run_with(
    sc: &Scenario,
    c: &dyn Controller,
    progress: &mut dyn FnMut(u64),
) -> Result<RunOutput> {
    if c.n_stages() != sc.n_stages() {
        return Err(Error::Usage(format!(
            "controller '{}' is built for {} stage(s), the arm of {} has {}",
            c.name(),
            c.n_stages(),
            sc.source,
            sc.n_stages()
        )));
    }
    if c.sampled_only() && sc.sim.coupling != Coupling::Sampled {
        return Err(Error::scenario(
            &sc.source,
            "timing.coupling",
            format!(
                "controller '{}' is a digital law (stepped once per sample), which needs the sampled coupling; set timing.coupling = \"sampled\" (it then runs at timing.period_s = {} s)",
                c.name(),
                sc.spec.timing.period_s
            ),
        ));
    }
    let mut tip = sc.tip_kinematics();
    let inputs = Inputs {
        references: &sc.references,
        task: tip.as_mut().map(|t| t as &mut dyn TaskSpace),
        tip_error: sc.has_reference,
    };
    let mut out = match (sc.spec.plant.kind, sc.sim.coupling) {
        (PlantKind::Analytic, coupling) => match AnalyticModel::for_arm(&sc.true_arm) {
            AnalyticModel::FourState => {
                let mut p = sc.analytic_plant();
                match coupling {
                    Coupling::Continuous if sc.stiff().is_some() => {
                        let st = sc.stiff().expect("checked");
                        let max = sc.spec.timing.max_steps as u64;
                        sim::run_stiff(&mut p, c, inputs, &sc.sim, &st, max, progress)
                    }
                    Coupling::Continuous => {
                        sim::run_continuous(&mut p, c, inputs, &sc.sim, progress)
                    }
                    Coupling::Sampled => sim::run_sampled(&mut p, c, inputs, &sc.sim, progress),
                }
            }
            AnalyticModel::Chain => {
                let mut p = sc.chain_plant()?;
                match coupling {
                    Coupling::Continuous if sc.stiff().is_some() => {
                        let st = sc.stiff().expect("checked");
                        let max = sc.spec.timing.max_steps as u64;
                        sim::run_stiff(&mut p, c, inputs, &sc.sim, &st, max, progress)
                    }
                    Coupling::Continuous => {
                        sim::run_continuous(&mut p, c, inputs, &sc.sim, progress)
                    }
                    Coupling::Sampled => sim::run_sampled(&mut p, c, inputs, &sc.sim, progress),
                }
            }
        },
        (PlantKind::Rapier, Coupling::Sampled) => {
            let mut p = sc.rapier_plant()?;
            let mut out = sim::run_sampled(&mut p, c, inputs, &sc.sim, progress);
            if !sc.physics.end_stops.is_empty() {
                let (log, dropped) = p.contact_log();
                out.contacts = Some((log.to_vec(), dropped));
            }
            out
        }
        // resolve() turns a continuous coupling on any other plant into a sampled one.
        (PlantKind::Rapier, Coupling::Continuous) => {
            return Err(Error::scenario(
                &sc.source,
                "timing.coupling",
                "continuous coupling needs plant.kind = \"analytic\"; use \"sampled\"",
            ))
        }
    };
    if let Some((t, msg)) = c.failure() {
        out.stopped = Some(Error::Failed(format!(
            "controller '{}' failed at t = {t} s: {msg}",
            c.name()
        )));
    }
    Ok(out)
}
