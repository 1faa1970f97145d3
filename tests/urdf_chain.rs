//! The N-stage URDF loader and the arm generator: the shipped SRV02 file loads exactly as the
//! single-stage loader read it, the generated files match their sources (the SRV02 numbers,
//! Quanser's config_2dslf.m) and regenerate byte for byte, the vertical chain hangs at a stable
//! equilibrium, fixed-joint merging is the parallel-axis theorem, and `flexarm arm` works from
//! the command line. Every expected value is computed here from the source numbers, not taken
//! from the code under test.

use std::path::PathBuf;
use std::process::Command;

use flexarm::model::generate::{render, ArmInput, ArmSpec, Plane, Preset};
use flexarm::model::{ArmDescription, BodyDesc, Drive, JointDesc, MotorDesc, StageDesc};
use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// The SRV02 description as the single-stage loader built it from the shipped file: origins
/// and COMs as written, inertia tensors rotated by the (zero) `<inertial><origin rpy>` with the
/// same R I Rᵀ product, the motor constants and gear ratio as written, voltage drive, no tip.
fn srv02_as_before() -> ArmDescription {
    let r = Rotation3::from_euler_angles(0.0, 0.0, 0.0);
    let body = |name: &str, m: f64, com: [f64; 3], i: [f64; 3]| BodyDesc {
        name: name.into(),
        mass: m,
        com: Vector3::from(com),
        inertia: r.matrix() * Matrix3::from_diagonal(&Vector3::from(i)) * r.matrix().transpose(),
        collision: Vec::new(),
    };
    let joint = |name: &str, parent: &str, child: &str, z: f64| JointDesc {
        name: name.into(),
        parent: parent.into(),
        child: child.into(),
        origin_xyz: Vector3::new(0.0, 0.0, z),
        origin_rot: Rotation3::from_euler_angles(0.0, 0.0, 0.0),
        axis: Vector3::new(0.0, 0.0, 1.0),
        limits: None,
    };
    ArmDescription {
        source: "urdf/srv02_rotflex.urdf".into(),
        robot_name: "srv02_rotflex".into(),
        base: "base".into(),
        gravity: Vector3::new(0.0, 0.0, -9.81),
        stages: vec![StageDesc {
            motor_joint: joint("motor", "base", "hub", 0.1),
            flex_joint: joint("flex", "hub", "arm", 0.02),
            hub: body("hub", 0.3, [0.0; 3], [0.001, 0.001, 0.0018]),
            link: body(
                "arm",
                0.064,
                [0.149, 0.0, 0.0],
                [0.000001, 0.001879136, 0.001879136],
            ),
            motor: MotorDesc {
                kt: 0.00767,
                km: 0.0077,
                rm: 2.6,
                eta_m: 0.69,
                eta_g: 0.90,
                kg: 70.0,
                rotor_inertia: 0.0,
                drive: Drive::Voltage,
                input_limit: 10.0,
            },
            beq: 0.015,
            coulomb: flexarm::model::CoulombFriction::NONE,
            flex_damping: 0.0,
            stiffness: 1.3,
            rest_angle: 0.0,
        }],
        tip: None,
        warnings: Vec::new(),
    }
}

