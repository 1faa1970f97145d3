//! Collision geometry as the URDF describes it (`<collision>`: box, cylinder, capsule, sphere,
//! closed triangle mesh) and its mass properties at a uniform density, which the URDF loader
//! compares with each link's `<inertial>` (`urdf/README.md`, "Geometry"). nalgebra only: the
//! physics engine's own shapes are built from these in the rapier plant's geometry module.
//!
//! Conventions (URDF): a box is centred on its frame; a cylinder's and a capsule's axis is the
//! frame's z; a mesh's vertices are in its frame. Units SI: m, kg/m³, kg, kg m².

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::arm::BodyDesc;

/// A collision shape placed in a body's frame: x_body = xyz + rot · x_shape.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeDesc {
    pub shape: Shape,
    /// m, body frame.
    pub xyz: Vector3<f64>,
    pub rot: Rotation3<f64>,
    /// The URDF link the shape was declared on (for messages).
    pub link: String,
}

/// URDF geometry, SI units, in the shape's own frame (URDF conventions: a box is centred on
/// its frame, a cylinder's and a capsule's axis is z, a mesh's vertices are in its frame).
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Full edge lengths along x, y, z, m.
    Box {
        size: Vector3<f64>,
    },
    /// Radius and full length along z, m.
    Cylinder {
        radius: f64,
        length: f64,
    },
    /// Radius and the length of the cylindrical part along z, m.
    Capsule {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A closed triangle mesh (vertices in m, scale applied) read from `file`.
    Mesh {
        file: String,
        vertices: Vec<Vector3<f64>>,
        triangles: Vec<[u32; 3]>,
    },
}

impl Shape {
    /// The shape's volume, m³ (a mesh's: the divergence theorem over its triangles, which
    /// must be closed and outward-oriented).
    pub fn volume(&self) -> f64 {
        use std::f64::consts::PI;
        match self {
            Shape::Box { size } => size.x * size.y * size.z,
            Shape::Cylinder { radius, length } => PI * radius * radius * length,
            Shape::Capsule { radius, length } => {
                PI * radius * radius * length + 4.0 / 3.0 * PI * radius.powi(3)
            }
            Shape::Sphere { radius } => 4.0 / 3.0 * PI * radius.powi(3),
            Shape::Mesh {
                vertices,
                triangles,
                ..
            } => {
                triangles
                    .iter()
                    .map(|t| {
                        let [a, b, c] = t.map(|i| vertices[i as usize]);
                        a.dot(&b.cross(&c))
                    })
                    .sum::<f64>()
                    / 6.0
            }
        }
    }
}

/// Mass, centre of mass and inertia tensor of a rigid solid: `mass` in kg, `com` in m and
/// `inertia` in kg m² about the COM, both in the frame the solid is given in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassProperties {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia: Matrix3<f64>,
}

impl Shape {
    /// The mass properties of the solid at uniform density ρ (kg/m³), in the shape's own frame
    /// (textbook solids, e.g. the tables of Meriam & Kraige, *Engineering Mechanics: Dynamics*,
    /// appendix B; m = ρ V with V from [`Shape::volume`]):
    /// - box a × b × c: COM at the centre, I = m/12 · diag(b² + c², a² + c², a² + b²);
    /// - sphere of radius r: I = 2/5 m r² E;
    /// - cylinder of radius r, length L along z: Izz = m r²/2, Ixx = Iyy = m (3r² + L²)/12;
    /// - capsule (a cylinder of radius r and length L along z, mass m_c = ρπr²L, capped by two
    ///   hemispheres of total mass m_s = 4/3 ρπr³): Izz = m_c r²/2 + 2/5 m_s r²,
    ///   Ixx = Iyy = m_c (3r² + L²)/12 + m_s (2r²/5 + L²/4 + 3Lr/8) (each hemisphere's COM is
    ///   3r/8 from its flat face, which sits L/2 from the centre);
    /// - closed triangle mesh: [`mesh_mass_properties`].
    pub fn mass_properties(&self, density: f64) -> MassProperties {
        let at_origin = |mass: f64, diag: [f64; 3]| MassProperties {
            mass,
            com: Vector3::zeros(),
            inertia: Matrix3::from_diagonal(&Vector3::from(diag)),
        };
        let m = density * self.volume();
        match self {
            Shape::Box { size } => {
                let (a, b, c) = (size.x * size.x, size.y * size.y, size.z * size.z);
                at_origin(m, [b + c, a + c, a + b].map(|v| m * v / 12.0))
            }
            Shape::Sphere { radius } => at_origin(m, [0.4 * m * radius * radius; 3]),
            Shape::Cylinder { radius, length } => {
                let (r2, l2) = (radius * radius, length * length);
                let ixx = m * (3.0 * r2 + l2) / 12.0;
                at_origin(m, [ixx, ixx, m * r2 / 2.0])
            }
            Shape::Capsule { radius, length } => {
                use std::f64::consts::PI;
                let (r, l) = (*radius, *length);
                let mc = density * PI * r * r * l;
                let ms = density * 4.0 / 3.0 * PI * r.powi(3);
                let ixx = mc * (3.0 * r * r + l * l) / 12.0
                    + ms * (0.4 * r * r + l * l / 4.0 + 3.0 * l * r / 8.0);
                let izz = mc * r * r / 2.0 + 0.4 * ms * r * r;
                at_origin(mc + ms, [ixx, ixx, izz])
            }
            Shape::Mesh {
                vertices,
                triangles,
                ..
            } => mesh_mass_properties(vertices, triangles, density),
        }
    }
}

