//! The paper's barrier ISMC carried joint by joint onto an N-stage arm (`docs/CONTROLLER.md`
//! §8): the back-stepping of paper Eqs. 14–46 on the nominal arm's model
//! ([`crate::dynamics::ControlModel`]), with the virtual control computed by one recursive
//! Newton–Euler pass and the inputs by one hybrid-dynamics pass (O(N) per evaluation).

use std::sync::Arc;

use super::barrier_ismc::{barrier, BarrierIsmcGains};
use super::{Controller, Description, Eval, StageEval, Workspace};
use crate::dynamics::{ControlData, ControlModel};
use crate::reference::RefSample;

/// Vector barrier ISMC + one SMD per joint, on the nominal arm's model.
///
/// Internal states, stage-major: z = [z1,j, z2,j, ηj, vo,j] for j = 1…N. Per joint j, with
/// x = [yj, ẏj, θj, θ̇j], αj = yj − θj, the reference (xd,j, ẋd,j, ẍd,j), the gains of stage j
/// and the model's Kj, α0,j, Bf,j ([`ControlModel`]):
/// ```text
/// e1 = y − yd,  e2 = ẏ − ẏd,  uo = ÿd − C1 e1 − C2 e2               (vectors, Eqs. 15, 25)
/// s1 = e2 + z1,  ż1 = C1 e1 + C2 e2,  us,j = −λ1 s1,j/(ε1 − |s1,j|)   (Eqs. 18, 21, 26)
/// αd = α0 − K⁻¹ τflex(x, uo + us)                                   (the virtual control)
/// so = αd − η,  η̇ = ko atan(γo so),  v̇o = (−vo + ko atan(γo so))/τo (Eq. 46, per joint)
/// e3 = α − αd,  e4 = α̇ − vo,  s2 = e4 + z2,  ż2 = C3 e3 + C4 e4      (Eqs. 27, 31, 34)
/// Vms,j = −λ2 s2,j/(ε2 − |s2,j|)                                      (Eq. 35)
/// u  = u(x, w),  w = −C3 e3 − C4 e4 + Vms                             (Eqs. 29–30, 37)
/// ```
/// τflex(x, v) = M(y) v + h(y, ẏ) is the spring torque that gives the links ÿ = v with the
/// springs held (one RNEA of the chain) and u(x, w) the inputs that give the deflections
/// α̈ = w on the model (one hybrid-dynamics pass), so that ṡ2 = Vms − v̇o on the nominal model,
/// as in the paper's motor loop. The flex damping's torque Bf α̇ is left out of αd on purpose:
/// through the SMD it would feed α̈ back into the demanded α̈ with the barrier's slope
/// λ2 ε2/(ε2 − |s2|)² times Bf/K, a loop gain above 1 near the band (the 2DSFL's stage 2 diverged
/// with it at ±20 % stiffness); the sliding mode rejects it instead. For N = 1
/// (τflex = Jarm v, u(x, w) = (Fn − w)/F2n with Fn = (a1 − b1) α + F1 θ̇, no flex damping or
/// rest angle) this is [`super::BarrierIsmc`]:
/// αd = (uo + us)/a1 and Vm = −(Vmn + Vms)/F2n with Vmn = −Fn − c3 e3 − c4 e4 (a test checks
/// it to round-off). The input u_j is a voltage (V) or a current (A) as stage j's drive is.
///
/// Start: z1(0) = −e2(0), z2(0) = −e4(0), η(0) = vo(0) = 0 (the paper's start). Barrier escapes
/// are flagged and clamped per joint as in [`super::BarrierIsmc`]. The SMD's fastest rate
/// ko·γo limits explicit RK4 to h ≤ 2.785/(ko γo) per stage ([`Controller::max_stable_step`]).
#[derive(Clone, Debug)]
pub struct VectorIsmc {
    model: Arc<ControlModel>,
    gains: Vec<BarrierIsmcGains>,
    /// κ of the escape clamp, in (0, 1).
    pub barrier_clamp: f64,
    /// Per joint 1/τo, 1/Kj: the law's divisions by constants, done once.
    inv: Vec<[f64; 2]>,
}