/// Every SRV02 output stays byte-identical only if the shipped file still loads to exactly the
/// same description (bit-equal f64s, compared field by field, then as a whole). The collision
/// geometry (used only by contact scenarios) is checked apart: one box per body, which agrees
/// with the body's inertial (no warning).
#[test]
fn shipped_srv02_loads_to_the_single_stage_description_bit_for_bit() {
    let want = srv02_as_before();
    let strip = |mut d: ArmDescription| {
        for s in &mut d.stages {
            assert_eq!(s.hub.collision.len(), 1, "{}: one box", s.hub.name);
            assert_eq!(s.link.collision.len(), 1, "{}: one box", s.link.name);
            s.hub.collision.clear();
            s.link.collision.clear();
        }
        assert!(d.warnings.is_empty(), "{:?}", d.warnings);
        d
    };
    let got = strip(ArmDescription::srv02());
    let from_file =
        strip(ArmDescription::from_file(&root().join("urdf/srv02_rotflex.urdf")).unwrap());
    assert_eq!(got.robot_name, want.robot_name);
    assert_eq!(got.base, want.base);
    assert_eq!(got.gravity, want.gravity);
    assert_eq!(got.tip, want.tip);
    assert_eq!(got.stages.len(), 1);
    let (g, w) = (&got.stages[0], &want.stages[0]);
    assert_eq!(g.motor_joint, w.motor_joint);
    assert_eq!(g.flex_joint, w.flex_joint);
    assert_eq!(g.hub, w.hub);
    assert_eq!(g.link, w.link);
    assert_eq!(g.motor, w.motor);
    assert_eq!(
        (g.beq, g.flex_damping, g.stiffness, g.rest_angle),
        (w.beq, w.flex_damping, w.stiffness, w.rest_angle)
    );
    assert_eq!(got, want);
    assert_eq!(from_file.stages, want.stages);
}

/// The srv02 preset's generated URDF gives the shipped file's 4-state coefficients: a1, b1,
/// F1, F2 to 1e-12 relative (the same decimal inputs; only the file layout differs).
#[test]
fn srv02_preset_gives_the_shipped_coefficients() {
    let text = render(&ArmInput::Preset(Preset::Srv02), false).unwrap();
    let gen = ArmDescription::from_urdf_str(&text, "srv02 preset").unwrap();
    let (a, b) = (
        gen.lumped().unwrap().coefficients(),
        ArmDescription::srv02().lumped().unwrap().coefficients(),
    );
    for (name, x, y) in [
        ("a1", a.a1, b.a1),
        ("b1", a.b1, b.b1),
        ("F1", a.f1, b.f1),
        ("F2", a.f2, b.f2),
    ] {
        assert!(rel(x, y) < 1e-12, "{name}: generated {x}, shipped {y}");
    }
    assert_eq!(
        gen.tip,
        Some(Vector3::new(0.298, 0.0, 0.0)),
        "tip at the arm's end"
    );
}

/// The generated files in `urdf/` are what the generator writes today (so they cannot rot),
/// and the example spec is the preset's printed spec.
#[test]
fn shipped_generated_files_regenerate_byte_for_byte() {
    let cases = [
        (Preset::Quanser2dsfl, "urdf/quanser_2dsfl.urdf", false),
        (
            Preset::Chain {
                stages: 4,
                plane: Plane::Vertical,
            },
            "urdf/chain4_vertical.urdf",
            false,
        ),
        (Preset::Quanser2dsfl, "urdf/quanser_2dsfl.toml", true),
    ];
    for (preset, file, spec) in cases {
        let shipped = std::fs::read_to_string(root().join(file)).unwrap();
        let now = render(&ArmInput::Preset(preset), spec).unwrap();
        assert!(
            shipped == now,
            "{file} differs from what `flexarm arm {}{}` writes now: regenerate it",
            preset.command_line(),
            if spec { " --print-spec" } else { "" }
        );
    }
}

/// Every preset's printed spec parses back to the same spec and the same URDF body (only the
/// header's "generated from" line names the origin).
#[test]
fn printed_specs_round_trip() {
    for preset in [
        Preset::Srv02,
        Preset::Quanser2dsfl,
        Preset::Chain {
            stages: 3,
            plane: Plane::Horizontal,
        },
    ] {
        let spec = preset.spec().unwrap();
        let back = ArmSpec::from_toml(&spec.to_toml(), "printed").unwrap();
        assert_eq!(back, spec, "{}", preset.command_line());
        let body = |s: String| {
            s.lines()
                .skip_while(|l| !l.starts_with("<robot"))
                .collect::<Vec<_>>()
                .join("\n")
        };
        assert_eq!(
            body(back.to_urdf("a", "printed").unwrap()),
            body(spec.to_urdf("b", "preset").unwrap())
        );
    }
}

