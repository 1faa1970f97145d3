//! The analytic N-stage chain plant: the articulated-body dynamics of [`crate::dynamics`]
//! integrated with classical RK4.

use std::sync::Arc;

use super::{OdePlant, Plant};
use crate::dynamics::{
    aba_after_kinematics, forward_kinematics, generalized_forces_with, state_derivative,
    state_to_qv, tip_position, ChainData, ChainModel,
};
use crate::error::{Error, Result};
use crate::model::Disturbance;
use crate::numerics::Rk4;

/// The N-stage flexible-joint arm as an ODE in its 4N state x = [yj, ẏj, θj, θ̇j] (stage-major;
/// rad, rad/s; yj = θj + αj):
/// ```text
/// q, q̇ from x (`dynamics::state_to_qv`),
/// q̈ = ABA(q, q̇, Q(q, q̇, u, t))         (`dynamics::aba`, `dynamics::generalized_forces`),
/// ẋ = [ẏj, θ̈j + α̈j, θ̇j, θ̈j]
/// ```
/// with the motor inputs u (N entries, V or A per stage's drive) held over each
/// [`AnalyticChainPlant::advance`] and the disturbances TLj(t) (rad/s², on link j as the torque
/// Jarm,j TLj) evaluated at the RK4 stage times. Each advance takes `substeps` classical RK4
/// steps (`numerics::Rk4`); the global error is O(h⁴), h = dt/substeps. The model is shared
/// (`Arc`) by parallel runs; the workspace, the integrator's stages and the state are this
/// plant's own, allocated once: `advance` does not allocate.
#[derive(Clone, Debug)]
pub struct AnalyticChainPlant {
    model: Arc<ChainModel>,
    work: Work,
    rk4: Rk4,
    x: Vec<f64>,
    substeps: u32,
}

/// What one evaluation of ẋ needs besides the model: the dynamics workspace, q, v and Q, and
/// TLj memoised at the last time it was evaluated (the two middle RK4 stages share a time).
#[derive(Clone, Debug)]
struct Work {
    data: ChainData,
    q: Vec<f64>,
    v: Vec<f64>,
    tau: Vec<f64>,
    disturbances: Vec<Disturbance>,
    active: bool,
    tl: Vec<f64>,
    tl_t: f64,
}

impl AnalyticChainPlant {
    /// A plant at rest at x = 0. `disturbances[j]` is stage j's TLj (a shorter vector leaves
    /// the remaining stages undisturbed); `substeps` ≥ 1 RK4 steps per [`Self::advance`] (0 is
    /// taken as 1). An error if `disturbances` has more entries than the chain has stages.
    pub fn new(
        model: Arc<ChainModel>,
        disturbances: Vec<Disturbance>,
        substeps: u32,
    ) -> Result<Self> {
        let n = model.n_stages();
        if disturbances.len() > n {
            return Err(Error::Usage(format!(
                "{} disturbances given for a chain of {n} stages ({}): give at most one per stage",
                disturbances.len(),
                model.source()
            )));
        }
        let nb = model.n_dof();
        let active = disturbances.iter().any(|d| d.amplitude != 0.0);
        let work = Work {
            data: ChainData::new(&model),
            q: vec![0.0; nb],
            v: vec![0.0; nb],
            tau: vec![0.0; nb],
            disturbances,
            active,
            tl: vec![0.0; n],
            tl_t: f64::NAN,
        };
        Ok(AnalyticChainPlant {
            rk4: Rk4::new(4 * n),
            x: vec![0.0; 4 * n],
            model,
            work,
            substeps: substeps.max(1),
        })
    }

    /// The model this plant integrates.
    pub fn model(&self) -> &Arc<ChainModel> {
        &self.model
    }

    /// Stage j's disturbance (none beyond the vector given to [`Self::new`]).
    pub fn disturbances(&self) -> &[Disturbance] {
        &self.work.disturbances
    }

    /// Puts the plant in state `x0` (4N, SI). An error if `x0` has the wrong length or is not
    /// finite.
    pub fn reset(&mut self, x0: &[f64]) -> Result<()> {
        if x0.len() != self.x.len() || !x0.iter().all(|v| v.is_finite()) {
            return Err(Error::Usage(format!(
                "initial state {x0:?}: the {}-stage chain needs {} finite values [y, ẏ, θ, θ̇] per stage",
                self.model.n_stages(),
                self.x.len()
            )));
        }
        self.x.copy_from_slice(x0);
        Ok(())
    }

