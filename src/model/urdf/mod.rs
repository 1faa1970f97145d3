//! Loading the arm's description from URDF: any serial chain of N motor + flex stages hanging
//! from a fixed root (urdf-rs for the standard elements, a small roxmltree pass for
//! `<transmission>`, for the line numbers of error messages and for the `flexarm:*` extension
//! elements, which urdf-rs drops). `urdf/README.md` documents every element, unit and rule.
//!
//! The tree is read as follows. Fixed joints are merged: every link joined to its parent by
//! `type="fixed"` is part of its parent's rigid body (mass, COM and inertia combined with the
//! parallel-axis theorem and the joint's rotation), so a payload or the next motor's stator is a
//! fixed-joint child. The moving (`revolute`/`continuous`) joints then form one chain from the
//! root: motor 1, flex 1, motor 2, flex 2, … ; a motor joint is the one a `<flexarm:motor
//! joint=…>` names, a flex joint the one a `<flexarm:spring joint=…>` names, and each flex joint
//! must be coaxial with its stage's motor joint.
//!
//! The loaded [`ArmDescription`] is the single source of both plants: the analytic model takes
//! its lumped parameters ([`StageDesc::lumped`](crate::model::StageDesc::lumped): Jeq and Jarm
//! derived from the inertials about the joint axes), the rapier plant builds its bodies and
//! joints from the same [`BodyDesc`](crate::model::BodyDesc) /
//! [`JointDesc`](crate::model::JointDesc).
//!
//! One file per job: `xml` (the roxmltree view, attributes, line numbers), `extensions` (the
//! `flexarm:` elements and gear ratios), `loader` (the tree, the placement of each link, the
//! assembly), `chain` (the moving joints), `bodies` (inertials, merged bodies, collision
//! shapes) and `geometry` (the geometry/inertial check).

mod bodies;
mod chain;
mod extensions;
mod geometry;
mod loader;
mod xml;

use std::path::Path;

use crate::error::{Error, Result};
use crate::model::arm::ArmDescription;

use extensions::Extensions;
pub use geometry::GEOMETRY_TOL;
use loader::Loader;
use xml::Xml;

/// Namespace URI of the extension elements (`xmlns:flexarm="urn:flexarm:urdf:1"`).
pub const FLEXARM_NS: &str = "urn:flexarm:urdf:1";

/// How the loader treats what it can check but the dynamics do not need.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct UrdfOptions {
    /// A link whose `<collision>` geometry disagrees with its `<inertial>` by more than
    /// [`GEOMETRY_TOL`] is an error (`flexarm --strict`) instead of a warning in
    /// [`ArmDescription::warnings`]. Default `false`: warn.
    pub strict_geometry: bool,
}

impl ArmDescription {
    /// The embedded `urdf/srv02_rotflex.urdf` (paper Table 1).
    pub fn srv02() -> Self {
        Self::from_urdf_str(super::SRV02_URDF, super::SRV02_URDF_NAME)
            .expect("the embedded URDF is valid (checked by tests)")
    }

    /// Loads a URDF file with the default [`UrdfOptions`] (a geometry mismatch warns).
    pub fn from_file(path: &Path) -> Result<Self> {
        Self::from_file_with(path, &UrdfOptions::default())
    }