/// Quanser's 2DSFL numbers (config_2dslf.m), recomputed here from the file's raw values:
/// J11 = Kg1²·Jm1 + J1fix, J21 = Kg2²·Jm2 + J2fix (the file's comments say 0.0109 and 0.0090,
/// its formulas give these), J22 = M22 (a22² + b22²)/12 + M22 L22², J12 = J12_cad − M12·0.079²
/// about axis 1 for link 1 + hub 2 + link 2 straight out, Ktg = 0.75 Kt Kg, Ks = Me w t³/(4L)
/// within the rounding of the file's comments (40.0, 6.9), B11/B21 on the motor joints and
/// B12/B22 on the flex joints. Tolerance 1e-12 relative: a handful of round-offs.
#[test]
fn quanser_2dsfl_reproduces_quanser_config() {
    let d = ArmDescription::from_file(&root().join("urdf/quanser_2dsfl.urdf")).unwrap();
    assert_eq!(d.n_stages(), 2);
    let (s1, s2) = (&d.stages[0], &d.stages[1]);
    let j11 = 100.0_f64.powi(2) * 6.28e-6 + 0.00073616;
    let j21 = 50.0_f64.powi(2) * 1.03e-6 + 0.00044455;
    let j22 = 0.157 * (44.5e-3_f64.powi(2) + 22.4e-3_f64.powi(2)) / 12.0 + 0.157 * 0.202 * 0.202;
    let j12 = 0.18028257 - 1.578 * 0.079 * 0.079;
    assert!(rel(s1.lumped().jeq, j11) < 1e-12, "J11 {}", s1.lumped().jeq);
    assert!(rel(s2.lumped().jeq, j21) < 1e-12, "J21 {}", s2.lumped().jeq);
    assert!(
        rel(s2.lumped().jarm, j22) < 1e-12,
        "J22 {}",
        s2.lumped().jarm
    );
    // Inertia of link 1, hub 2 and link 2 about axis 1 at q = 0, from their world poses.
    let poses = world_bodies(&d, &[0.0; 4]);
    let axis1 = Vector3::z();
    let about_axis1: f64 = poses[1..]
        .iter()
        .map(|(b, iso)| {
            let r = iso.rotation.to_rotation_matrix();
            let i_world = r.matrix() * b.inertia * r.matrix().transpose();
            let c = iso * Point3::from(b.com);
            let radial = c.coords - axis1 * c.coords.dot(&axis1);
            axis1.dot(&(i_world * axis1)) + b.mass * radial.norm_squared()
        })
        .sum();
    assert!(rel(about_axis1, j12) < 1e-12, "J12 {about_axis1} vs {j12}");
    for (s, kt, kg, limit) in [(s1, 0.119, 100.0, 0.94), (s2, 0.0232, 50.0, 1.2)] {
        assert_eq!(s.motor.drive, Drive::Current);
        assert_eq!(s.motor.input_limit, limit);
        let ktg = 0.75 * kt * kg;
        for w in [0.0, 37.0] {
            assert!(
                rel(s.motor.torque(1.0, w), ktg) < 1e-15,
                "Ktg = 0.75 Kt Kg, no back-EMF"
            );
        }
        assert_eq!(s.motor.back_emf_damping(), 0.0);
    }
    assert_eq!(s1.stiffness.round(), 40.0, "Ks1 {}", s1.stiffness);
    assert_eq!(
        (s2.stiffness * 10.0).round() / 10.0,
        6.9,
        "Ks2 {}",
        s2.stiffness
    );
    assert_eq!((s1.beq, s1.flex_damping), (4.0, 0.0));
    assert_eq!((s2.beq, s2.flex_damping), (1.5, 0.085608));
    assert_eq!(d.tip, Some(Vector3::new(0.202, 0.0, 0.0)));
}

