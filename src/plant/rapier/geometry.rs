//! The arm's collision geometry as parry3d shapes (parry3d-f64 0.31, the collision library
//! under rapier3d-f64): the shapes the rapier plant gives its colliders, and their mass
//! properties, which the URDF loader compares with each link's `<inertial>`. parry's glam types
//! stay in the rapier plant's module; the API speaks nalgebra and the crate's types.
//!
//! Conventions (URDF): a box is centred on its frame; a cylinder's and a capsule's axis is the
//! frame's z; parry puts them on y, so they are turned by +90° about x here.

use nalgebra::{Matrix3, Vector3};
use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::parry::mass_properties::MassProperties;
use rapier3d_f64::parry::shape::SharedShape;

use super::convert::{rot, v3};
use crate::model::arm::{Shape, ShapeDesc};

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

/// Mass properties of a set of shapes at uniform `density` (kg/m³), body frame: mass (kg),
/// centre of mass (m) and the inertia tensor about it (kg m²), from parry's per-shape formulas
/// (box: m(b² + c²)/12 …; cylinder, capsule, ball: the textbook solids; mesh: signed
/// tetrahedra from its centroid) combined by the parallel-axis theorem. `None` if a shape has
/// no parry form.
pub fn mass_properties(
    shapes: &[ShapeDesc],
    density: f64,
) -> Option<(f64, Vector3<f64>, Matrix3<f64>)> {
    let mut total = MassProperties::default();
    for s in shapes {
        let mp = match &s.shape {
            // parry's trimesh mass properties treat it as a closed solid only through
            // `from_trimesh` (a TriMesh shape reports zero mass).
            Shape::Mesh {
                vertices,
                triangles,
                ..
            } => MassProperties::from_trimesh(
                density,
                &vertices.iter().map(v3).collect::<Vec<_>>(),
                triangles,
            ),
            _ => parry_shape(s)?.1.mass_properties(density),
        };
        total += mp.transform_by(&parry_pose(s));
    }
    let m = total.mass();
    if !(m > 0.0) {
        return None;
    }
    let c = total.local_com;
    let i = total.reconstruct_inertia_matrix();
    let col = |k: usize| Vector3::new(i.col(k).x, i.col(k).y, i.col(k).z);
    Some((
        m,
        Vector3::new(c.x, c.y, c.z),
        Matrix3::from_columns(&[col(0), col(1), col(2)]),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn at(shape: Shape, xyz: [f64; 3]) -> ShapeDesc {
        ShapeDesc {
            shape,
            xyz: Vector3::from(xyz),
            rot: Rotation3::identity(),
            link: "l".into(),
        }
    }

    /// A box a × b × c at density ρ: m = ρabc, Ixx = m(b² + c²)/12 (cyclic), COM at its
    /// centre. Tolerance 1e-12 relative: closed forms, a few roundings apart.
    #[test]
    fn box_mass_properties_are_the_box_formula() {
        let (a, b, c, rho) = (0.3, 0.02, 0.01, 2700.0);
        let s = at(
            Shape::Box {
                size: Vector3::new(a, b, c),
            },
            [0.15, 0.0, 0.0],
        );
        let (m, com, i) = mass_properties(&[s], rho).unwrap();
        let want_m = rho * a * b * c;
        assert!((m - want_m).abs() < 1e-12 * want_m);
        assert!((com - Vector3::new(0.15, 0.0, 0.0)).norm() < 1e-15);
        let want = [b * b + c * c, a * a + c * c, a * a + b * b].map(|v| want_m * v / 12.0);
        for k in 0..3 {
            assert!((i[(k, k)] - want[k]).abs() < 1e-12 * want[k], "{k}: {i}");
        }
        assert!(i[(0, 1)].abs() < 1e-18 && i[(0, 2)].abs() < 1e-18);
    }

    /// A URDF cylinder's axis is z: Izz = m r²/2, Ixx = Iyy = m(3r² + L²)/12.
    #[test]
    fn cylinder_axis_is_urdf_z() {
        let (r, l, rho) = (0.02, 0.1, 1000.0);
        let s = at(
            Shape::Cylinder {
                radius: r,
                length: l,
            },
            [0.0; 3],
        );
        let (m, _, i) = mass_properties(&[s], rho).unwrap();
        let want_m = rho * std::f64::consts::PI * r * r * l;
        assert!((m - want_m).abs() < 1e-12 * want_m);
        assert!((i[(2, 2)] - want_m * r * r / 2.0).abs() < 1e-10 * i[(2, 2)]);
        let ixx = want_m * (3.0 * r * r + l * l) / 12.0;
        assert!((i[(0, 0)] - ixx).abs() < 1e-10 * ixx);
    }

    /// Two shapes combine by the parallel-axis theorem: two unit spheres' worth of mass at
    /// ±d on x have Iyy = 2(2/5 m r² + m d²).
    #[test]
    fn shapes_combine_by_parallel_axis() {
        let (r, d, rho) = (0.01, 0.1, 1000.0);
        let s = |x| at(Shape::Sphere { radius: r }, [x, 0.0, 0.0]);
        let (m, com, i) = mass_properties(&[s(d), s(-d)], rho).unwrap();
        let m1 = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((m - 2.0 * m1).abs() < 1e-12 * m);
        assert!(com.norm() < 1e-15);
        let iyy = 2.0 * (0.4 * m1 * r * r + m1 * d * d);
        assert!((i[(1, 1)] - iyy).abs() < 1e-10 * iyy);
    }
}