    /// The current state x (4N), exactly as simulated.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Advances from `t0` to `t0 + dt` (s) with the inputs `u` (N entries) held: `substeps` RK4
    /// steps of h = dt/substeps. An `Error::Usage` if `u` is not N long; `Error::NonFinite`
    /// (with the time of the step's end) if the state stops being finite, the state then being
    /// left as it was at that step's end.
    pub fn advance(&mut self, t0: f64, dt: f64, u: &[f64]) -> Result<()> {
        if u.len() != self.model.n_stages() {
            return Err(Error::Usage(format!(
                "{} inputs for a chain of {} stages: give one per motor",
                u.len(),
                self.model.n_stages()
            )));
        }
        let substeps = self.substeps;
        let h = dt / substeps as f64;
        let Self {
            model,
            work,
            rk4,
            x,
            ..
        } = self;
        for i in 0..substeps {
            let t = t0 + i as f64 * h;
            rk4.step(t, x, h, |t, x, dx| work.derivative(model, t, x, u, dx));
            if !x.iter().all(|v| v.is_finite()) {
                return Err(Error::NonFinite {
                    t: t + h,
                    what: "chain plant state".into(),
                });
            }
        }
        Ok(())
    }

    /// ẋ = f(t, x, u) (see the type's doc), written into `dx`: x and dx 4N long, u N long.
    /// The continuous coupling integrates plant and controller as one ODE through this.
    ///
    /// # Panics
    /// If the lengths are wrong.
    pub fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        self.work.derivative(&self.model, t, x, u, dx);
    }
}

impl Work {
    #[inline]
    fn derivative(&mut self, model: &ChainModel, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        state_to_qv(x, &mut self.q, &mut self.v);
        if self.active && t != self.tl_t {
            for (j, tl) in self.tl.iter_mut().enumerate() {
                *tl = self.disturbances.get(j).map_or(0.0, |d| d.accel(t));
            }
            self.tl_t = t;
        }
        forward_kinematics(model, &mut self.data, &self.q);
        let (tl, bodies) = (&self.tl, &self.data.bodies);
        generalized_forces_with(
            model,
            &self.q,
            &self.v,
            u,
            self.active.then_some(|j: usize| tl[j]),
            |i| bodies[i].sin_cos,
            &mut self.tau,
        );
        let qdd = aba_after_kinematics(model, &mut self.data, &self.v, &self.tau);
        state_derivative(x, qdd, dx);
    }
}

impl Plant for AnalyticChainPlant {
    fn name(&self) -> &'static str {
        "analytic"
    }

    fn n_stages(&self) -> usize {
        self.model.n_stages()
    }

    fn reset(&mut self, x0: &[f64]) -> Result<()> {
        AnalyticChainPlant::reset(self, x0)
    }

    fn state(&self) -> &[f64] {
        &self.x
    }

    fn advance(&mut self, t0: f64, dt: f64, u: &[f64]) -> Result<()> {
        AnalyticChainPlant::advance(self, t0, dt, u)
    }
}

impl OdePlant for AnalyticChainPlant {
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        AnalyticChainPlant::derivative(self, t, x, u, dx)
    }
}

/// The tip's forward kinematics of a chain model, for the simulator's tip trace and tip error
/// ([`super::TaskSpace`]): p_tip(q) with q from the stage-major state
/// (`dynamics::tip_position`), m, world frame. Holds its own workspace.
#[derive(Clone, Debug)]
pub struct ChainTip {
    model: Arc<ChainModel>,
    data: ChainData,
    q: Vec<f64>,
    v: Vec<f64>,
}

impl ChainTip {
    pub fn new(model: Arc<ChainModel>) -> Self {
        let nb = model.n_dof();
        ChainTip {
            data: ChainData::new(&model),
            q: vec![0.0; nb],
            v: vec![0.0; nb],
            model,
        }
    }
}

impl super::TaskSpace for ChainTip {
    fn tip(&mut self, x: &[f64]) -> [f64; 3] {
        state_to_qv(x, &mut self.q, &mut self.v);
        tip_position(&self.model, &mut self.data, &self.q).into()
    }
}