/// Each body with its frame's pose in the world at joint angles q = [θ1, α1, θ2, α2, …]
/// (URDF kinematics written out here: child = parent ∘ origin ∘ rotation about the axis).
fn world_bodies(d: &ArmDescription, q: &[f64]) -> Vec<(BodyDesc, Isometry3<f64>)> {
    let mut iso = Isometry3::identity();
    let mut out = Vec::new();
    for (k, s) in d.stages.iter().enumerate() {
        for (j, body, angle) in [
            (&s.motor_joint, &s.hub, q[2 * k]),
            (&s.flex_joint, &s.link, q[2 * k + 1]),
        ] {
            let origin = Isometry3::from_parts(
                Translation3::from(j.origin_xyz),
                UnitQuaternion::from_rotation_matrix(&j.origin_rot),
            );
            let turn = Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_scaled_axis(j.axis * angle),
            );
            iso = iso * origin * turn;
            out.push((body.clone(), iso));
        }
    }
    out
}

/// Potential energy of gravity, J: V = −Σ m g·c over all bodies.
fn potential(d: &ArmDescription, q: &[f64]) -> f64 {
    world_bodies(d, q)
        .iter()
        .map(|(b, iso)| -b.mass * d.gravity.dot(&(iso * Point3::from(b.com)).coords))
        .sum()
}

/// Deterministic pseudo-random directions in [−1, 1]ⁿ (no RNG crate in the tests).
fn directions(n: usize, count: usize) -> Vec<Vec<f64>> {
    let mut x: u64 = 0x2545_f491_4f6c_dd1d;
    (0..count)
        .map(|_| {
            (0..n)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    (x % 2001) as f64 / 1000.0 - 1.0
                })
                .collect()
        })
        .collect()
}

/// The shipped vertical chain hangs at a stable equilibrium at q = 0: axes horizontal (⟂ g),
/// every link's COM straight below its joint, the gradient of V zero (central differences,
/// |dV/dq| < 1e-12 J/rad: V(h) and V(−h) differ only by round-off) and V(q) > V(0) for every
/// small single-joint and random displacement (a positive definite Hessian).
#[test]
fn vertical_chain_hangs_at_a_stable_equilibrium() {
    let shipped = ArmDescription::from_file(&root().join("urdf/chain4_vertical.urdf")).unwrap();
    assert_eq!(shipped.n_stages(), 4);
    let fresh = render(
        &ArmInput::Preset(Preset::Chain {
            stages: 3,
            plane: Plane::Vertical,
        }),
        false,
    )
    .unwrap();
    let fresh = ArmDescription::from_urdf_str(&fresh, "chain3_vertical").unwrap();
    for d in [shipped, fresh] {
        hangs_at_a_stable_equilibrium(&d);
    }
}

fn hangs_at_a_stable_equilibrium(d: &ArmDescription) {
    let n = 2 * d.n_stages();
    for (b, iso) in world_bodies(d, &vec![0.0; n]) {
        let c = iso * Point3::from(b.com);
        let joint = iso * Point3::origin();
        assert!(
            c.z <= joint.z && (c.x - joint.x).abs() < 1e-15,
            "{} hangs below its joint",
            b.name
        );
    }
    for s in &d.stages {
        assert!(
            s.motor_joint.axis.dot(&d.gravity).abs() < 1e-15,
            "axes ⟂ gravity"
        );
    }
    let v0 = potential(d, &vec![0.0; n]);
    let h = 1e-4;
    for i in 0..n {
        let mut q = vec![0.0; n];
        q[i] = h;
        let vp = potential(d, &q);
        q[i] = -h;
        let vm = potential(d, &q);
        assert!(((vp - vm) / (2.0 * h)).abs() < 1e-12, "dV/dq{i} at 0");
        for amp in [0.05, -0.05] {
            q[i] = amp;
            assert!(
                potential(d, &q) > v0,
                "V rises when joint {i} moves {amp} rad"
            );
        }
    }
    for dir in directions(n, 20) {
        let q: Vec<f64> = dir.iter().map(|x| 0.05 * x).collect();
        assert!(potential(d, &q) > v0, "V rises along {q:?}");
    }
}