const Z1: usize = 0;
const Z2: usize = 1;
const ETA: usize = 2;
const VO: usize = 3;

impl VectorIsmc {
    /// The law on `model` with one set of gains per joint (`gains.len()` = N).
    ///
    /// # Panics
    /// If `gains.len()` ≠ N (the scenario layer checks it first).
    pub fn new(model: Arc<ControlModel>, gains: Vec<BarrierIsmcGains>) -> Self {
        assert_eq!(gains.len(), model.n_stages(), "one set of gains per joint");
        let inv = (0..model.n_stages())
            .map(|j| {
                let s = model.stage(j);
                [1.0 / gains[j].tau_o, 1.0 / s.stiffness]
            })
            .collect();
        VectorIsmc {
            model,
            gains,
            barrier_clamp: 0.999,
            inv,
        }
    }

    /// The gains per joint.
    pub fn gains(&self) -> &[BarrierIsmcGains] {
        &self.gains
    }

    /// The model the law uses.
    pub fn model(&self) -> &Arc<ControlModel> {
        &self.model
    }

    /// The link loop (type doc): the surfaces s1 with their escape flags into `stages`, ż1 into
    /// `zdot`, and the virtual control αd into `stages[j].u` (replaced by the input in
    /// [`Controller::eval`]), with the model's kinematics at x ready for its ABA.
    #[inline]
    fn link_loop(
        &self,
        x: &[f64],
        r: &[RefSample],
        z: &[f64],
        d: &mut ControlData,
        stages: &mut [StageEval],
        zdot: &mut [f64],
    ) {
        let n = self.model.n_stages();
        let kappa = self.barrier_clamp;
        for j in 0..n {
            let g = &self.gains[j];
            let xs = &x[4 * j..4 * j + 4];
            let e1 = xs[0] - r[j].xd;
            let e2 = xs[1] - r[j].xd_dot;
            let uo = r[j].xd_ddot - g.c1 * e1 - g.c2 * e2;
            let s1 = e2 + z[4 * j + Z1];
            let (us, esc1) = barrier(s1, g.eps1, g.lambda1, kappa);
            d.out[j] = uo + us;
            zdot[4 * j + Z1] = g.c1 * e1 + g.c2 * e2;
            let st = &mut stages[j];
            st.s[0] = s1;
            st.escaped[0] = esc1;
        }
        // τflex = M(y)(uo + us) + h(y, ẏ) of the rigid arm (one RNEA).
        self.model.spring_torques_for(d, x);
        for j in 0..n {
            let s = self.model.stage(j);
            stages[j].u = s.rest_angle - d.out[j] * self.inv[j][1];
        }
    }

    /// The virtual control αd (rad, one per joint) at (x, r, z), by the law's own code path
    /// (allocates: for tests and reports).
    pub fn virtual_control(&self, x: &[f64], r: &[RefSample], z: &[f64]) -> Vec<f64> {
        let mut e = Eval::for_controller(self);
        let Eval { zdot, stages, work } = &mut e;
        let d = work.control.as_mut().expect("the law's workspace");
        self.link_loop(x, r, z, d, stages, zdot);
        stages.iter().map(|s| s.u).collect()
    }
}

