//! The rigid bodies: each link's `<inertial>` (checked), the links fixed to a moving link merged
//! into its body by the parallel-axis theorem, and each link's `<collision>` shapes.

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

use super::loader::{rotation, Loader, Pose};
use super::xml::Xml;
use crate::error::Result;
use crate::model::arm::{BodyDesc, Shape, ShapeDesc};

impl<'a, 'r> Loader<'a, 'r>
where
    'a: 'r,
{
    /// The rigid body whose frame is link `name`: that link and every link fixed to it, merged.
    /// `shapes`: every link's collision shapes in its own frame ([`Loader::shapes`]).
    pub(super) fn body(
        &self,
        name: &str,
        shapes: &HashMap<&str, Vec<ShapeDesc>>,
    ) -> Result<BodyDesc> {
        let mut parts = Vec::new();
        let mut collision = Vec::new();
        for l in &self.link_order {
            let p = &self.placement[l];
            if p.body != name {
                continue;
            }
            for mut s in shapes[l].iter().cloned() {
                if let Some(pose) = p.pose {
                    s.xyz = pose.p + pose.r * s.xyz;
                    s.rot = pose.r * s.rot;
                }
                collision.push(s);
            }
            if !self.xml.has_child("link", l, "inertial") {
                continue;
            }
            let b = body_desc(self.links[l], self.xml)?;
            parts.push(match p.pose {
                None => b,
                Some(pose) => BodyDesc::new(
                    &b.name,
                    b.mass,
                    pose.p + pose.r * b.com,
                    pose.r.matrix() * b.inertia * pose.r.matrix().transpose(),
                ),
            });
        }
        let merged = match parts.len() {
            0 => return Err(self.xml.err(
                &self.xml.el("link", name, &[]),
                "a moving link has no mass: give it an <inertial> (or fix a part with one to it)",
            )),
            // A single part is used as read (the shipped SRV02 file loads bit for bit as before).
            1 if parts[0].name == name => parts.pop().unwrap(),
            _ => BodyDesc::merge(name, &parts),
        };
        Ok(BodyDesc {
            collision,
            ..merged
        })
    }

    /// A link's `<collision>` elements as shapes in the link's frame (meshes read from their
    /// files, relative to the URDF's folder).
    pub(super) fn shapes(&self, link: &urdf_rs::Link) -> Result<Vec<ShapeDesc>> {
        let mut out = Vec::new();
        for (k, c) in link.collision.iter().enumerate() {
            let el = format!(
                "{}, <collision> #{}",
                self.xml.el("link", &link.name, &[]),
                k + 1
            );
            let bad = |what: &str, v: f64| {
                self.xml.err(
                    &el,
                    format!("geometry {what} = {v} m: must be a finite number > 0"),
                )
            };
            let pos = |what: &str, v: f64| {
                if v.is_finite() && v > 0.0 {
                    Ok(v)
                } else {
                    Err(bad(what, v))
                }
            };
            let shape = match &c.geometry {
                urdf_rs::Geometry::Box { size } => {
                    for (i, v) in size.0.iter().enumerate() {
                        pos(&format!("box size[{i}]"), *v)?;
                    }
                    Shape::Box {
                        size: Vector3::from(size.0),
                    }
                }
                urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
                    radius: pos("cylinder radius", *radius)?,
                    length: pos("cylinder length", *length)?,
                },
                urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
                    radius: pos("capsule radius", *radius)?,
                    length: pos("capsule length", *length)?,
                },
                urdf_rs::Geometry::Sphere { radius } => Shape::Sphere {
                    radius: pos("sphere radius", *radius)?,
                },
                urdf_rs::Geometry::Mesh { filename, scale } => {
                    let scale = scale.map_or([1.0; 3], |s| s.0);
                    let (vertices, triangles) =
                        crate::model::mesh::read(filename, self.source, scale)
                            .map_err(|m| self.xml.err(&el, m))?;
                    Shape::Mesh {
                        file: filename.clone(),
                        vertices,
                        triangles,
                    }
                }
            };
            let pose = Pose::of(&c.origin);
            out.push(ShapeDesc {
                shape,
                xyz: pose.p,
                rot: pose.r,
                link: link.name.clone(),
            });
        }
        Ok(out)
    }
}

/// One link's own `<inertial>` in its link frame: mass > 0 and a positive definite tensor.
pub(super) fn body_desc(link: &urdf_rs::Link, xml: &Xml) -> Result<BodyDesc> {
    let m = link.inertial.mass.value;
    if !(m.is_finite() && m > 0.0) {
        return Err(xml.err(
            &xml.el("link", &link.name, &["inertial", "mass"]),
            format!("mass = {m} kg: an <inertial> needs a mass > 0 (a massless frame, such as a tip marker, has no <inertial> at all)"),
        ));
    }
    let i = &link.inertial.inertia;
    let local = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    // Positive definite ⇔ a Cholesky factor exists; this rejects zero or negative moments.
    if local.iter().any(|v| !v.is_finite()) || local.cholesky().is_none() {
        return Err(xml.err(
            &xml.el("link", &link.name, &["inertial", "inertia"]),
            format!(
                "ixx={} iyy={} izz={} (ixy={} ixz={} iyz={}) kg m² is not positive definite: every principal moment must be > 0 (a zero or negative moment is not a physical body; check signs and units)",
                i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz
            ),
        ));
    }
    let r = rotation(&link.inertial.origin.rpy);
    let o = &link.inertial.origin.xyz;
    Ok(BodyDesc::new(
        &link.name,
        m,
        Vector3::new(o[0], o[1], o[2]),
        r.matrix() * local * r.matrix().transpose(),
    ))
}
