//! The arm's collision geometry as parry3d shapes (parry3d-f64 0.31, the collision library
//! under rapier3d-f64): the shapes the rapier plant gives its colliders. Their mass properties
//! are the model's ([`crate::model::shape`]); a test here checks them against parry's. parry's
//! glam types stay in the rapier plant's module; the API speaks nalgebra and the crate's types.
//!
//! Conventions (URDF): a box is centred on its frame; a cylinder's and a capsule's axis is the
//! frame's z; parry puts them on y, so they are turned by +90° about x here.

use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::parry::shape::SharedShape;

use super::convert::{rot, v3};
use crate::model::{Shape, ShapeDesc};

/// parry's y-axis shapes (cylinder, capsule) turned so that their axis is the frame's z.
fn y_to_z() -> Rotation {
    Rotation::from_rotation_arc(Vector::Y, Vector::Z)
}

/// The pose of parry's form of `s` in the body frame (the URDF pose, turned for the y-axis
/// shapes).
fn parry_pose(s: &ShapeDesc) -> Pose {
    let pose = Pose::from_parts(v3(&s.xyz), rot(&s.rot));
    match s.shape {
        Shape::Cylinder { .. } | Shape::Capsule { .. } => {
            pose * Pose::from_parts(Vector::ZERO, y_to_z())
        }
        _ => pose,
    }
}

/// The parry shape of `s` and its pose in the body frame (`None` for a mesh parry refuses:
/// fewer than one triangle, or degenerate).
pub(crate) fn parry_shape(s: &ShapeDesc) -> Option<(Pose, SharedShape)> {
    let shape = match &s.shape {
        Shape::Box { size } => SharedShape::cuboid(size.x / 2.0, size.y / 2.0, size.z / 2.0),
        Shape::Sphere { radius } => SharedShape::ball(*radius),
        Shape::Cylinder { radius, length } => SharedShape::cylinder(length / 2.0, *radius),
        Shape::Capsule { radius, length } => SharedShape::capsule_y(length / 2.0, *radius),
        Shape::Mesh {
            vertices,
            triangles,
            ..
        } => SharedShape::trimesh(vertices.iter().map(v3).collect(), triangles.clone()).ok()?,
    };
    Some((parry_pose(s), shape))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::shape::{mass_properties, MassProperties};
    use nalgebra::{Matrix3, Rotation3, Vector3};
    use rapier3d_f64::parry::mass_properties::MassProperties as ParryMass;

    /// parry's mass properties of `shapes` at `density`, body frame, as the loader computed
    /// them before the model had its own: each shape's (a mesh through `from_trimesh`, which
    /// treats it as a closed solid; a TriMesh shape reports zero mass) moved by its pose and
    /// summed by parry.
    fn parry_mass(shapes: &[ShapeDesc], density: f64) -> MassProperties {
        let mut total = ParryMass::default();
        for s in shapes {
            let mp = match &s.shape {
                Shape::Mesh {
                    vertices,
                    triangles,
                    ..
                } => ParryMass::from_trimesh(
                    density,
                    &vertices.iter().map(v3).collect::<Vec<_>>(),
                    triangles,
                ),
                _ => parry_shape(s).unwrap().1.mass_properties(density),
            };
            total += mp.transform_by(&parry_pose(s));
        }
        let c = total.local_com;
        let i = total.reconstruct_inertia_matrix();
        let col = |k: usize| Vector3::new(i.col(k).x, i.col(k).y, i.col(k).z);
        MassProperties {
            mass: total.mass(),
            com: Vector3::new(c.x, c.y, c.z),
            inertia: Matrix3::from_columns(&[col(0), col(1), col(2)]),
        }
    }

    /// The model's mass properties ([`crate::model::shape`]) are parry's, for every shape kind
    /// alone and all of them combined, each at a rotated and offset pose. Tolerance 1e-12
    /// relative (COM against the pose offset, inertia in Frobenius norm): both evaluate the
    /// same closed forms (a mesh: the same exact tetrahedron sums) in f64, apart only in the
    /// order of operations and parry's round trip of every tensor through its principal
    /// moments and a quaternion, each a few 1e-16; a wrong term in a formula is off by ≥ 1e-3.
    #[test]
    fn model_mass_properties_are_parrys() {
        let (a, b, c) = (0.1, 0.2, 0.05);
        // A tetrahedron with outward-oriented faces, off its frame's origin.
        let tetra = Shape::Mesh {
            file: "tetra.obj".into(),
            vertices: [[0.0, 0.0, 0.0], [a, 0.0, 0.0], [0.0, b, 0.0], [0.0, 0.0, c]]
                .map(|p| Vector3::from(p) + Vector3::new(0.02, -0.01, 0.03))
                .to_vec(),
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        };
        let kinds = [
            Shape::Box {
                size: Vector3::new(0.3, 0.02, 0.01),
            },
            Shape::Sphere { radius: 0.015 },
            Shape::Cylinder {
                radius: 0.02,
                length: 0.1,
            },
            Shape::Capsule {
                radius: 0.01,
                length: 0.08,
            },
            tetra,
        ];
        let shapes: Vec<ShapeDesc> = kinds
            .into_iter()
            .enumerate()
            .map(|(k, shape)| {
                let k = k as f64;
                ShapeDesc {
                    shape,
                    xyz: Vector3::new(0.1 + 0.05 * k, -0.03 * k, 0.02),
                    rot: Rotation3::from_euler_angles(0.3 + k, -0.7, 1.1 * k),
                    link: "l".into(),
                }
            })
            .collect();
        let rho = 2700.0;
        let check = |set: &[ShapeDesc], what: &str| {
            let want = parry_mass(set, rho);
            let got = mass_properties(set, rho).unwrap();
            let rel = |d: f64, scale: f64| d / scale;
            assert!(
                rel((got.mass - want.mass).abs(), want.mass) < 1e-12,
                "{what}: mass {} vs parry {}",
                got.mass,
                want.mass
            );
            assert!(
                rel((got.com - want.com).norm(), want.com.norm()) < 1e-12,
                "{what}: COM {} vs parry {}",
                got.com,
                want.com
            );
            assert!(
                rel((got.inertia - want.inertia).norm(), want.inertia.norm()) < 1e-12,
                "{what}: inertia {} vs parry {}",
                got.inertia,
                want.inertia
            );
        };
        for s in &shapes {
            check(
                std::slice::from_ref(s),
                &format!("{:?}", s.shape)
                    .chars()
                    .take(12)
                    .collect::<String>(),
            );
        }
        check(&shapes, "all five");
    }
}
