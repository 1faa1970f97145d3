//! `[plant]` fields for what only the physics engine shows (the nominal model and every
//! controller ignore them): a payload fixed to a link, a tilted base, end stops the link hits,
//! the flexible joint's mechanical range. The first two change the true arm's description
//! (both plants simulate them exactly: the analytic plant then runs the articulated-body
//! model); the last two are contacts and constraints, which only the rapier plant has.

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::model::{ArmDescription, BodyDesc, Shape, ShapeDesc};
use crate::plant::EndStop;

use super::check::Check;

/// A payload rigidly fixed to a link (a fixed-joint child the controller does not know): a
/// solid sphere of uniform density, or a point mass (radius 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// kg, > 0.
    pub mass_kg: f64,
    /// The payload's centre in the link's frame, m. Default: the arm's tip point
    /// (`<flexarm:tip>`) on the last link; required when the URDF names no tip or for another
    /// stage.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_m: Option<[f64; 3]>,
    /// Sphere radius, m (inertia 2/5 m r² about its centre, and its collision shape). Default
    /// 0: a point mass.
    #[serde(default)]
    pub radius_m: f64,
    /// The stage whose link carries it, 1…N. Default: N (the last link).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage: Option<usize>,
}

/// The base tilted by `angle_deg` about `axis` (base frame): gravity in the base frame is
/// g_b = R(axis, −φ) g, so an arm that turns in a horizontal plane feels g sin φ in its plane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TiltSpec {
    /// φ, degrees, |φ| ≤ 180.
    pub angle_deg: f64,
    /// Unit (or any non-zero) axis in the base frame. Default [1, 0, 0].
    #[serde(default = "x_axis")]
    pub axis: [f64; 3],
}

fn x_axis() -> [f64; 3] {
    [1.0, 0.0, 0.0]
}

/// An end stop: a post in the plane of link j that the link hits (rapier plant only). For
/// stage 1 it is fixed to the base; for stage j > 1 it is fixed to link j−1 (a stop between
/// two links of a chain). The post's face is the plane through motor axis j at link j's
/// angle yj = `angle_deg` (relative to link j−1), offset by link j's half-thickness, so the
/// link's side touches it exactly when yj reaches `angle_deg` from the side of yj = 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndStopSpec {
    /// Link j's angle yj at contact, degrees, in (−180, 180) and ≠ 0: a positive angle stops
    /// motion towards larger yj, a negative one towards smaller.
    pub angle_deg: f64,
    /// The stage j whose link hits it, 1…N. Default 1 (link 1, the post on the base).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage: Option<usize>,
    /// Coefficient of restitution e ∈ [0, 1] (the rebound speed over the impact speed).
    /// Default 0: a dead stop.
    #[serde(default)]
    pub restitution: f64,
    /// Coulomb friction coefficient μ ≥ 0 between link and post. Default 0.
    #[serde(default)]
    pub friction: f64,
    /// The post's radial span [inner, outer] from motor axis j, m. Default: from half of
    /// link j's reach to 1.5 times it (the reach: the farthest point of its geometry).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<[f64; 2]>,
}

/// Friction on the motor joints beyond the URDF's (`[plant.friction]`): Coulomb friction,
/// regularized as −Fc tanh(θ̇/ωs) ([`crate::model::CoulombFriction`]), and extra viscous
/// friction added to Beq. Both plants simulate it exactly; every controller's nominal model
/// keeps the URDF's values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// Fc, N m, ≥ 0: the Coulomb friction torque at the output shaft. It replaces the URDF's
    /// `<dynamics friction>` of the motor joint. Default: the URDF's (0 when it has none), so
    /// a table with only `velocity_scale_rad_s` changes only ωs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coulomb_nm: Option<f64>,
    /// ωs, rad/s, > 0: the tanh regularization's velocity scale. Default 0.01 rad/s (2.6 % of
    /// the link's peak rate on the paper's sine); the resolver refuses an ωs so small that the
    /// integration step cannot resolve it.
    #[serde(default = "default_coulomb_velocity")]
    pub velocity_scale_rad_s: f64,
    /// N m s/rad, ≥ 0: viscous friction added to the URDF's Beq. Default 0.
    #[serde(default)]
    pub extra_viscous_nms: f64,
    /// The stages whose motor joints have it, 1…N. Default: every stage.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<usize>,
}

fn default_coulomb_velocity() -> f64 {
    crate::model::DEFAULT_COULOMB_VELOCITY
}

/// What `[plant]` asks of the physics beyond the URDF, resolved.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Physics {
    pub end_stops: Vec<EndStop>,
}

