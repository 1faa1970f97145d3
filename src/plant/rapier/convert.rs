//! nalgebra → glam conversions: the one place the crate's types become rapier's (parry's)
//! math types, for the world builder and the collision shapes.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rapier3d_f64::math::{Matrix, Rotation, Vector};

pub(crate) fn v3(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

pub(crate) fn rot(r: &Rotation3<f64>) -> Rotation {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(r);
    Rotation::from_xyzw(q.i, q.j, q.k, q.w).normalize()
}

pub(crate) fn mat(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        v3(&m.column(0).into_owned()),
        v3(&m.column(1).into_owned()),
        v3(&m.column(2).into_owned()),
    )
}
