//! The linearization itself: the two Jacobians of a scenario's loop by central differences of
//! the code's own plant and law (the continuous loop's ODE and the sampled loop's one-period
//! map), the states' names, and the modes (eigenvalues with their participation factors).

use nalgebra::{Complex, DMatrix, DVector};

use super::{Mode, STEP};
use crate::control::Switching;
use crate::control::{Controller, Eval};
use crate::error::{Error, Result};
use crate::numerics::Rk4;
use crate::plant::OdePlant;
use crate::reference::RefSample;
use crate::scenario::factory::AnalyticModel;
use crate::scenario::{ControllerSpec, PlantKind, Scenario};
use crate::sim::CtrlIntegrator;

/// The two Jacobians of a scenario's loop at one point.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// J = ∂F/∂w of the continuous loop (s⁻¹).
    pub jacobian: DMatrix<f64>,
    /// Φ = ∂w_{k+1}/∂w_k of the sampled loop's one-period map.
    pub map: DMatrix<f64>,
    pub period: f64,
    /// The operating point w = (x, z).
    pub point: Vec<f64>,
    pub states: Vec<String>,
    pub controller: String,
    pub notes: Vec<String>,
}

/// The scenario's ODE plant (its analytic model of the true arm; a rapier scenario's too, see
/// [`linearize`]): the continuous field's and, advanced over a period, the sampled map's.
pub(super) fn ode_plant(sc: &Scenario) -> Result<Box<dyn OdePlant>> {
    Ok(match AnalyticModel::for_arm(&sc.true_arm) {
        AnalyticModel::FourState => Box::new(sc.analytic_plant()),
        AnalyticModel::Chain => Box::new(sc.chain_plant()?),
    })
}

