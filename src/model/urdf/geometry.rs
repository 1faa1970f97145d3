//! The geometry check: each link's `<collision>` geometry at its density against its
//! `<inertial>` (`urdf/README.md`, "Geometry"), a warning (or an error under
//! [`UrdfOptions::strict_geometry`](super::UrdfOptions)) when they disagree by more than
//! [`GEOMETRY_TOL`].

use std::collections::HashMap;

use nalgebra::{Matrix3, Vector3};

use super::bodies::body_desc;
use super::loader::Loader;
use crate::error::Result;
use crate::model::arm::{BodyDesc, ShapeDesc};

impl<'a, 'r> Loader<'a, 'r>
where
    'a: 'r,
{
    /// For every link with both `<inertial>` and `<collision>`: the mass properties of the
    /// geometry ([`crate::model::shape::mass_properties`]) at the link's density
    /// (`<flexarm:density>`, or mass / volume) against the inertial. A mass, COM or inertia
    /// that differs by more than [`GEOMETRY_TOL`] is a warning naming the link and both values.
    pub(super) fn geometry_warnings(
        &self,
        shapes: &HashMap<&str, Vec<ShapeDesc>>,
    ) -> Result<Vec<String>> {
        let mut out = Vec::new();
        for l in &self.link_order {
            let link = self.links[l];
            if link.collision.is_empty() || !self.xml.has_child("link", l, "inertial") {
                continue;
            }
            let b = body_desc(link, self.xml)?;
            let shapes = &shapes[l];
            let volume: f64 = shapes.iter().map(|s| s.shape.volume()).sum();
            let (rho, how) = match self.ext.densities.get(*l) {
                Some((rho, _)) => (*rho, format!("<flexarm:density> {rho} kg/m³")),
                None => (
                    b.mass / volume,
                    format!(
                        "{:.6e} kg/m³ implied by <mass> {} kg over the geometry's {volume:.6e} m³",
                        b.mass / volume,
                        b.mass
                    ),
                ),
            };
            let Some(crate::model::shape::MassProperties {
                mass: m,
                com: c,
                inertia: i,
            }) = crate::model::shape::mass_properties(shapes, rho)
            else {
                out.push(format!("{}: link '{l}': its <collision> geometry encloses no volume (a mesh that is not closed?), so there are no mass properties to check; its <inertial> is used as written", self.source));
                continue;
            };
            if let Some(diff) = geometry_mismatch(&b, m, &c, &i) {
                let d = |m: &Matrix3<f64>| {
                    format!(
                        "[{:.6e} {:.6e} {:.6e} | {:.6e} {:.6e} {:.6e}]",
                        m[(0, 0)],
                        m[(1, 1)],
                        m[(2, 2)],
                        m[(0, 1)],
                        m[(0, 2)],
                        m[(1, 2)]
                    )
                };
                out.push(format!(
                    "{}: link '{l}': its <collision> geometry disagrees with its <inertial> by {diff} (tolerance {:.0} %): the geometry at density {how} gives mass {m:.6} kg, COM [{:.6} {:.6} {:.6}] m, inertia [ixx iyy izz | ixy ixz iyz] {} kg m²; the <inertial> says mass {:.6} kg, COM [{:.6} {:.6} {:.6}] m, inertia {} kg m². Fix the <inertial> or the geometry (the dynamics use the <inertial>)",
                    self.source,
                    GEOMETRY_TOL * 100.0,
                    c.x, c.y, c.z, d(&i), b.mass, b.com.x, b.com.y, b.com.z, d(&b.inertia)
                ));
            }
        }
        Ok(out)
    }
}

/// How far a link's geometry may be from its `<inertial>` before the loader warns: 5 %
/// relative in mass, in the inertia tensor (Frobenius norm) and in the COM (against the radius
/// of gyration √(tr I / 2m)). Hand-made geometry approximates a real part to a few per cent; a
/// factor 2 is a unit or formula slip.
pub const GEOMETRY_TOL: f64 = 0.05;

/// The largest relative difference between `b` and geometry mass properties (m, c, i), as text,
/// if it exceeds [`GEOMETRY_TOL`].
fn geometry_mismatch(b: &BodyDesc, m: f64, c: &Vector3<f64>, i: &Matrix3<f64>) -> Option<String> {
    let gyration = (b.inertia.trace() / (2.0 * b.mass)).sqrt();
    let worst = [
        ("mass", (m - b.mass).abs() / b.mass),
        ("COM", (c - b.com).norm() / gyration),
        ("inertia", (i - b.inertia).norm() / b.inertia.norm()),
    ]
    .into_iter()
    .fold(("", 0.0), |a, x| if x.1 > a.1 { x } else { a });
    (worst.1 > GEOMETRY_TOL).then(|| format!("{:.1} % in {}", worst.1 * 100.0, worst.0))
}
