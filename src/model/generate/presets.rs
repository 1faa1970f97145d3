//! The built-in arm specs. Every number's source is given next to it; `urdf/README.md` maps
//! each to its URDF element and states every recomputation.

use super::{ArmSpec, MotorSpec, Plane, StageSpec, MAX_STAGES};
use crate::error::{Error, Result};
use crate::model::Drive;

/// A built-in arm spec (`flexarm arm --preset …`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    /// The SRV02 + rotary flexible joint of the paper (N = 1): the numbers of the shipped
    /// `urdf/srv02_rotflex.urdf` (paper Table 1).
    Srv02,
    /// Quanser's 2-DOF serial flexible link (N = 2), from Quanser's `config_2dslf.m`.
    Quanser2dsfl,
    /// `stages` identical SRV02 stages in series in `plane`.
    Chain { stages: usize, plane: Plane },
}

impl Preset {
    /// The `flexarm arm` arguments that select this preset (written into the URDF's header).
    pub fn command_line(&self) -> String {
        match self {
            Preset::Srv02 => "--preset srv02".into(),
            Preset::Quanser2dsfl => "--preset quanser_2dsfl".into(),
            Preset::Chain { stages, plane } => {
                format!("--preset chain --stages {stages} --plane {}", plane.name())
            }
        }
    }

    /// The preset in words, for the URDF's header (an XML comment cannot hold `--`).
    pub fn describe(&self) -> String {
        match self {
            Preset::Srv02 => "preset srv02".into(),
            Preset::Quanser2dsfl => "preset quanser_2dsfl".into(),
            Preset::Chain { .. } => "preset chain".into(),
        }
    }

    /// The arm itself: the preset's URDF, written and loaded (the same description a file
    /// written by `flexarm arm` gives), for tests, benchmarks and studies in code.
    pub fn description(&self) -> Result<crate::model::ArmDescription> {
        let source = format!("preset {}", self.command_line());
        let urdf = self.spec()?.to_urdf(&self.describe(), &source)?;
        crate::model::ArmDescription::from_urdf_str(&urdf, &source)
    }

    /// The spec, checked (a chain needs 1 ≤ stages ≤ [`MAX_STAGES`]).
    pub fn spec(&self) -> Result<ArmSpec> {
        let spec = match *self {
            Preset::Srv02 => srv02(),
            Preset::Quanser2dsfl => quanser_2dsfl(),
            Preset::Chain { stages, plane } => {
                if !(1..=MAX_STAGES).contains(&stages) {
                    return Err(Error::Usage(format!(
                        "--stages {stages}: a chain has 1 to {MAX_STAGES} stages"
                    )));
                }
                chain(stages, plane)
            }
        };
        spec.stages_checked(&format!("preset {}", self.command_line()))?;
        Ok(spec)
    }
}

/// One SRV02 stage, as `urdf/srv02_rotflex.urdf` (paper Table 1): hub Jeq = 0.0018 kg m² about
/// the axis (transverse 0.001) and 0.3 kg; arm 64 g with its COM at 0.149 m (the middle of the
/// 0.298 m arm), izz about the COM 0.001879136 kg m² so that Jarm = 0.0033 kg m² about the pivot;
/// Ks = 1.3 N m/rad; Beq = 0.015 N m s/rad; Kt = 0.00767 N m/A, Km = 0.0077 V s/rad,
/// Rm = 2.6 Ω, ηm = 0.69, ηg = 0.90, Kg = 70, ±10 V; flex joint 0.02 m above the motor joint.
/// The rotor is inside Jeq (rotor_inertia 0), as in the paper.
fn srv02_stage() -> StageSpec {
    StageSpec {
        repeat: 1,
        length: 0.298,
        hub_height: 0.02,
        hub_mass: 0.3,
        hub_inertia: 0.0018,
        hub_inertia_transverse: Some(0.001),
        link_mass: 0.064,
        link_com: Some(0.149),
        link_inertia: 0.001879136,
        link_inertia_along: Some(0.000001),
        link_inertia_normal: Some(0.001879136),
        stiffness: 1.3,
        rest_angle: 0.0,
        flex_damping: 0.0,
        motor_damping: 0.015,
        motor: MotorSpec {
            torque_constant: 0.00767,
            back_emf_constant: Some(0.0077),
            armature_resistance: Some(2.6),
            motor_efficiency: 0.69,
            gearbox_efficiency: 0.90,
            gear_ratio: 70.0,
            rotor_inertia: 0.0,
            drive: Drive::Voltage,
            voltage_limit: Some(10.0),
            current_limit: None,
        },
        payload: None,
        stator: None,
    }
}

fn srv02() -> ArmSpec {
    ArmSpec {
        name: "srv02_rotflex".into(),
        description: "Quanser SRV02 rotary servo with the rotary flexible joint module (paper Table 1),\nthe same numbers as urdf/srv02_rotflex.urdf. Horizontal plane: gravity along the axes.".into(),
        plane: Plane::Horizontal,
        gravity: super::default_gravity(),
        base_height: 0.1,
        tip: true,
        stages: vec![srv02_stage()],
    }
}