/// The true arm: `arm` with its stiffness scaled, then the payload, the tilt, the friction and
/// the flex range applied. Every number is checked (the error names the field). Without any of them
/// the result is `arm.with_stiffness_scale(scale)`, bit for bit.
pub(super) fn true_arm(
    arm: &ArmDescription,
    plant: &super::PlantSpec,
    c: &Check,
) -> Result<ArmDescription> {
    let mut d = arm.with_stiffness_scale(plant.stiffness_scale);
    let n = d.n_stages();
    if let Some(p) = &plant.payload {
        c.positive("plant.payload.mass_kg", p.mass_kg, "kg")?;
        if !(p.radius_m.is_finite() && p.radius_m >= 0.0) {
            return Err(c.bad(
                "plant.payload.radius_m",
                format!("{}: must be ≥ 0 (m; 0 = a point mass)", p.radius_m),
            ));
        }
        let stage = p.stage.unwrap_or(n);
        if !(1..=n).contains(&stage) {
            return Err(c.bad(
                "plant.payload.stage",
                format!("{stage}: this arm has stages 1…{n}"),
            ));
        }
        let at = match (p.position_m, &d.tip) {
            (Some(v), _) => Vector3::from(v),
            (None, Some(t)) if stage == n => *t,
            _ => {
                return Err(c.bad(
                    "plant.payload.position_m",
                    format!("missing: the URDF names no tip point of link {stage}; give the payload's centre in that link's frame, m, e.g. position_m = [0.298, 0, 0]"),
                ))
            }
        };
        if !at.iter().all(|v| v.is_finite()) {
            return Err(c.bad(
                "plant.payload.position_m",
                format!("{:?}: must be finite (m)", at.as_slice()),
            ));
        }
        let link = &mut d.stages[stage - 1].link;
        let i = 0.4 * p.mass_kg * p.radius_m * p.radius_m;
        let mut payload =
            BodyDesc::new("payload", p.mass_kg, at, Matrix3::from_diagonal_element(i));
        if p.radius_m > 0.0 {
            payload.collision.push(ShapeDesc {
                shape: Shape::Sphere { radius: p.radius_m },
                xyz: at,
                rot: Rotation3::identity(),
                link: "payload".into(),
            });
        }
        *link = BodyDesc::merge(&link.name.clone(), &[link.clone(), payload]);
    }
    if let Some(t) = &plant.tilt {
        c.finite("plant.tilt.angle_deg", t.angle_deg)?;
        if t.angle_deg.abs() > 180.0 {
            return Err(c.bad(
                "plant.tilt.angle_deg",
                format!("{}: must be in [−180, 180] degrees", t.angle_deg),
            ));
        }
        let axis = Vector3::from(t.axis);
        let Some(axis) = Unit::try_new(axis, 1e-12).filter(|_| axis.iter().all(|v| v.is_finite()))
        else {
            return Err(c.bad(
                "plant.tilt.axis",
                format!(
                    "{:?}: must be a finite, non-zero vector (base frame)",
                    t.axis
                ),
            ));
        };
        d.gravity = Rotation3::from_axis_angle(&axis, -t.angle_deg.to_radians()) * d.gravity;
    }
    if let Some(f) = &plant.friction {
        for (field, v, unit) in [
            (
                "plant.friction.coulomb_nm",
                f.coulomb_nm.unwrap_or(0.0),
                "N m",
            ),
            (
                "plant.friction.extra_viscous_nms",
                f.extra_viscous_nms,
                "N m s/rad",
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(c.bad(field, format!("{v}: must be a finite number ≥ 0 ({unit})")));
            }
        }
        c.positive(
            "plant.friction.velocity_scale_rad_s",
            f.velocity_scale_rad_s,
            "rad/s",
        )?;
        if let Some(&j) = f.stages.iter().find(|&&j| !(1..=n).contains(&j)) {
            return Err(c.bad(
                "plant.friction.stages",
                format!("{j}: this arm has stages 1…{n}"),
            ));
        }
        for (k, s) in d.stages.iter_mut().enumerate() {
            if f.stages.is_empty() || f.stages.contains(&(k + 1)) {
                s.coulomb = crate::model::CoulombFriction {
                    torque: f.coulomb_nm.unwrap_or(s.coulomb.torque),
                    velocity_scale: f.velocity_scale_rad_s,
                };
                s.beq += f.extra_viscous_nms;
            }
        }
    }
    if let Some(r) = plant.flex_range_deg {
        if !(r.is_finite() && r > 0.0 && r < 180.0) {
            return Err(c.bad(
                "plant.flex_range_deg",
                format!("{r}: must be in (0, 180) degrees (the flexible joint's stops at ±range from the spring's rest angle)"),
            ));
        }
        for s in &mut d.stages {
            let r = r.to_radians();
            s.flex_joint.limits = Some((s.rest_angle - r, s.rest_angle + r));
        }
    }
    Ok(d)
}