/// In the horizontal chain gravity is along every axis, so V is the same for every q
/// (tolerance 1e-12 J: round-off of O(1) sums).
#[test]
fn horizontal_chain_has_no_gravity_torque() {
    let text = render(
        &ArmInput::Preset(Preset::Chain {
            stages: 3,
            plane: Plane::Horizontal,
        }),
        false,
    )
    .unwrap();
    let d = ArmDescription::from_urdf_str(&text, "chain3").unwrap();
    let v0 = potential(&d, &[0.0; 6]);
    for dir in directions(6, 10) {
        let q: Vec<f64> = dir.iter().map(|x| 3.0 * x).collect();
        assert!((potential(&d, &q) - v0).abs() < 1e-12);
    }
    assert!(d
        .stages
        .iter()
        .all(|s| s.motor_joint.axis.cross(&d.gravity).norm() < 1e-15));
}

/// A two-stage arm with every new element: stators on fixed joints (one rotated), a rotated
/// payload, a tip two fixed joints away, gravity along −y, a current drive without Km/Rm and a
/// rotor inertia.
const FEATURES: &str = r#"<?xml version="1.0"?>
<robot name="features" xmlns:flexarm="urn:flexarm:urdf:1">
  <link name="base"/>
  <link name="stator1"><inertial><mass value="5"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="stator1_mount" type="fixed"><parent link="base"/><child link="stator1"/><origin xyz="0 0 0.05"/></joint>
  <link name="hub1"><inertial><mass value="0.2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial></link>
  <link name="arm1">
    <inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0003"/></inertial>
  </link>
  <link name="payload1">
    <inertial><origin xyz="0.01 0 0"/><mass value="2"/><inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0005" iyz="0" izz="0.0006"/></inertial>
  </link>
  <joint name="payload1_mount" type="fixed"><parent link="arm1"/><child link="payload1"/><origin xyz="0.3 0 0" rpy="0 0 1.5707963267948966"/></joint>
  <joint name="m1" type="continuous"><parent link="stator1"/><child link="hub1"/><origin xyz="0 0 0.05"/><axis xyz="0 0 1"/><dynamics damping="0.5"/></joint>
  <joint name="f1" type="revolute"><parent link="hub1"/><child link="arm1"/><origin xyz="0 0 0.01"/><axis xyz="0 0 2"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="stator2"/>
  <joint name="stator2_mount" type="fixed"><parent link="arm1"/><child link="stator2"/><origin xyz="0.4 0 0" rpy="0 0 1.5707963267948966"/></joint>
  <link name="hub2"><inertial><mass value="0.1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="arm2"><inertial><origin xyz="0.05 0 0"/><mass value="0.2"/><inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="m2" type="continuous"><parent link="stator2"/><child link="hub2"/><origin xyz="0.02 0 0" rpy="0 0 -1.5707963267948966"/><axis xyz="0 0 1"/></joint>
  <joint name="f2" type="continuous"><parent link="hub2"/><child link="arm2"/><axis xyz="0 0 1"/></joint>
  <link name="effector"/>
  <joint name="effector_mount" type="fixed"><parent link="arm2"/><child link="effector"/><origin xyz="0.1 0 0" rpy="0 0 1.5707963267948966"/></joint>
  <link name="tool"/>
  <joint name="tool_mount" type="fixed"><parent link="effector"/><child link="tool"/><origin xyz="0.03 0 0"/></joint>
  <transmission name="t1"><joint name="m1"/><actuator name="a1"><mechanicalReduction>100</mechanicalReduction></actuator></transmission>
  <transmission name="t2"><joint name="m2"/><actuator name="a2"><mechanicalReduction>50</mechanicalReduction></actuator></transmission>
  <flexarm:motor joint="m1" drive="current" torque_constant="0.1" motor_efficiency="1" gearbox_efficiency="0.8" rotor_inertia="1e-6" current_limit="2"/>
  <flexarm:spring joint="f1" stiffness="10" rest_angle="0.1"/>
  <flexarm:motor joint="m2" torque_constant="0.01" back_emf_constant="0.01" armature_resistance="2" motor_efficiency="0.9" gearbox_efficiency="0.9"/>
  <flexarm:spring joint="f2" stiffness="2"/>
  <flexarm:tip link="tool"/>
  <flexarm:gravity xyz="0 -9.81 0"/>
