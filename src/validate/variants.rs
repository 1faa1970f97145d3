//! The rapier variant study: every combination of spring and damping model, input sampling and
//! internal substeps that `[plant.rapier]` offers, on the open-loop cases (the SRV02's, and the
//! chains' over 2 s), against the analytic reference (how `RapierOptions`' default was chosen,
//! for the SRV02 and for chains).

use std::fmt::Write as _;

use super::cases::{chain_scenarios, compare, open_loop_case, open_loop_scenarios, timed_run};
use crate::error::Result;
use crate::plant::rapier::{DampingModel, InputSampling, RapierOptions, SpringModel};
use crate::scenario::PlantKind;
use crate::text::sci;

/// One rapier variant on one open-loop case at one step.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantRow {
    pub variant: String,
    pub case: String,
    pub physics_step: f64,
    pub max_dy_deg: f64,
    pub max_dalpha_deg: f64,
    pub cost_rapier: f64,
}

/// The variants compared by [`variant_study`]: (label, options).
pub fn variants() -> Vec<(String, RapierOptions)> {
    use DampingModel as D;
    use InputSampling as I;
    use SpringModel as S;
    let v = |spring, damping, inputs, solver_substeps| RapierOptions {
        spring,
        damping,
        physics_step_s: 0.0,
        solver_substeps,
        inputs,
    };
    [
        v(S::Implicit, D::Implicit, I::StepStart, 1),
        v(S::Explicit, D::Implicit, I::StepStart, 1),
        v(S::Implicit, D::Explicit, I::StepStart, 1),
        v(S::Explicit, D::Explicit, I::StepStart, 1),
        v(S::Implicit, D::Implicit, I::MidStep, 1),
        v(S::Explicit, D::Implicit, I::MidStep, 1),
        v(S::Explicit, D::Explicit, I::MidStep, 1),
        v(S::Implicit, D::Implicit, I::StepStart, 4),
        v(S::Explicit, D::Implicit, I::StepStart, 4),
    ]
    .into_iter()
    .map(|o| (crate::text::rapier_label(&o), o))
    .collect()
}

/// Steps of the variant study, s.
pub const VARIANT_STEPS: [f64; 3] = [1e-3, 1e-4, 1e-5];

/// Horizon of the chain cases in the variant study, s.
pub const VARIANT_CHAIN_DURATION: f64 = 2.0;

/// Runs every variant of [`variants`] on the SRV02's open-loop cases and on the chains (over
/// `VARIANT_CHAIN_DURATION`) at [`VARIANT_STEPS`], against the analytic reference at the same
/// held input (as in the open-loop validation).
pub fn variant_study(progress: bool) -> Result<Vec<VariantRow>> {
    let mut open = open_loop_scenarios()?;
    open.extend(chain_scenarios(VARIANT_CHAIN_DURATION)?);
    let vars = variants();
    let ticks: u64 = open
        .iter()
        .map(|sc| {
            VARIANT_STEPS
                .iter()
                .map(|h| (sc.spec.timing.duration_s / h).round() as u64)
                .sum::<u64>()
        })
        .sum();
    let pb = crate::progress::bar(
        ticks * (vars.len() as u64 + 1),
        progress,
        crate::progress::VALIDATE,
    );
    let mut done = 0;
    let mut rows = Vec::new();
    for sc in &open {
        for &h in &VARIANT_STEPS {
            let a = open_loop_case(&sc.spec, &sc.source, PlantKind::Analytic, h, None)?;
            let (oa, _) = timed_run(&a, &pb, done)?;
            done += a.sim.ticks;
            for (label, o) in &vars {
                let r = open_loop_case(&sc.spec, &sc.source, PlantKind::Rapier, h, Some(o))?;
                let (or, cr) = timed_run(&r, &pb, done)?;
                done += r.sim.ticks;
                let (dy, dal, _, _, _) = compare(&oa.trajectory, &or.trajectory)?;
                rows.push(VariantRow {
                    variant: label.clone(),
                    case: sc.spec.name.clone(),
                    physics_step: h,
                    max_dy_deg: dy.to_degrees(),
                    max_dalpha_deg: dal.to_degrees(),
                    cost_rapier: cr,
                });
            }
        }
    }
    pb.finish_and_clear();
    Ok(rows)
}

/// The variant table: per variant and case, max|Δy| and max|Δα| at each step, the cost at the
/// finest step and the figure of merit max|Δy| × cost at the finest step (deg · s/s: the
/// error at equal cost for a first-order method, smaller is better).
pub fn variant_table(rows: &[VariantRow]) -> String {
    let mut s = String::new();
    let hs = VARIANT_STEPS.map(|h| format!("{h:e}"));
    let _ = writeln!(
        s,
        "| variant | case | max abs Δy (deg) at h = {} | max abs Δα (deg) at h = {} | cost (s/s) at h = {} | Δy × cost at {} (deg·s/s) |",
        hs.join(" / "),
        hs.join(" / "),
        hs.join(" / "),
        hs[hs.len() - 1]
    );
    s.push_str("|---|---|---:|---:|---:|---:|\n");
    let mut keys: Vec<(&str, &str)> = rows
        .iter()
        .map(|r| (r.variant.as_str(), r.case.as_str()))
        .collect();
    keys.sort_by_key(|k| (k.1, rows.iter().position(|r| r.variant == k.0)));
    keys.dedup();
    for (var, case) in keys {
        let rs: Vec<&VariantRow> = rows
            .iter()
            .filter(|r| r.variant == var && r.case == case)
            .collect();
        let join = |f: &dyn Fn(&VariantRow) -> String| {
            rs.iter().map(|r| f(r)).collect::<Vec<_>>().join(" / ")
        };
        let last = rs.last().expect("a variant has rows");
        let _ = writeln!(
            s,
            "| {var} | {case} | {} | {} | {} | {:.3e} |",
            join(&|r| sci(r.max_dy_deg)),
            join(&|r| sci(r.max_dalpha_deg)),
            join(&|r| format!("{:.3}", r.cost_rapier)),
            last.max_dy_deg * last.cost_rapier
        );
    }
    s
}

/// The variant study's CSV: one row per variant, case and step.
pub(super) fn variant_csv(rows: &[VariantRow]) -> String {
    let mut s = String::from(
        "variant,case,physics_step_s,max_abs_dy_deg,max_abs_dalpha_deg,cost_rapier_s_per_s\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "\"{}\",{},{},{},{},{}",
            r.variant, r.case, r.physics_step, r.max_dy_deg, r.max_dalpha_deg, r.cost_rapier
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nine variants are distinct and their labels spell out every choice (the variant
    /// table and `variants.csv` are keyed by them).
    #[test]
    fn variant_labels_name_every_choice() {
        let v = variants();
        assert_eq!(v.len(), 9);
        let mut labels: Vec<&str> = v.iter().map(|(l, _)| l.as_str()).collect();
        assert_eq!(
            labels[1],
            "spring explicit, damping implicit, inputs step start, 1 substep"
        );
        assert_eq!(
            labels[7],
            "spring implicit, damping implicit, inputs step start, 4 substeps"
        );
        assert_eq!(
            labels[6],
            "spring explicit, damping explicit, inputs mid-step, 1 substep"
        );
        labels.sort();
        labels.dedup();
        assert_eq!(labels.len(), 9);
    }
}