/// The SRV02 rotor's inertia as the chain's armature uses it, kg m²: ηg·Jm with Jm = 3.9e-7
/// kg m² (Quanser, *SRV02 User Manual*, rotor moment of inertia) and ηg = 0.9, so that the
/// armature Kg²·(ηg Jm) = 1.7199e-3 kg m² is the gearbox's reflected rotor inertia in Quanser's
/// convention (Jeq = ηg Kg² Jm + the output side's), and the hub body keeps the rest of the
/// paper's Jeq = 0.0018 kg m² (8.01e-5 kg m²).
const CHAIN_ROTOR_INERTIA: f64 = 3.51e-7;
/// The chain's hub body about its axis: Jeq − Kg²·ηg Jm = 0.0018 − 1.7199e-3 kg m².
const CHAIN_HUB_INERTIA: f64 = 8.01e-5;

/// N identical SRV02 stages: each stage alone (the others held) is exactly the paper's SRV02
/// (the same lumped Jeq, Jarm, Ks, Beq and motor), so a controller tuned for the SRV02 applies
/// stage by stage and only the coupling between stages is new. Its Jeq is split into the
/// rotor's armature and the hub body ([`CHAIN_ROTOR_INERTIA`]), which for one stage on a fixed
/// base is the same model and in a chain is the physical one. No stator masses: the SRV02
/// servo itself weighs far more than its motor can lift, so a chain of real SRV02 units could
/// not move in the vertical plane; the chain is a benchmark of the coupling, not a real robot.
fn chain(n: usize, plane: Plane) -> ArmSpec {
    let mut stage = srv02_stage();
    stage.repeat = n;
    // The rotor as an armature on the motor DoF, not inside the hub body: in a chain the hub
    // body turns with the link before it, and a hub carrying the reflected rotor inertia would
    // couple it to the links' motion Kg² too much. Jeq is split without changing it.
    stage.motor.rotor_inertia = CHAIN_ROTOR_INERTIA;
    stage.hub_inertia = CHAIN_HUB_INERTIA;
    let what = match plane {
        Plane::Horizontal => "Horizontal plane: gravity along the axes, no gravity torque.",
        Plane::Vertical => {
            "Vertical plane: axes +y, the chain hangs straight down at q = 0 (gravity restoring)."
        }
    };
    ArmSpec {
        name: format!("chain{n}_{}", plane.name()),
        description: format!(
            "A chain of {n} identical SRV02 stages (paper Table 1 numbers per stage).\n{what}"
        ),
        plane,
        gravity: super::default_gravity(),
        base_height: 0.1,
        tip: true,
        stages: vec![stage],
    }
}

// Quanser 2-DOF serial flexible link (2DSFL): `config_2dslf.m` (software/quanser_original/ of
// the public repository basta/quanser-2-dof-serial-flexible-link), line numbers of that file.
/// Young's modulus of the steel beams, Pa (line 7).
const ME: f64 = 2.068427e11;
/// m per inch (line 9).
const IN: f64 = 0.0254;
/// Stage 1 beam: width 3.0 in, thickness 0.050 in, length L1 = 0.202 m (lines 17, 19, 21).
const X1: f64 = 3.0 * IN;
const T1: f64 = 0.050 * IN;
const L1: f64 = 0.202;
/// Drive-1 viscous damping at its output shaft B11 (line 28) and link-1 damping B12 (line 31).
const B11: f64 = 4.0;
const B12: f64 = 0.0;
/// Stage 2 beam: 1.5 in × 0.035 in, L2 = 0.20185 m (lines 37, 39, 41).
const X2: f64 = 1.5 * IN;
const T2: f64 = 0.035 * IN;
const L2: f64 = 0.20185;
/// B21 (line 48), B22 (line 51), N m s/rad.
const B21: f64 = 1.5;
const B22: f64 = 0.085608;
/// Harmonic drive 1: Kg1 = 100 (line 55); motor 1: Km1 = Kt1 = 0.119 (lines 57, 59); rotor
/// Jm1 = 6.28e-6 kg m² (line 63); motor fixture J1fix = 0.00073616 kg m² (line 67).
const KG1: f64 = 100.0;
const KT1: f64 = 0.119;
const JM1: f64 = 6.28e-6;
const J1FIX: f64 = 0.00073616;
/// Link-1 end-effector mass M12 (line 71); J12 = J12_cad − M12·0.079² (lines 74–75), kg m².
const M12: f64 = 1.578;
const J12_CAD: f64 = 0.18028257;
/// Harmonic drive 2: Kg2 = 50 (line 87); Km2 = Kt2 = 0.0232 (lines 89, 91); Jm2 = 1.03e-6
/// (line 95); J2fix = 0.00044455 (line 99).
const KG2: f64 = 50.0;
const KT2: f64 = 0.0232;
const JM2: f64 = 1.03e-6;
const J2FIX: f64 = 0.00044455;
/// Link-2 end mass M22 = 0.157 kg at L22 = 0.202 m, a 44.5 mm × 22.4 mm block (lines 103,
/// 107, 109, 111).
const M22: f64 = 0.157;
const L22: f64 = 0.202;
const A22: f64 = 44.5e-3;
const B22_BLOCK: f64 = 22.4e-3;
/// Ktg = 0.75 Kt Kg (lines 61, 93): the drive efficiency, all put on the harmonic drive
/// (ηg = 0.75, ηm = 1: the amplifier sets the current, so Kt I is the motor's torque).
const ETA_G: f64 = 0.75;
/// Current limits of the amplifier commands, A: the "Im_r1: Saturation" and "Im_r2: Saturation"
/// blocks (±0.94 A, ±1.2 A) of Quanser's `q_2dsfl_open_loop.mdl`.
const I1_MAX: f64 = 0.94;
const I2_MAX: f64 = 1.2;
/// Hub masses, kg: not in Quanser's files. Each hub's COM is on its axis and the arm moves in
/// the horizontal plane, so neither enters the dynamics (hub 2's mass only moves mass between
/// link 1 and hub 2 inside the fixed total M12); 0.5 and 0.3 kg give disks of radius ≈ 5 cm
/// with the CAD inertias.
const HUB1_MASS: f64 = 0.5;
const HUB2_MASS: f64 = 0.3;