</robot>
"#;

/// Fixed-joint merging and frame composition against hand-computed values:
/// - arm1 + payload1 (at (0.3, 0, 0) turned 90° about z, its COM 0.01 m along its own x, so at
///   (0.3, 0.01, 0) in arm1): m = 3 kg, c = ((0.1 + 0.6)/3, 0.02/3, 0), and about the flex axis
///   (z through the origin) Σ (Izz + m (x² + y²)) = 0.0003 + 0.01 + 0.0006 + 2 (0.09 + 0.0001);
///   the payload's x and y moments swap under the 90° turn, so the merged I_xx about the COM is
///   0.0001 + 0.0005 + Σ m (y − cy)²;
/// - m1 hangs from the base through stator1: origin 0.05 + 0.05 along z in the base frame;
/// - m2: stator2 at (0.4, 0, 0) turned 90°, m2 at (0.02, 0, 0) turned back: (0.4, 0.02, 0) in
///   arm1 with no net rotation;
/// - tip: effector at (0.1, 0, 0) turned 90°, tool 0.03 along the effector's x: (0.1, 0.03, 0);
/// - revolute f1 with axis (0, 0, 2) normalized and its limits; gravity (0, −9.81, 0);
/// - current drive: τ = ηm ηg Kt Kg I for any speed, Km = Rm = 0 (not given); armature
///   Kg² Jm = 0.01 added to Jeq; voltage drive m2 defaults to ±10 V.
///
/// Tolerances: 1e-15 for single products/sums of O(1) numbers, 1e-13 relative after the
/// tensor rotations.
#[test]
fn fixed_joints_merge_by_the_parallel_axis_theorem_and_frames_compose() {
    let d = ArmDescription::from_urdf_str(FEATURES, "features").unwrap();
    assert_eq!(d.n_stages(), 2);
    assert_eq!(d.base, "base");
    assert_eq!(d.gravity, Vector3::new(0.0, -9.81, 0.0));
    let (s1, s2) = (&d.stages[0], &d.stages[1]);

    let arm = &s1.link;
    assert_eq!(arm.name, "arm1");
    assert!((arm.mass - 3.0).abs() < 1e-15);
    let c = Vector3::new(0.7 / 3.0, 0.02 / 3.0, 0.0);
    assert!((arm.com - c).norm() < 1e-15, "COM {:?}", arm.com);
    let about_pivot = 0.0003 + 1.0 * 0.01 + 0.0006 + 2.0 * (0.09 + 0.0001);
    assert!(
        rel(s1.lumped().jarm, about_pivot) < 1e-13,
        "Jarm {}",
        s1.lumped().jarm
    );
    let ixx = 0.0001 + 0.0005 + 1.0 * c.y.powi(2) + 2.0 * (0.01 - c.y).powi(2);
    assert!(
        rel(arm.inertia[(0, 0)], ixx) < 1e-13,
        "Ixx {}",
        arm.inertia[(0, 0)]
    );
    let ixy = -(1.0 * (0.1 - c.x) * (0.0 - c.y) + 2.0 * (0.3 - c.x) * (0.01 - c.y));
    assert!((arm.inertia[(0, 1)] - ixy).abs() < 1e-15 && arm.inertia == arm.inertia.transpose());

    assert_eq!(s1.motor_joint.parent, "base");
    assert!((s1.motor_joint.origin_xyz - Vector3::new(0.0, 0.0, 0.1)).norm() < 1e-15);
    assert_eq!(s2.motor_joint.parent, "arm1");
    assert!((s2.motor_joint.origin_xyz - Vector3::new(0.4, 0.02, 0.0)).norm() < 1e-15);
    assert!((s2.motor_joint.origin_rot.matrix() - Matrix3::identity()).norm() < 1e-15);
    let tip = d.tip.unwrap();
    assert!(
        (tip - Vector3::new(0.1, 0.03, 0.0)).norm() < 1e-15,
        "tip {tip:?}"
    );

    assert_eq!(s1.flex_joint.axis, Vector3::z());
    assert_eq!(s1.flex_joint.limits, Some((-1.0, 1.0)));
    assert_eq!((s1.stiffness, s1.rest_angle, s1.beq), (10.0, 0.1, 0.5));
    let m = &s1.motor;
    assert_eq!(
        (m.drive, m.km, m.rm, m.input_limit),
        (Drive::Current, 0.0, 0.0, 2.0)
    );
    assert!(rel(m.torque(1.5, 99.0), 1.0 * 0.8 * 0.1 * 100.0 * 1.5) < 1e-15);
    assert!(rel(s1.lumped().jeq, 0.002 + 100.0 * 100.0 * 1e-6) < 1e-15);
    assert_eq!(
        (s2.motor.drive, s2.motor.input_limit),
        (Drive::Voltage, 10.0)
    );
}

