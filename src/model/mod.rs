//! Immutable descriptions: the arm's physical parameters, the URDF that carries them, the
//! coefficients of the paper's 4-state model derived from them, and the disturbance profile.
//! Nothing here changes during a run (MuJoCo's `mjModel` / Pinocchio's `Model` split): the
//! mutable state lives in the plants and controllers.

pub mod arm;
pub mod generate;
mod mesh;
mod params;
pub mod shape;
pub mod state;
pub mod urdf;

pub use arm::{
    ArmDescription, BodyDesc, CoulombFriction, Drive, JointDesc, MotorDesc, StageDesc,
    DEFAULT_COULOMB_VELOCITY,
};
pub use params::{ArmParams, Coefficients, Disturbance};
pub use shape::{MassProperties, Shape, ShapeDesc};
pub use state::State;

/// The SRV02 + rotary flexible joint URDF shipped in `urdf/`, embedded so that the default
/// scenarios run without any file next to the binary, and the name it is reported under.
pub use crate::embedded::{SRV02_URDF, SRV02_URDF_NAME};