/// The end stops of `[[plant.end_stops]]` for the true arm `arm` (posts in the frame of the
/// body they are fixed to: the base for stage 1, link j−1 for stage j).
pub(super) fn end_stops(
    arm: &ArmDescription,
    specs: &[EndStopSpec],
    c: &Check,
) -> Result<Vec<EndStop>> {
    let mut out = Vec::new();
    for (k, e) in specs.iter().enumerate() {
        let f = |name: &str| format!("plant.end_stops[{k}].{name}");
        c.finite(&f("angle_deg"), e.angle_deg)?;
        if e.angle_deg == 0.0 || e.angle_deg.abs() >= 180.0 {
            return Err(c.bad(
                &f("angle_deg"),
                format!("{}: must be in (−180, 180) degrees and ≠ 0 (the arm starts at yj = 0 on the free side)", e.angle_deg),
            ));
        }
        let n = arm.n_stages();
        let stage = e.stage.unwrap_or(1);
        if !(1..=n).contains(&stage) {
            return Err(c.bad(&f("stage"), format!("{stage}: this arm has stages 1…{n}")));
        }
        if !(0.0..=1.0).contains(&e.restitution) {
            return Err(c.bad(
                &f("restitution"),
                format!("{}: must be in [0, 1]", e.restitution),
            ));
        }
        if !(e.friction.is_finite() && e.friction >= 0.0) {
            return Err(c.bad(&f("friction"), format!("{}: must be ≥ 0", e.friction)));
        }
        let s = &arm.stages[stage - 1];
        if s.link.collision.is_empty() {
            return Err(c.bad(
                "plant.end_stops",
                format!("link '{}' has no <collision> geometry in {}: an end stop needs the link's shape (add a <collision> to the link)", s.link.name, arm.source),
            ));
        }
        // Link j's frame at θj = αj = 0 in its parent's frame (the base or link j−1): motor
        // origin, then the flex origin.
        let (m, fj) = (&s.motor_joint, &s.flex_joint);
        let axis = (m.origin_rot * m.axis).normalize();
        let link_rot = m.origin_rot * fj.origin_rot;
        let link_org = m.origin_xyz + m.origin_rot * fj.origin_xyz;
        // In-plane radial direction of the link (its COM's, or the first shape's).
        let probe = if (s.link.com - axis * s.link.com.dot(&axis)).norm() > 1e-9 {
            s.link.com
        } else {
            s.link.collision[0].xyz
        };
        let radial = link_rot * probe;
        let radial = (radial - axis * radial.dot(&axis)).normalize();
        if !radial.iter().all(|v| v.is_finite()) {
            return Err(c.bad("plant.end_stops", format!("link '{}' has its mass and geometry on its axis: an end stop needs a link that reaches out", s.link.name)));
        }
        let tangent = axis.cross(&radial);
        // The link geometry's extent: reach (radial), half-thickness (tangential), axial span.
        let (mut reach, mut half_t, mut lo, mut hi) = (0.0f64, 0.0f64, f64::MAX, f64::MIN);
        for sh in &s.link.collision {
            for p in shape_corners(sh) {
                let w = link_org + link_rot * p - m.origin_xyz;
                reach = reach.max(w.dot(&radial));
                half_t = half_t.max(w.dot(&tangent).abs());
                lo = lo.min(w.dot(&axis));
                hi = hi.max(w.dot(&axis));
            }
        }
        let [r_in, r_out] = e.radius_m.unwrap_or([0.5 * reach, 1.5 * reach]);
        if !(r_in.is_finite() && r_out.is_finite() && 0.0 <= r_in && r_in < r_out) {
            return Err(c.bad(
                &f("radius_m"),
                format!("[{r_in}, {r_out}]: give 0 ≤ inner < outer, m from the motor axis"),
            ));
        }
        // The post: 2 cm thick beyond its face, spanning the link's axial extent plus 1 cm.
        let psi = e.angle_deg.to_radians();
        let side = psi.signum();
        let rot_psi = Rotation3::from_axis_angle(&Unit::new_normalize(axis), psi);
        let (rad, tan) = (rot_psi * radial, rot_psi * tangent);
        let thick = 0.02;
        let centre = m.origin_xyz
            + rad * (0.5 * (r_in + r_out))
            + tan * side * (half_t + 0.5 * thick)
            + axis * (0.5 * (lo + hi));
        let rot = Rotation3::from_basis_unchecked(&[rad, tan, axis]);
        out.push(EndStop {
            stage: stage - 1,
            angle: psi,
            restitution: e.restitution,
            friction: e.friction,
            contact_radius: reach.min(r_out),
            centre,
            rot,
            half: Vector3::new(0.5 * (r_out - r_in), 0.5 * thick, 0.5 * (hi - lo) + 0.01),
        });
    }
    Ok(out)
}

/// Points that bound a shape (body frame): a box's 8 corners; a sphere's, cylinder's or
/// capsule's bounding-box corners; a mesh's vertices.
fn shape_corners(s: &ShapeDesc) -> Vec<Vector3<f64>> {
    let half = match &s.shape {
        Shape::Box { size } => size / 2.0,
        Shape::Sphere { radius } => Vector3::repeat(*radius),
        Shape::Cylinder { radius, length } => Vector3::new(*radius, *radius, length / 2.0),
        Shape::Capsule { radius, length } => Vector3::new(*radius, *radius, length / 2.0 + radius),
        Shape::Mesh { vertices, .. } => {
            return vertices.iter().map(|v| s.xyz + s.rot * v).collect()
        }
    };
    let mut out = Vec::with_capacity(8);
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                out.push(s.xyz + s.rot * Vector3::new(sx * half.x, sy * half.y, sz * half.z));
            }
        }
    }
    out
}