/// A spec's payload and the next stage's stator are fixed children of the link and merge into
/// it: link 1 (0.1 kg at 0.15 m, 0.001 kg m²) + payload (0.2 kg at 0.25 m, 1e-5) + stator 2
/// (0.5 kg at 0.3 m, 2e-4) is 0.8 kg with its COM at (0.015 + 0.05 + 0.15)/0.8 m and, about the
/// flex axis, Σ (I + m x²) = 0.06096 kg m²; motor 2 hangs from the stator at the link's end.
/// Tolerance 1e-13 relative (a few round-offs).
#[test]
fn payload_and_stator_of_a_spec_merge_into_the_link() {
    let motor = "[stage.motor]\ntorque_constant = 0.01\nback_emf_constant = 0.01\narmature_resistance = 2.0\nmotor_efficiency = 0.9\ngearbox_efficiency = 0.9\ngear_ratio = 10.0\n";
    let stage = |extra: &str| {
        format!("[[stage]]\nlength = 0.3\nhub_mass = 0.1\nhub_inertia = 1e-4\nlink_mass = 0.1\nlink_com = 0.15\nlink_inertia = 0.001\nstiffness = 2.0\n{motor}{extra}")
    };
    let text = format!(
        "name = \"parts\"\n{}{}",
        stage("[stage.payload]\nmass = 0.2\nposition = 0.25\ninertia = 1e-5\n"),
        stage("[stage.stator]\nmass = 0.5\ninertia = 2e-4\n")
    );
    let spec = ArmSpec::from_toml(&text, "parts.toml").unwrap();
    let d = ArmDescription::from_urdf_str(&spec.to_urdf("a test", "parts.toml").unwrap(), "parts")
        .unwrap();
    let link1 = &d.stages[0].link;
    assert!(rel(link1.mass, 0.8) < 1e-13);
    assert!(rel(link1.com.x, (0.015 + 0.05 + 0.15) / 0.8) < 1e-13);
    let about_axis = 0.001 + 0.1 * 0.15 * 0.15 + 1e-5 + 0.2 * 0.25 * 0.25 + 2e-4 + 0.5 * 0.3 * 0.3;
    assert!(
        rel(d.stages[0].lumped().jarm, about_axis) < 1e-13,
        "{}",
        d.stages[0].lumped().jarm
    );
    let m2 = &d.stages[1].motor_joint;
    assert_eq!(m2.parent, "link1");
    assert!((m2.origin_xyz - Vector3::new(0.3, 0.0, 0.0)).norm() < 1e-15);
    assert_eq!(
        d.stages[1].link.mass, 0.1,
        "the last link carries nothing but itself"
    );
}