    /// Loads a URDF file with `opts`.
    pub fn from_file_with(path: &Path, opts: &UrdfOptions) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::from_urdf_str_with(&text, &path.display().to_string(), opts)
    }

    /// Parses URDF text with the default [`UrdfOptions`]; `source` names it in errors.
    pub fn from_urdf_str(text: &str, source: &str) -> Result<Self> {
        Self::from_urdf_str_with(text, source, &UrdfOptions::default())
    }

    /// Parses URDF text with `opts`; `source` names it in errors.
    pub fn from_urdf_str_with(text: &str, source: &str, opts: &UrdfOptions) -> Result<Self> {
        let doc = roxmltree::Document::parse(text).map_err(|e| {
            let pos = e.pos();
            // roxmltree reports a truncated file at 1:1; its end is where the fix goes.
            let at = match e {
                roxmltree::Error::UnexpectedEndOfStream => format!(
                    "line {} (the end of the file; an element or comment is not closed)",
                    text.lines().count()
                ),
                _ => format!("line {}, column {}", pos.row, pos.col),
            };
            Error::urdf(
                source,
                "robot",
                format!(
                    "malformed XML at {at}: {e}; fix the XML syntax there (every element closed, attributes quoted; `xmllint --noout` shows the same error)"
                ),
            )
        })?;
        let robot_el = doc.root_element();
        if robot_el.tag_name().name() != "robot" {
            return Err(Error::urdf(
                source,
                robot_el.tag_name().name(),
                "the root element must be <robot>",
            ));
        }
        let xml = Xml { doc: &doc, source };
        let ext = Extensions::read(&xml)?;
        let robot = urdf_rs::read_from_string(text)
            .map_err(|e| Error::urdf(source, "robot", format!("not valid URDF: {e}")))?;
        Loader::new(&xml, &ext, &robot)?.build(opts)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::arm::BodyDesc;
    use nalgebra::{Matrix3, Vector3};

    /// The embedded URDF gives exactly the paper's Table 1 and the 4-state coefficients
    /// computed by hand from it. Tolerance 1e-9 relative: the inputs are exact decimals, so only
    /// round-off of a few operations separates the two.
    #[test]
    fn embedded_urdf_gives_paper_coefficients() {
        let d = ArmDescription::srv02();
        let p = &d.lumped().expect("one stage");
        let paper = crate::model::ArmParams::paper();
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(p.jeq, paper.jeq) < 1e-9, "Jeq {}", p.jeq);
        assert!(
            rel(p.jarm, paper.jarm) < 1e-9,
            "Jarm {} (off-axis COM + parallel axis)",
            p.jarm
        );
        assert_eq!(
            (p.beq, p.ks, p.km, p.kg, p.kt, p.rm, p.eta_m, p.eta_g),
            (0.015, 1.3, 0.0077, 70.0, 0.00767, 2.6, 0.69, 0.90)
        );
        let c = p.coefficients();
        // By hand: a1 = −1.3/0.0033, b1 = 1.3/0.0018,
        // F1 = (0.015·2.6 + 0.69·0.9·0.00767·0.0077·4900)/(0.0018·2.6), F2 = 0.69·0.9·0.00767·70/(0.0018·2.6).
        let f1 = (0.015 * 2.6 + 0.69 * 0.9 * 0.00767 * 0.0077 * 4900.0) / (0.0018 * 2.6);
        let f2 = 0.69 * 0.9 * 0.00767 * 70.0 / (0.0018 * 2.6);
        assert!(rel(c.a1, -393.939_393_939_393_9) < 1e-9, "a1 {}", c.a1);
        assert!(rel(c.b1, 722.222_222_222_222_2) < 1e-9, "b1 {}", c.b1);
        assert!(
            rel(c.f1, f1) < 1e-9 && rel(c.f1, 46.7330) < 1e-5,
            "F1 {}",
            c.f1
        );
        assert!(
            rel(c.f2, f2) < 1e-9 && rel(c.f2, 71.2425) < 1e-5,
            "F2 {}",
            c.f2
        );
    }

    /// Merging two point-like parts: 1 kg at x = 0 and 3 kg at x = 1 m have their COM at
    /// x = 0.75 m and, about the z axis through it, I = 1·0.75² + 3·0.25² = 0.75 kg m²
    /// (tolerance: a few round-offs of O(1) numbers).
    #[test]
    fn merge_is_the_parallel_axis_theorem() {
        let p = |m: f64, x: f64| BodyDesc::new("p", m, Vector3::new(x, 0.0, 0.0), Matrix3::zeros());
        let b = BodyDesc::merge("b", &[p(1.0, 0.0), p(3.0, 1.0)]);
        assert_eq!(b.mass, 4.0);
        assert!((b.com.x - 0.75).abs() < 1e-15);
        assert!((b.inertia[(2, 2)] - 0.75).abs() < 1e-14);
        assert!((b.inertia[(1, 1)] - 0.75).abs() < 1e-14);
        assert!(b.inertia[(0, 0)].abs() < 1e-15);
    }
}