/// "every stage: …" when all stages share their gains, else one entry per stage.
pub(crate) fn describe_per_stage<T: PartialEq>(items: &[T], one: impl Fn(&T) -> String) -> String {
    if items.windows(2).all(|w| w[0] == w[1]) {
        format!("every stage: {}", one(&items[0]))
    } else {
        items
            .iter()
            .enumerate()
            .map(|(j, g)| format!("stage {}: {}", j + 1, one(g)))
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// The barrier ISMC gains in one line.
pub(crate) fn describe_gains(g: &BarrierIsmcGains) -> String {
    format!(
        "ε1 = {}, λ1 = {}, c1 = {}, c2 = {}, ε2 = {}, λ2 = {}, c3 = {}, c4 = {}, ko = {}, γo = {}, τo = {}",
        g.eps1, g.lambda1, g.c1, g.c2, g.eps2, g.lambda2, g.c3, g.c4, g.ko, g.gamma_o, g.tau_o
    )
}

impl Controller for VectorIsmc {
    fn name(&self) -> String {
        "vector_ismc".into()
    }

    fn describe(&self) -> Description {
        let default = self.gains.iter().all(|g| *g == BarrierIsmcGains::default())
            && self.barrier_clamp == 0.999;
        Description {
            law: "the paper's barrier ISMC + SMD per joint on the arm's model: virtual control αd = α0 − K⁻¹[M(y)(uo + us) + h(y, ẏ)] by one RNEA, the inputs that give the motor loop's α̈ by one hybrid-dynamics pass".into(),
            tuning: format!(
                "paper Table 2 per joint ({}): {}; SMD started at zero",
                super::defaults_word(default),
                describe_per_stage(&self.gains, describe_gains)
            ),
        }
    }

    fn n_stages(&self) -> usize {
        self.model.n_stages()
    }

    fn n_states(&self) -> usize {
        4 * self.model.n_stages()
    }

    fn init(&self, _t0: f64, x: &[f64], r: &[RefSample], z: &mut [f64]) {
        for (j, (xs, zs)) in x.chunks_exact(4).zip(z.chunks_exact_mut(4)).enumerate() {
            zs[Z1] = -(xs[1] - r[j].xd_dot);
            zs[ETA] = 0.0;
            zs[VO] = 0.0;
            zs[Z2] = -((xs[1] - xs[3]) - zs[VO]);
        }
    }

    fn eval(&self, _t: f64, x: &[f64], r: &[RefSample], z: &[f64], out: &mut Eval) {
        let n = self.model.n_stages();
        let kappa = self.barrier_clamp;
        let Eval { zdot, stages, work } = out;
        let d = work
            .control
            .as_mut()
            .expect("VectorIsmc::eval needs the workspace of Controller::workspace");
        self.link_loop(x, r, z, d, stages, zdot);
        // SMD and motor loop per joint.
        for j in 0..n {
            let g = &self.gains[j];
            let inv = &self.inv[j];
            let xs = &x[4 * j..4 * j + 4];
            let zs = &z[4 * j..4 * j + 4];
            let u = stages[j].u;
            let phi = g.ko * (g.gamma_o * (u - zs[ETA])).atan();
            let e3 = (xs[0] - xs[2]) - u;
            let e4 = (xs[1] - xs[3]) - zs[VO];
            let s2 = e4 + zs[Z2];
            let (vms, esc2) = barrier(s2, g.eps2, g.lambda2, kappa);
            // The deflection acceleration the motor loop demands (C33).
            d.out[j] = -g.c3 * e3 - g.c4 * e4 + vms;
            let zd = &mut zdot[4 * j..4 * j + 4];
            zd[Z2] = g.c3 * e3 + g.c4 * e4;
            zd[ETA] = phi;
            zd[VO] = (phi - zs[VO]) * inv[0];
            let st = &mut stages[j];
            st.s[1] = s2;
            st.escaped[1] = esc2;
        }
        // The inputs that produce it on the nominal model (one hybrid-dynamics pass).
        self.model.inputs_for_deflection_accel(d);
        for (st, &u) in stages.iter_mut().zip(&d.out) {
            st.u = u;
        }
    }

    fn bands(&self) -> Option<Vec<[f64; 2]>> {
        Some(self.gains.iter().map(|g| [g.eps1, g.eps2]).collect())
    }

    fn max_stable_step(&self) -> Option<f64> {
        self.gains
            .iter()
            .map(|g| crate::numerics::RK4_REAL_STABILITY / (g.ko * g.gamma_o).max(1.0 / g.tau_o))
            .reduce(f64::min)
    }

    fn workspace(&self) -> Workspace {
        Workspace {
            control: Some(self.model.data()),
        }
    }
}