/// Linearizes `sc`'s loop at rest (x = 0, r = 0, t = 0) or, with `along`, at the frozen point
/// of its reference at `t`: each stage on its reference with no deflection (y = θ = xd,
/// ẏ = θ̇ = ẋd), the law's states from its start at that point, the reference held at r(t).
pub fn linearize(sc: &Scenario, t: f64, along: bool) -> Result<Linearization> {
    let law = sc.controller()?;
    if law.sampled_only() {
        return Err(Error::Usage(format!(
            "{}: the law '{}' is a digital law run once per sample; its state is its own, so the loop cannot be linearized",
            sc.source,
            law.name()
        )));
    }
    let not_smooth = match &sc.spec.controller {
        ControllerSpec::ClassicalIsmc(c) if c.switching == Switching::Sign => Some(
            "switching = \"sign\" is not differentiable at s = 0 (sign(s)); set controller.switching = \"boundary_layer\" for a law the analysis can linearize",
        ),
        ControllerSpec::SuperTwisting(_) => Some(
            "the super-twisting terms |s|^½ sign(s) and sign(s) have no derivative at s = 0",
        ),
        _ => None,
    };
    if let Some(why) = not_smooth {
        return Err(Error::Usage(format!(
            "{}: controller '{}': {why}; a linear analysis does not apply",
            sc.source,
            law.name()
        )));
    }
    let n = sc.n_stages();
    let nx = 4 * n;
    let nz = law.n_states();
    let mut notes = Vec::new();
    let mut plant = ode_plant(sc)?;
    if sc.spec.plant.kind == PlantKind::Rapier {
        notes.push(format!(
            "plant.kind = \"rapier\" has no ODE: the analytic model of the same true arm ({}) is linearized in its place",
            match AnalyticModel::for_arm(&sc.true_arm) {
                AnalyticModel::FourState => "the 4-state model",
                AnalyticModel::Chain => "the articulated-body chain",
            }
        ));
    }
    let r: Vec<RefSample> = if along {
        sc.references.iter().map(|rf| rf.sample(t)).collect()
    } else {
        vec![RefSample::default(); n]
    };
    let mut x0 = vec![0.0; nx];
    if along {
        for (j, rs) in r.iter().enumerate() {
            x0[4 * j..4 * j + 4].copy_from_slice(&[rs.xd, rs.xd_dot, rs.xd, rs.xd_dot]);
        }
        notes.push("frozen points: each stage on its reference with no deflection (y = θ = xd, ẏ = θ̇ = ẋd), the law's states from its start there, the reference held at r(t): a frozen-time linearization, not an equilibrium".into());
    } else {
        notes.push("at rest: x = 0, reference 0, the law's states from its start at rest".into());
    }
    let mut z0 = vec![0.0; nz];
    law.init(t, &x0, &r, &mut z0);
    let mut ev = Eval::for_controller(&*law);
    law.eval(t, &x0, &r, &z0, &mut ev);
    if let Some(b) = law.bands() {
        let s: Vec<String> = ev
            .stages
            .iter()
            .zip(&b)
            .map(|(e, b)| {
                format!(
                    "|s1|/ε1 = {:.3}, |s2|/ε2 = {:.3}",
                    e.s[0].abs() / b[0],
                    e.s[1].abs() / b[1]
                )
            })
            .collect();
        if ev.any_escaped() {
            return Err(Error::Usage(format!(
                "{}: the law's sliding variables are outside their bands at the operating point ({}); the clamped barrier has no linearization there",
                sc.source,
                s.join("; ")
            )));
        }
        notes.push(format!(
            "barrier law: linearized inside its band |s| < ε (at the point {}); the clamp at the band's edge (|s| ≥ ε) is not in the linear model",
            s.join("; ")
        ));
    }
    if let Some(lim) = &sc.sim.saturation {
        let at_limit = ev.stages.iter().zip(lim).any(|(e, l)| e.u.abs() >= *l);
        notes.push(if at_limit {
            "saturation: the input is at its limit at the operating point; the unsaturated law is linearized (the saturated loop's gain is 0 there)".into()
        } else {
            "saturation: ignored (the input is inside its limit at the operating point)".into()
        });
    }
    if sc.sim.sensors.is_some() || sc.sim.actuator.is_some() {
        notes.push("sensors and actuator models: left out (the exact state is fed back, the input applied at once)".into());
    }
    notes.push("disturbance: an additive input, it does not enter the Jacobian".into());
    let w0: Vec<f64> = x0.iter().chain(&z0).copied().collect();
    let m = nx + nz;
    // The continuous field F(w) = (f(t, x, u(x, r, z)), ż(x, r, z)).
    let mut field = |w: &[f64], out: &mut [f64]| {
        let (x, z) = w.split_at(nx);
        law.eval(t, x, &r, z, &mut ev);
        let u: Vec<f64> = ev.stages.iter().map(|s| s.u).collect();
        plant.derivative(t, x, &u, &mut out[..nx]);
        out[nx..].copy_from_slice(&ev.zdot[..nz]);
    };
    let jacobian = central_difference(&w0, m, &mut field);
    // The sampled loop's one-period map, as src/sim/sampled.rs runs it.
    let period = sc.sim.period;
    let subs = sc.sim.substeps.max(1);
    let h = period / subs as f64;
    let integ = sc.sim.ctrl_integrator;
    let mut splant = ode_plant(sc)?;
    let mut ev2 = Eval::for_controller(&*law);
    let mut rk = Rk4::new(nz.max(1));
    let mut err: Option<Error> = None;
    let mut step = |w: &[f64], out: &mut [f64]| {
        let (x, z) = w.split_at(nx);
        law.eval(t, x, &r, z, &mut ev2);
        let u: Vec<f64> = ev2.stages.iter().map(|s| s.u).collect();
        let mut zz = z.to_vec();
        if nz > 0 {
            for i in 0..subs {
                let ts = t + i as f64 * h;
                match integ {
                    CtrlIntegrator::Euler => {
                        if i > 0 {
                            law.eval(ts, x, &r, &zz, &mut ev2);
                        }
                        for (zj, dj) in zz.iter_mut().zip(&ev2.zdot[..nz]) {
                            *zj += dj * h;
                        }
                    }
                    CtrlIntegrator::Rk4 => {
                        let mut f = |tt: f64, zs: &[f64], dz: &mut [f64]| {
                            law.eval(tt, x, &r, zs, &mut ev2);
                            dz.copy_from_slice(&ev2.zdot[..dz.len()]);
                        };
                        rk.step(ts, &mut zz, h, &mut f);
                    }
                }
            }
        }
        let res = splant.reset(x).and_then(|_| splant.advance(t, period, &u));
        if let Err(e) = res {
            err.get_or_insert(e);
        }
        out[..nx].copy_from_slice(&splant.state()[..nx]);
        out[nx..].copy_from_slice(&zz);
    };
    let map = central_difference(&w0, m, &mut step);
    if let Some(e) = err {
        return Err(e);
    }
    if jacobian.iter().chain(map.iter()).any(|v| !v.is_finite()) {
        return Err(Error::Usage(format!(
            "{}: the loop's Jacobian has a non-finite entry at the operating point (the law or the plant is not differentiable there)",
            sc.source
        )));
    }
    notes.push(format!(
        "sampled map: over one period T = timing.period_s, the input held, the plant's own integrator ({} substeps), the law's states by {} ({} substeps) with the sample and the reference held",
        subs,
        match integ {
            CtrlIntegrator::Euler => "forward Euler",
            CtrlIntegrator::Rk4 => "RK4",
        },
        subs
    ));
    Ok(Linearization {
        jacobian,
        map,
        period,
        point: w0,
        states: state_names(n, &*law),
        controller: law.name(),
        notes,
    })
}

