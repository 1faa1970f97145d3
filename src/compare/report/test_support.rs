//! Synthetic comparison results for the unit tests of the verdict, the ranking and the claim's
//! statement: runs whose metrics are set by hand, so that every expected answer can be worked
//! out on paper.

use crate::compare::{CompareSet, ControllerEntry, PlannedRun, RunResult};
use crate::error::Error;
use crate::metrics::{Metrics, MetricsConfig};
use crate::scenario::{ControllerSpec, Scenario};
use crate::sim::{RunOutput, Trajectory};

/// The embedded paper_sine scenario, renamed `name` (the set's scenarios must differ).
pub(super) fn scenario(name: &str) -> Scenario {
    let path = "scenarios/paper_sine.toml";
    let sc = crate::scenario::Scenario::from_embedded(path, crate::embedded::text(path).unwrap())
        .unwrap();
    sc.modified(|s| s.name = name.to_string()).unwrap()
}

/// A set of the given controllers (labels = the kinds' names) on scenarios named `names`.
pub(super) fn set(specs: &[ControllerSpec], names: &[&str]) -> CompareSet {
    let controllers = specs
        .iter()
        .map(|spec| ControllerEntry {
            label: match spec {
                ControllerSpec::BarrierIsmc(_) => "barrier_ismc",
                ControllerSpec::Lqr(_) => "lqr",
                ControllerSpec::PolePlacement(_) => "pole_placement",
                ControllerSpec::Pid(_) => "pid",
                ControllerSpec::ClassicalIsmc(_) => "ismc",
                ControllerSpec::SuperTwisting(_) => "super_twisting",
                ControllerSpec::OpenLoop(_) => "open_loop",
                ControllerSpec::VectorIsmc(_) => "vector_ismc",
                ControllerSpec::DecentralizedIsmc(_) => "decentralized_ismc",
                ControllerSpec::MotorPd(_) => "motor_pd",
                ControllerSpec::DecoupledLqr(_) => "decoupled_lqr",
                ControllerSpec::User(u) => u.name.as_str(),
            }
            .to_string(),
            spec: Some(spec.clone()),
            user: None,
        })
        .collect();
    CompareSet {
        source: "<test>".into(),
        description: String::new(),
        scenarios: names.iter().map(|n| scenario(n)).collect(),
        controllers,
    }
}

pub(super) fn barrier() -> ControllerSpec {
    ControllerSpec::BarrierIsmc(Default::default())
}
pub(super) fn lqr() -> ControllerSpec {
    ControllerSpec::Lqr(Default::default())
}
pub(super) fn pid() -> ControllerSpec {
    ControllerSpec::Pid(Default::default())
}

/// The metrics a claim reads, in the report's units (degrees, V/s).
#[derive(Clone, Copy)]
pub(super) struct Claimed {
    pub rms_e1: f64,
    pub e1_after: f64,
    pub residual: f64,
    pub tv: f64,
}

impl Claimed {
    /// Every metric equal to `v`.
    pub(super) fn all(v: f64) -> Self {
        Claimed {
            rms_e1: v,
            e1_after: v,
            residual: v,
            tv: v,
        }
    }
}

/// Controller `ci` of the set on scenario `name`, with the claimed metrics (every other metric
/// zero); `stopped` makes it a run that ended early.
pub(super) fn run(name: &str, ci: usize, m: Claimed, stopped: bool) -> RunResult {
    let metrics = Metrics {
        config: MetricsConfig::default(),
        max_abs_e1_deg: m.e1_after,
        max_abs_e1_deg_after: Some(m.e1_after),
        rms_e1_deg: m.rms_e1,
        iae_e1: 0.0,
        ise_e1: 0.0,
        itae_e1: 0.0,
        max_abs_alpha_deg: 0.3,
        max_abs_alpha_deg_after: Some(0.3),
        max_abs_vm: 0.5,
        vm_total_variation_per_s: m.tv,
        vm_energy: 0.0,
        max_abs_s1_ratio: None,
        max_abs_s2_ratio: None,
        barrier_escapes: 0,
        first_barrier_escape_s: None,
        duration: 2.0,
    };
    RunResult {
        planned: PlannedRun {
            scenario: name.to_string(),
            plant: "analytic",
            controller: ci,
            run: scenario(name),
            user: None,
        },
        output: RunOutput::from_parts(
            Trajectory::default(),
            metrics,
            stopped.then(|| Error::NonFinite {
                t: 1.0,
                what: "plant state".into(),
            }),
        ),
        alpha_residual_deg: m.residual,
    }
}