fn flexarm(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .output()
        .unwrap()
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexarm-urdf-chain-{}-{tag}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `flexarm arm` writes a loadable N-stage URDF (8-stage vertical chain), its spec round-trips
/// through `--print-spec` and a spec file, and bad input exits 2 naming the file, the field and
/// the fix.
#[test]
fn flexarm_arm_command_line() {
    let dir = scratch("cli");
    let urdf = dir.join("chain8.urdf");
    let out = flexarm(&[
        "arm",
        "--preset",
        "chain",
        "--stages",
        "8",
        "--plane",
        "vertical",
        "--out",
        urdf.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let d = ArmDescription::from_file(&urdf).unwrap();
    assert_eq!(d.n_stages(), 8);
    assert_eq!(d.robot_name, "chain8_vertical");

    let spec = dir.join("mine.toml");
    let out = flexarm(&[
        "arm",
        "--preset",
        "quanser_2dsfl",
        "--print-spec",
        "--out",
        spec.to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let from_spec = flexarm(&["arm", spec.to_str().unwrap()]);
    assert!(from_spec.status.success());
    let shipped = std::fs::read_to_string(root().join("urdf/quanser_2dsfl.urdf")).unwrap();
    let body = |s: &str| {
        s.lines()
            .skip_while(|l| !l.starts_with("<robot"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(
        body(&String::from_utf8_lossy(&from_spec.stdout)),
        body(&shipped)
    );

    let text = std::fs::read_to_string(&spec).unwrap();
    let bad_cases = [
        (
            text.replacen("link_mass = 1.121", "link_mas = 1.121", 1),
            vec![
                "mine_bad.toml",
                "stage[1].link_mas (line",
                "unknown field `link_mas`",
                "expected one of",
            ],
        ),
        (
            text.replacen("hub_mass = 0.3", "hub_mass = -0.3", 1),
            vec!["stage[2].hub_mass", "-0.3 kg: must be > 0"],
        ),
        (
            text.replacen("current_limit = 1.2", "", 1),
            vec!["stage[2].motor.current_limit", "a current drive needs"],
        ),
        (
            text.replacen("plane = \"horizontal\"", "plane = \"diagonal\"", 1),
            vec!["plane (line", "unknown variant `diagonal`"],
        ),
    ];
    for (bad, must) in bad_cases {
        let f = dir.join("mine_bad.toml");
        std::fs::write(&f, bad).unwrap();
        let out = flexarm(&[
            "arm",
            f.to_str().unwrap(),
            "--out",
            dir.join("x.urdf").to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        for m in must {
            assert!(err.contains(m), "{m:?} not in: {err}");
        }
    }
    assert!(!dir.join("x.urdf").exists(), "nothing written on bad input");
    let out = flexarm(&["arm", "--preset", "srv02", "--stages", "3"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("only to --preset chain"));
    let out = flexarm(&["arm", "--preset", "chain", "--stages", "0"]);
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

/// An independent URDF parser (urdfdom's `check_urdf`, Debian package liburdfdom-tools)
/// accepts every shipped URDF and sees its kinematic tree; skipped with a note when the
/// command is not installed.
#[test]
fn check_urdf_accepts_every_shipped_urdf() {
    if Command::new("check_urdf").arg("--help").output().is_err() {
        eprintln!("note: check_urdf not found (apt-get install liburdfdom-tools); skipping the independent URDF check");
        return;
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(root().join("urdf"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "urdf"))
        .collect();
    files.sort();
    assert!(files.len() >= 3);
    for f in files {
        let out = Command::new("check_urdf").arg(&f).output().unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success() && text.contains("Successfully Parsed XML"),
            "{}: {text}{}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let d = ArmDescription::from_file(&f).unwrap();
        assert!(
            text.contains(&format!("root Link: {}", d.base)),
            "{}",
            f.display()
        );
    }
}