/// Central differences of `g: R^m → R^m` at `w0` (column k with step [`STEP`]·max(1, |w0_k|)).
fn central_difference(w0: &[f64], m: usize, g: &mut dyn FnMut(&[f64], &mut [f64])) -> DMatrix<f64> {
    let mut jac = DMatrix::<f64>::zeros(m, m);
    let (mut fp, mut fm) = (vec![0.0; m], vec![0.0; m]);
    let mut w = w0.to_vec();
    for k in 0..m {
        let h = STEP * w0[k].abs().max(1.0);
        w[k] = w0[k] + h;
        g(&w, &mut fp);
        w[k] = w0[k] - h;
        g(&w, &mut fm);
        w[k] = w0[k];
        for i in 0..m {
            jac[(i, k)] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

/// The state names: per stage y, ẏ, θ, θ̇ (the stage's number appended for N > 1), then the
/// law's states by its documented layout (z1, z2 the surfaces' integrators, η and vo the SMD's
/// states, w1, w2 the super-twisting terms, i and w the PID's integral and derivative filter),
/// or z1…zk for a law whose layout this module does not know.
pub fn state_names(n: usize, law: &dyn Controller) -> Vec<String> {
    let tag = |j: usize| {
        if n > 1 {
            (j + 1).to_string()
        } else {
            String::new()
        }
    };
    let mut v = Vec::new();
    for j in 0..n {
        for s in ["y", "ẏ", "θ", "θ̇"] {
            v.push(format!("{s}{}", tag(j)));
        }
    }
    let nz = law.n_states();
    let ismc = ["z1", "z2", "η", "vo"];
    let layout: Option<Vec<String>> = match law.name().as_str() {
        "barrier_ismc" | "classical_ismc" if nz == 4 => {
            Some(ismc.iter().map(|s| s.to_string()).collect())
        }
        "super_twisting" if nz == 6 => Some(
            ismc.iter()
                .chain(&["w1", "w2"])
                .map(|s| s.to_string())
                .collect(),
        ),
        "vector_ismc" | "decentralized_ismc" if nz == 4 * n => Some(
            (0..n)
                .flat_map(|j| ismc.iter().map(move |s| format!("{s}_{}", j + 1)))
                .collect(),
        ),
        "pid" if nz == 2 => Some(vec!["i".into(), "w".into()]),
        _ => None,
    };
    v.extend(layout.unwrap_or_else(|| (1..=nz).map(|k| format!("z{k}")).collect()));
    v
}

/// The eigenvalues of `a` with their participation factors, the least stable first (largest
/// real part for a continuous Jacobian, largest modulus for a map with period `period`), ties
/// by the larger imaginary part.
pub(super) fn modes(a: &DMatrix<f64>, period: Option<f64>) -> Vec<Mode> {
    let ev = a.clone().complex_eigenvalues();
    let ac = a.map(|v| Complex::new(v, 0.0));
    let at = ac.transpose();
    let mut out: Vec<Mode> = ev
        .iter()
        .map(|&l| {
            let v = inverse_iteration(&ac, l);
            let u = inverse_iteration(&at, l);
            let p: Vec<f64> = u
                .iter()
                .zip(v.iter())
                .map(|(a, b)| (a * b).norm())
                .collect();
            let sum: f64 = p.iter().sum();
            let participation = if sum > 0.0 && sum.is_finite() {
                p.iter().map(|x| x / sum).collect()
            } else {
                vec![0.0; p.len()]
            };
            let rate = match period {
                None => Some(l),
                Some(t) => (l.norm() > 0.0).then(|| l.ln() / t),
            };
            Mode {
                value: l,
                rate,
                participation,
            }
        })
        .collect();
    let key = |m: &Mode| match period {
        None => m.value.re,
        Some(_) => m.value.norm(),
    };
    out.sort_by(|a, b| {
        key(b)
            .total_cmp(&key(a))
            .then(b.value.im.total_cmp(&a.value.im))
    });
    out
}

/// An eigenvector of `a` for the eigenvalue `l`, by three steps of inverse iteration on
/// a − (l + δ)I (δ = 1e-10·(1 + |l|), so that the shifted matrix is invertible), normalized to
/// unit length.
fn inverse_iteration(a: &DMatrix<Complex<f64>>, l: Complex<f64>) -> DVector<Complex<f64>> {
    let m = a.nrows();
    let d = 1e-10 * (1.0 + l.norm());
    let shift = l + Complex::new(d, d);
    let mut b = a.clone();
    for i in 0..m {
        b[(i, i)] -= shift;
    }
    let lu = b.lu();
    let mut v = DVector::from_element(m, Complex::new(1.0, 0.3) / (m as f64).sqrt());
    for _ in 0..3 {
        let Some(w) = lu.solve(&v) else { break };
        let norm = w.norm();
        if !(norm.is_finite() && norm > 0.0) {
            break;
        }
        v = w / Complex::new(norm, 0.0);
    }
    v
}
