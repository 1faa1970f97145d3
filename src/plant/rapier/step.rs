//! One physics step: the generalized forces of the module doc applied as torques, rapier's
//! multibody step (constraint-free when the world has nothing to collide), the state read back.

use super::{DampingModel, InputSampling, RapierPlant, SpringModel, ANG_X};
use crate::error::{Error, Result};

impl RapierPlant {
    /// Reads q = [θ1, α1, …] and v = q̇ from rapier's joint coordinates and generalized
    /// velocities.
    #[inline]
    pub(super) fn read_coords(&mut self) {
        let (mb, _) = self
            .world
            .multibody_joints
            .get(self.joint)
            .expect("the arm's multibody exists");
        let v = mb.generalized_velocity();
        for (k, s) in self.stages.iter().enumerate() {
            self.q[2 * k] = mb
                .link(s.hub_link)
                .map_or(f64::NAN, |l| l.joint.coords()[ANG_X]);
            self.q[2 * k + 1] = mb
                .link(s.arm_link)
                .map_or(f64::NAN, |l| l.joint.coords()[ANG_X]);
            self.v[2 * k] = v[s.dof_theta];
            self.v[2 * k + 1] = v[s.dof_alpha];
        }
    }

    /// x from (q, v): yj = θj + αj, ẏj = θ̇j + α̇j.
    #[inline]
    pub(super) fn write_state(&mut self) {
        for k in 0..self.n_stages() {
            let (th, al) = (self.q[2 * k], self.q[2 * k + 1]);
            let (w, wa) = (self.v[2 * k], self.v[2 * k + 1]);
            self.x[4 * k..4 * k + 4].copy_from_slice(&[th + al, w + wa, th, w]);
        }
    }

    /// One physics step of length h from time t, with the inputs u held.
    #[inline]
    pub(super) fn step(&mut self, t: f64, h: f64, u: &[f64]) -> Result<()> {
        if !self.stops.is_empty() {
            for (r, x) in self.rate_prev.iter_mut().zip(self.x.chunks_exact(4)) {
                *r = x[1];
            }
        }
        if self.h != h {
            self.world.integration_parameters.dt = h;
            self.h = h;
        }
        // (q, v) are those of the last step (or reset): read after every world step.
        let te = match self.opts.inputs {
            InputSampling::StepStart => {
                self.qe.copy_from_slice(&self.q);
                self.ve.copy_from_slice(&self.v);
                t
            }
            InputSampling::MidStep => {
                let half = 0.5 * h;
                for i in 0..self.q.len() {
                    self.qe[i] = self.q[i] + half * self.v[i];
                    self.ve[i] = self.v[i] + half * self.acc_prev[i];
                }
                t + half
            }
        };
        // World motor axes: a_1 is fixed (the base is the world frame), a_j turns with link j−1.
        self.axes[0] = self.consts[0].axis_parent;
        for k in 1..self.n_stages() {
            let parent = self.world.bodies[self.stages[k - 1].link].rotation();
            self.axes[k] = *parent * self.consts[k].axis_parent;
        }
        for (k, s) in self.desc.stages.iter().enumerate() {
            let (w, wa, al) = (self.ve[2 * k], self.ve[2 * k + 1], self.qe[2 * k + 1]);
            let mut hub = 0.0;
            let mut link = self.consts[k].jarm * self.disturbances[k].accel(te);
            let mut motor = match self.opts.damping {
                DampingModel::Implicit => s.motor.torque(u[k], 0.0),
                DampingModel::Explicit => s.motor.torque(u[k], w) - s.beq * w,
            };
            // Coulomb friction is always an explicit torque at the step's rate (rapier's
            // joint damping is linear); it acts between the stator's body and the hub.
            if s.coulomb.is_active() {
                motor += s.coulomb.torque_at(w);
            }
            hub += motor;
            if self.opts.damping == DampingModel::Explicit {
                link -= s.flex_damping * wa;
                hub += s.flex_damping * wa;
            }
            if self.opts.spring == SpringModel::Explicit {
                let spring = s.stiffness * (al - s.rest_angle);
                link -= spring;
                hub += spring;
            }
            self.hub_torque[k] = hub;
            self.link_torque[k] = link;
            self.motor_torque[k] = motor;
        }
        let n = self.n_stages();
        for k in 0..n {
            let a = self.axes[k];
            let mut link = a * self.link_torque[k];
            if k + 1 < n {
                // The stator of motor k+1 sits on link k.
                link -= self.axes[k + 1] * self.motor_torque[k + 1];
            }
            let s = &self.stages[k];
            for (handle, torque) in [(s.hub, a * self.hub_torque[k]), (s.link, link)] {
                let rb = &mut self.world.bodies[handle];
                rb.reset_torques(false);
                rb.add_torque(torque, false);
            }
        }
        if self.constraint_free && !self.full_pipeline {
            // Between steps only the torques change (the joint coordinates are set by
            // `build` alone, which ends with forward kinematics), so the poses are current.
            let w = &mut self.world;
            w.multibody_joints.step_constraint_free(
                &mut w.bodies,
                w.gravity,
                &w.integration_parameters,
                true,
            );
        } else {
            self.world.step();
        }
        // acc_prev holds v⁻ until the new coordinates are read.
        self.acc_prev.copy_from_slice(&self.v);
        self.read_coords();
        if !(self.q.iter().chain(&self.v).all(|x| x.is_finite()))
            || !self.world.quarantine().is_empty()
        {
            return Err(Error::NonFinite {
                t: t + h,
                what: "rapier plant state".into(),
            });
        }
        for (a, v) in self.acc_prev.iter_mut().zip(&self.v) {
            *a = (v - *a) / h;
        }
        self.write_state();
        if !self.stops.is_empty() {
            self.log_contacts(t + h, h);
        }
        Ok(())
    }
}

/// Index of a link's (single) DoF in the multibody's generalized vectors.
#[inline]
pub(super) fn dof(mb: &rapier3d_f64::prelude::Multibody, link: usize) -> usize {
    mb.link(link).map_or(0, |l| l.assembly_id())
}
