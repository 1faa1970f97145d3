//! End stops (static posts the arm can hit) and the contact log of a run (`docs/PHYSICS.md`).

use nalgebra::{Rotation3, Vector3};
use rapier3d_f64::prelude::PairContacts;

use super::RapierPlant;

/// A fixed post the arm can hit: a static box collider in the base (world) frame, built by
/// `scenario::physics` from `[[plant.end_stops]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct EndStop {
    /// The 0-based stage j whose link hits the post: the post is fixed to the base for j = 0,
    /// to link j−1 otherwise.
    pub stage: usize,
    /// The link's angle yj (relative to link j−1) at contact, rad (for reports and the
    /// penetration; the geometry decides the contact).
    pub angle: f64,
    /// Coefficient of restitution e ∈ [0, 1] of the contact (rapier applies it to a new
    /// contact's approach velocity at the end of the step: box2d-style restitution).
    pub restitution: f64,
    /// Coulomb friction coefficient μ ≥ 0.
    pub friction: f64,
    /// The outermost radius from the motor axis at which the link meets the post, m (turns
    /// the link's overshoot past `angle` into a penetration depth).
    pub contact_radius: f64,
    /// The post's centre (m), rotation and half extents (m), in the frame of the body it is
    /// fixed to (the base, or link j−1).
    pub centre: Vector3<f64>,
    pub rot: Rotation3<f64>,
    pub half: Vector3<f64>,
}

/// One contact episode between the arm and an end stop: from the first physics step whose
/// contact carries a normal impulse (or penetrates) to the first step that has neither.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactEvent {
    /// Index of the end stop in the scenario's list.
    pub stop: usize,
    /// End of the first physics step in contact, s.
    pub t_start: f64,
    /// End of the last physics step in contact, s.
    pub t_end: f64,
    /// Σ of the normal impulses over the episode, N s.
    pub impulse: f64,
    /// Largest normal impulse of one step over its length, N.
    pub peak_force: f64,
    /// Deepest penetration, m: the link's largest overshoot past the stop's angle times
    /// [`EndStop::contact_radius`] (0 when it never passed it).
    pub max_penetration: f64,
    /// ẏj of the stop's stage at the start of the first contact step, rad/s.
    pub rate_in: f64,
    /// ẏj at the end of the last contact step, rad/s.
    pub rate_out: f64,
    /// Still in contact when the run ended.
    pub ongoing: bool,
}

/// Episodes kept in full per run; later ones are counted only, so that logging never
/// allocates inside the step loop.
pub const MAX_CONTACT_EVENTS: usize = 4096;

impl RapierPlant {
    /// Updates the contact log after a physics step ending at `t` of length `h` (`rate_prev`
    /// holds every stage's ẏj at the step's start). Allocates nothing while fewer than [`MAX_CONTACT_EVENTS`]
    /// episodes exist (their storage is reserved by `set_end_stops`).
    pub(super) fn log_contacts(&mut self, t: f64, h: f64) {
        for k in 0..self.stops.len() {
            let (mut impulse, mut depth, mut touching) = (0.0f64, 0.0f64, false);
            for &a in &self.arm_colliders {
                let Some(pair) = self.world.contact_pair(a, self.stop_colliders[k]) else {
                    continue;
                };
                let PairContacts::Rigid(rigid) = &pair.contacts else {
                    continue;
                };
                for m in rigid.solver_manifolds() {
                    for pt in &m.points {
                        impulse += pt.data.impulse;
                        touching |= pt.data.impulse > 0.0;
                    }
                }
            }
            // The narrow phase's separations lag (rapier recycles contacts between full
            // updates), so the depth is geometric: link j's overshoot past the stop's angle at
            // the outermost radius where it meets the post.
            let e = &self.stops[k];
            let j = e.stage;
            let rate_in = self.rate_prev[j];
            let over = e.angle.signum() * (self.x[4 * j] - e.angle);
            if over > 0.0 {
                depth = over * e.contact_radius;
                touching = true;
            }
            let rate_out = self.x[4 * j + 1];
            match (self.open[k], touching) {
                (None, true) => {
                    if self.contacts.len() < MAX_CONTACT_EVENTS {
                        self.open[k] = Some(self.contacts.len());
                        self.contacts.push(ContactEvent {
                            stop: k,
                            t_start: t,
                            t_end: t,
                            impulse,
                            peak_force: impulse / h,
                            max_penetration: depth,
                            rate_in,
                            rate_out,
                            ongoing: true,
                        });
                    } else {
                        self.contacts_dropped += 1;
                        self.open[k] = Some(usize::MAX);
                    }
                }
                (Some(i), true) => {
                    if let Some(e) = self.contacts.get_mut(i) {
                        e.t_end = t;
                        e.impulse += impulse;
                        e.peak_force = e.peak_force.max(impulse / h);
                        e.max_penetration = e.max_penetration.max(depth);
                        e.rate_out = rate_out;
                    }
                }
                (Some(i), false) => {
                    if let Some(e) = self.contacts.get_mut(i) {
                        e.ongoing = false;
                    }
                    self.open[k] = None;
                }
                (None, false) => {}
            }
        }
    }
}