/// Torsional stiffness of a cantilever beam, as Quanser computes it: Ks = Me w t³ / (4 L),
/// N m/rad (lines 23, 43).
fn beam_stiffness(w: f64, t: f64, l: f64) -> f64 {
    ME * w * t.powi(3) / (4.0 * l)
}

/// Quanser's 2DSFL as two stages (see `urdf/README.md` for the mapping):
/// - stage j's hub = the drive-j motor fixture (J1fix, J2fix about the axis) and its armature
///   Kg²·Jm (rotor_inertia = Jm), so hub + armature = Quanser's J11, J21;
/// - link 2 = the end block: M22 at L22, inertia about its COM M22 (a² + b²)/12, so its inertia
///   about axis 2 is Quanser's J22 (= J22_meas, line 112);
/// - link 1 = everything rigid on link 1 (beam, drive-2 housing), total mass M12 − hub 2 −
///   link 2, COM at L1 (on axis 2), inertia about its COM chosen so that link 1 + hub 2 + link 2
///   (straight) have Quanser's J12 about axis 1;
/// - B11, B21 = motor-joint damping (Quanser's model: −B11 θ̇11 on the drive), B12, B22 = flex
///   damping (−B12 θ̇12 on the deflection); current drive with ηm ηg Kt Kg = Ktg.
fn quanser_2dsfl() -> ArmSpec {
    let j12 = J12_CAD - M12 * 0.079 * 0.079;
    let link2_ic = M22 * (A22 * A22 + B22_BLOCK * B22_BLOCK) / 12.0;
    let link2_about_axis1 = link2_ic + M22 * (L1 + L22) * (L1 + L22);
    let hub2_about_axis1 = J2FIX + HUB2_MASS * L1 * L1;
    let link1_mass = M12 - HUB2_MASS - M22;
    let link1_ic = j12 - hub2_about_axis1 - link2_about_axis1 - link1_mass * L1 * L1;
    let motor = |kt: f64, kg: f64, jm: f64, limit: f64| MotorSpec {
        torque_constant: kt,
        back_emf_constant: Some(kt),
        armature_resistance: None,
        motor_efficiency: 1.0,
        gearbox_efficiency: ETA_G,
        gear_ratio: kg,
        rotor_inertia: jm,
        drive: Drive::Current,
        voltage_limit: None,
        current_limit: Some(limit),
    };
    let stage1 = StageSpec {
        repeat: 1,
        length: L1,
        hub_height: 0.0,
        hub_mass: HUB1_MASS,
        hub_inertia: J1FIX,
        hub_inertia_transverse: None,
        link_mass: link1_mass,
        link_com: Some(L1),
        link_inertia: link1_ic,
        link_inertia_along: None,
        link_inertia_normal: None,
        stiffness: beam_stiffness(X1, T1, L1),
        rest_angle: 0.0,
        flex_damping: B12,
        motor_damping: B11,
        motor: motor(KT1, KG1, JM1, I1_MAX),
        payload: None,
        stator: None,
    };
    let stage2 = StageSpec {
        length: L22,
        hub_mass: HUB2_MASS,
        hub_inertia: J2FIX,
        link_mass: M22,
        link_com: Some(L22),
        link_inertia: link2_ic,
        stiffness: beam_stiffness(X2, T2, L2),
        flex_damping: B22,
        motor_damping: B21,
        motor: motor(KT2, KG2, JM2, I2_MAX),
        ..stage1.clone()
    };
    ArmSpec {
        name: "quanser_2dsfl".into(),
        description: "Quanser 2-DOF serial flexible link (2DSFL), lumped spring per flexible link, from Quanser's\nconfig_2dslf.m (mapping and every number: urdf/README.md). Horizontal plane; current-mode\namplifiers (u = motor current, A); Quanser runs it at 500 Hz.".into(),
        plane: Plane::Horizontal,
        gravity: super::default_gravity(),
        base_height: 0.0,
        tip: true,
        stages: vec![stage1, stage2],
    }
}
