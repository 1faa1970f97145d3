//! The state vector every layer above the model shares (plants produce it, controllers and
//! sensors read it): one stage's 4-vector and the stage-major layout of an N-stage arm.

use nalgebra::Vector4;

/// The SRV02's measured state x = [y, ẏ, θ, θ̇]: tip angle (rad), tip rate (rad/s), hub angle
/// (rad), hub rate (rad/s). The link deflection is α = y − θ. An N-stage arm's state is N of
/// these, stage-major: [y1, ẏ1, θ1, θ̇1, y2, …] (the model of `docs/MODEL.md`).
pub type State = Vector4<f64>;
