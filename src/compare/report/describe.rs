//! What each reference is, in words (the report's "On what" table; each controller describes
//! itself: `Controller::describe`).

use crate::scenario::{PerStage, ReferenceSpec};

/// The references of a scenario in words (one per stage, `; `-separated), or "none".
pub(super) fn describe_references(r: &Option<PerStage<ReferenceSpec>>) -> String {
    match r {
        None => "none".into(),
        Some(PerStage::One(r)) => describe_reference(r),
        Some(PerStage::Each(v)) => v
            .iter()
            .map(describe_reference)
            .collect::<Vec<_>>()
            .join("; "),
    }
}

/// A reference in words: "35° sin(2π·0.1 t), C4 onset over 1 s", "±35° square, …".
pub(super) fn describe_reference(r: &ReferenceSpec) -> String {
    match r {
        ReferenceSpec::Sine {
            amplitude_deg,
            frequency_hz,
            phase_deg,
            onset_s,
        } => {
            let onset = if *onset_s > 0.0 {
                format!(", C4 onset over {onset_s} s")
            } else {
                ", raw".into()
            };
            let phase = if *phase_deg != 0.0 {
                format!(" + {phase_deg}°")
            } else {
                String::new()
            };
            format!("{amplitude_deg}° sin(2π·{frequency_hz} t{phase}){onset}")
        }
        ReferenceSpec::Square {
            amplitude_deg,
            period_s,
        } => format!("±{amplitude_deg}° square, period {period_s} s, raw"),
        ReferenceSpec::PrefilteredSquare {
            amplitude_deg,
            period_s,
            omega_f,
        } => {
            format!("±{amplitude_deg}° square, period {period_s} s, through ωf⁴/(s+ωf)⁴, ωf = {omega_f} rad/s")
        }
    }
}
