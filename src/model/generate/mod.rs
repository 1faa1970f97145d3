//! Arm specs → URDF: an N-stage serial flexible-joint arm described as plain data (TOML, one
//! `[[stage]]` table per stage, SI units; every field, unit and default in `urdf/README.md`) is
//! written as a URDF file that
//! [`ArmDescription::from_urdf_str`](crate::model::ArmDescription::from_urdf_str) loads and that
//! other URDF tools read too (standard elements for everything URDF can say, the rest in the
//! `flexarm:` namespace). Three presets are built in ([`Preset`]): the SRV02 of the paper, Quanser's 2-DOF
//! serial flexible link, and a chain of identical SRV02 stages.
//!
//! Geometry (the same for every stage; `plane` picks the axes):
//! - `horizontal`: every joint axis is +z, each link extends along its frame's +x; gravity (the
//!   default (0, 0, −9.81)) is along the axes and exerts no torque.
//! - `vertical`: every joint axis is +y, each link extends along its frame's −z, so at q = 0 the
//!   chain hangs straight down and gravity is restoring.
//!
//! Motor joint 1 sits `base_height` along the axis from the base frame; motor joint j + 1 sits
//! `length` along link j; each flex joint sits `hub_height` along the axis from its motor joint;
//! the tip (a massless link named `tip` with `<flexarm:tip>`) sits `length` along the last link.
//!
//! One file per job: `spec` (the TOML schema and its parsing), `check` (every value checked,
//! defaults filled), `write_urdf` and `write_toml` (the two writers), `presets`.

mod check;
mod presets;
mod spec;
mod write_toml;
mod write_urdf;

use std::path::Path;

use crate::error::Result;

pub use presets::Preset;
use spec::default_gravity;
pub use spec::{ArmSpec, MotorSpec, PayloadSpec, Plane, StageSpec, StatorSpec, MAX_STAGES};

/// Where `flexarm arm` takes its spec from.
#[derive(Clone, Debug)]
pub enum ArmInput<'a> {
    Preset(Preset),
    File(&'a Path),
}

/// What `flexarm arm` writes: the URDF of `input`, or with `print_spec` its spec as commented
/// TOML.
pub fn render(input: &ArmInput, print_spec: bool) -> Result<String> {
    let (spec, origin, source) = match input {
        ArmInput::Preset(p) => (
            p.spec()?,
            p.describe(),
            format!("preset {}", p.command_line()),
        ),
        ArmInput::File(path) => {
            let name = path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            );
            (
                ArmSpec::from_file(path)?,
                format!("the arm spec {name}"),
                path.display().to_string(),
            )
        }
    };
    if print_spec {
        Ok(spec.to_toml())
    } else {
        spec.to_urdf(&origin, &source)
    }
}