impl ShapeDesc {
    /// The shape's mass properties at density ρ (kg/m³) in the body frame: with the pose
    /// x_body = xyz + R x_shape, c = xyz + R c_shape and I = R I_shape Rᵀ (a rotation of the
    /// tensor; no parallel-axis term, since I stays about the COM).
    pub fn mass_properties(&self, density: f64) -> MassProperties {
        let own = self.shape.mass_properties(density);
        let r = self.rot.matrix();
        MassProperties {
            mass: own.mass,
            com: self.xyz + r * own.com,
            inertia: r * own.inertia * r.transpose(),
        }
    }
}

/// The mass properties of a set of shapes (each placed in the body frame) at uniform density ρ
/// (kg/m³), body frame: each shape's [`ShapeDesc::mass_properties`], combined by the
/// parallel-axis theorem ([`BodyDesc::merge`]: m = Σ mᵢ, c = Σ mᵢ cᵢ / m,
/// I = Σ [Iᵢ + mᵢ (|dᵢ|² E − dᵢ dᵢᵀ)], dᵢ = cᵢ − c). A shape of zero mass (a mesh enclosing no
/// volume) adds nothing; `None` if the total mass is not > 0.
pub fn mass_properties(shapes: &[ShapeDesc], density: f64) -> Option<MassProperties> {
    let parts: Vec<BodyDesc> = shapes
        .iter()
        .map(|s| s.mass_properties(density))
        .filter(|p| p.mass != 0.0)
        .map(|p| BodyDesc::new("", p.mass, p.com, p.inertia))
        .collect();
    let b = BodyDesc::merge("", &parts);
    (b.mass > 0.0).then_some(MassProperties {
        mass: b.mass,
        com: b.com,
        inertia: b.inertia,
    })
}

/// The mass properties of the solid a closed triangle mesh bounds, at density ρ (kg/m³), in
/// the mesh's frame, by signed tetrahedra (F. Tonon, "Explicit exact formulas for the 3-D
/// tetrahedron inertia tensor in terms of its vertex coordinates", J. Math. Stat. 1(1), 2005;
/// the same decomposition as the divergence theorem of [`Shape::volume`]). Each triangle
/// (a, b, c), taken relative to a reference point p, spans with p a tetrahedron of signed
/// volume Vₜ = a·(b × c)/6 (positive for an outward-oriented face seen from inside).
/// 1. Volume and COM, p = the mean of the vertices (keeps the terms small): V = Σ Vₜ,
///    c = p + Σ Vₜ (a + b + c)/4 / V.
/// 2. Second moment about c (p = c): C = Σ Vₜ/20 (a aᵀ + b bᵀ + c cᵀ + s sᵀ), s = a + b + c
///    (∫ x xᵀ dV over a tetrahedron with a vertex at the origin), and I = ρ (tr C · E − C).
///
/// An inside-out mesh (V < 0) is taken as the solid it bounds: m = ρ |V| and I's sign
/// flipped. V = 0 (no enclosed volume) gives zero mass and inertia at p.
pub fn mesh_mass_properties(
    vertices: &[Vector3<f64>],
    triangles: &[[u32; 3]],
    density: f64,
) -> MassProperties {
    let corners = |t: &[u32; 3], p: &Vector3<f64>| t.map(|i| vertices[i as usize] - p);
    let p = vertices.iter().sum::<Vector3<f64>>() / vertices.len().max(1) as f64;
    let (mut volume, mut moment) = (0.0, Vector3::zeros());
    for t in triangles {
        let [a, b, c] = corners(t, &p);
        let v = a.dot(&b.cross(&c)) / 6.0;
        volume += v;
        moment += (a + b + c) * (v / 4.0);
    }
    if volume == 0.0 {
        return MassProperties {
            mass: 0.0,
            com: p,
            inertia: Matrix3::zeros(),
        };
    }
    let com = p + moment / volume;
    let mut second = Matrix3::zeros();
    for t in triangles {
        let [a, b, c] = corners(t, &com);
        let s = a + b + c;
        let v = a.dot(&b.cross(&c)) / 6.0;
        second += (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose())
            * (v / 20.0);
    }
    let sign = volume.signum();
    MassProperties {
        mass: density * volume.abs(),
        com,
        inertia: (Matrix3::identity() * second.trace() - second) * (density * sign),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let MassProperties {
            mass: m,
            com,
            inertia: i,
        } = mass_properties(&[s], rho).unwrap();
        let want_m = rho * a * b * c;
        assert!((m - want_m).abs() < 1e-12 * want_m);
        assert!((com - Vector3::new(0.15, 0.0, 0.0)).norm() < 1e-15);
        let want = [b * b + c * c, a * a + c * c, a * a + b * b].map(|v| want_m * v / 12.0);
        for k in 0..3 {
            assert!((i[(k, k)] - want[k]).abs() < 1e-12 * want[k], "{k}: {i}");
        }
        assert!(i[(0, 1)].abs() < 1e-18 && i[(0, 2)].abs() < 1e-18);
    }

    /// A URDF cylinder's axis is z: Izz = m r²/2, Ixx = Iyy = m(3r² + L²)/12 (tolerance
    /// 1e-10 relative: closed forms, a few roundings apart).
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
        let MassProperties {
            mass: m,
            inertia: i,
            ..
        } = mass_properties(&[s], rho).unwrap();
        let want_m = rho * std::f64::consts::PI * r * r * l;
        assert!((m - want_m).abs() < 1e-12 * want_m);
        assert!((i[(2, 2)] - want_m * r * r / 2.0).abs() < 1e-10 * i[(2, 2)]);
        let ixx = want_m * (3.0 * r * r + l * l) / 12.0;
        assert!((i[(0, 0)] - ixx).abs() < 1e-10 * ixx);
    }

    /// Two shapes combine by the parallel-axis theorem: two spheres of mass m₁ at ±d on x
    /// have Iyy = 2(2/5 m₁ r² + m₁ d²) (tolerance 1e-10 relative: a few roundings).
    #[test]
    fn shapes_combine_by_parallel_axis() {
        let (r, d, rho) = (0.01, 0.1, 1000.0);
        let s = |x| at(Shape::Sphere { radius: r }, [x, 0.0, 0.0]);
        let MassProperties {
            mass: m,
            com,
            inertia: i,
        } = mass_properties(&[s(d), s(-d)], rho).unwrap();
        let m1 = rho * 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        assert!((m - 2.0 * m1).abs() < 1e-12 * m);
        assert!(com.norm() < 1e-15);
        let iyy = 2.0 * (0.4 * m1 * r * r + m1 * d * d);
        assert!((i[(1, 1)] - iyy).abs() < 1e-10 * iyy);
    }

    /// A box as a closed 12-triangle mesh, offset from its frame, has the box's mass
    /// properties: the tetrahedron sums are exact for a polyhedron, so only round-off
    /// (1e-12 relative) separates them; turned inside out, the same solid.
    #[test]
    fn mesh_of_a_box_is_the_box() {
        let (size, off, rho) = (
            Vector3::new(0.3, 0.02, 0.01),
            Vector3::new(1.0, -2.0, 0.5),
            2700.0,
        );
        let vertices: Vec<Vector3<f64>> = (0..8)
            .map(|k| {
                let s = |bit: u32| if k & (1 << bit) != 0 { 0.5 } else { -0.5 };
                off + Vector3::new(s(0) * size.x, s(1) * size.y, s(2) * size.z)
            })
            .collect();
        // Outward-oriented quads (corner bits x = 1, y = 2, z = 4), two triangles each.
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        let want = Shape::Box { size }.mass_properties(rho);
        let inside_out: Vec<[u32; 3]> = triangles.iter().map(|t| [t[0], t[2], t[1]]).collect();
        for tris in [&triangles, &inside_out] {
            let got = mesh_mass_properties(&vertices, tris, rho);
            assert!(
                (got.mass - want.mass).abs() < 1e-12 * want.mass,
                "{}",
                got.mass
            );
            assert!((got.com - off).norm() < 1e-12 * off.norm(), "{}", got.com);
            let scale = want.inertia.norm();
            assert!(
                (got.inertia - want.inertia).norm() < 1e-12 * scale,
                "{}",
                got.inertia
            );
        }
    }

    /// A capsule is its cylinder plus a sphere of its radius moved apart by L: the same mass,
    /// and the transverse moment exceeds cylinder + sphere at the centre by m_s (L²/4 + 3Lr/8)
    /// (tolerance 1e-12 relative: closed forms, a few roundings apart).
    #[test]
    fn capsule_is_cylinder_and_two_hemispheres() {
        let (r, l, rho) = (0.02, 0.1, 1000.0);
        let cap = Shape::Capsule {
            radius: r,
            length: l,
        }
        .mass_properties(rho);
        let cyl = Shape::Cylinder {
            radius: r,
            length: l,
        }
        .mass_properties(rho);
        let ball = Shape::Sphere { radius: r }.mass_properties(rho);
        assert!((cap.mass - cyl.mass - ball.mass).abs() < 1e-12 * cap.mass);
        let izz = cyl.inertia[(2, 2)] + ball.inertia[(2, 2)];
        assert!((cap.inertia[(2, 2)] - izz).abs() < 1e-12 * izz);
        let ixx = cyl.inertia[(0, 0)]
            + ball.inertia[(0, 0)]
            + ball.mass * (l * l / 4.0 + 3.0 * l * r / 8.0);
        assert!((cap.inertia[(0, 0)] - ixx).abs() < 1e-12 * ixx);
    }
}
