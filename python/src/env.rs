//! The native side of `flexarm.gym`: a batch of task episodes stepped in one call (threads, the
//! interpreter released), and a built-in law callable from Python. The task, its reward and its
//! randomization are the crate's (`flexarm::task`); the Python classes in `flexarm/gym/` add
//! Gymnasium's spaces and conventions.

use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use flexarm::control::{Controller, Eval};
use flexarm::reference::RefSample;
use flexarm::sweep::spec::DrawSpec;
use flexarm::task::{Episode, Task, TaskOptions};

use crate::{bad, err, plant_kind, to_toml, Scenario};

/// Episodes(task_id, num_envs=1, plant=None, control_period_s=None, duration_s=None,
/// randomize=None, set=None): `num_envs` environments of one task (`flexarm.gym` wraps them);
/// `set` maps scenario fields to values applied to the task before any draw.
#[pyclass(module = "flexarm._native", name = "Episodes")]
pub struct Episodes {
    envs: Mutex<Vec<Episode>>,
    task: Arc<Task>,
}

fn lock(m: &Mutex<Vec<Episode>>) -> std::sync::MutexGuard<'_, Vec<Episode>> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The `randomize` dict: scenario field → a sweep file's draw table.
fn draws_of(r: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, DrawSpec)>> {
    let Some(r) = r else { return Ok(vec![]) };
    let mut out = Vec::new();
    for (k, v) in r.iter() {
        let field: String = k.extract().map_err(|_| {
            bad("randomize: keys are scenario fields (str), e.g. \"plant.stiffness_scale\"")
        })?;
        let table = to_toml(&v, &format!("randomize['{field}']"))?;
        let d: DrawSpec = table.try_into().map_err(|e: toml::de::Error| {
            bad(format!(
                "randomize['{field}']: {} (give {{\"dist\": \"uniform\", \"low\": …, \"high\": …}}, \"normal\" with mean, std[, min, max], or \"log_uniform\" with low, high)",
                e.message().trim()
            ))
        })?;
        if let Err(e) = check_draw(&d) {
            return Err(bad(format!("randomize['{field}']: {e}")));
        }
        out.push((field, d));
    }
    Ok(out)
}

fn check_draw(d: &DrawSpec) -> Result<(), String> {
    let ok = |c: bool, m: &str| if c { Ok(()) } else { Err(m.to_string()) };
    match *d {
        DrawSpec::Uniform { low, high } => ok(
            low.is_finite() && high.is_finite() && low < high,
            "uniform: need finite low < high",
        ),
        DrawSpec::LogUniform { low, high } => ok(
            low.is_finite() && high.is_finite() && 0.0 < low && low < high,
            "log_uniform: need 0 < low < high",
        ),
        DrawSpec::Normal {
            mean,
            std,
            min,
            max,
        } => ok(
            mean.is_finite()
                && std.is_finite()
                && std > 0.0
                && min.unwrap_or(f64::NEG_INFINITY) < max.unwrap_or(f64::INFINITY),
            "normal: need a finite mean, std > 0 and min < max",
        ),
    }
}

/// A step's or reset's results for every environment.
struct Batch {
    obs: Vec<f64>,
    reward: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    reset: Vec<bool>,
}

#[pymethods]
impl Episodes {
    #[new]
    #[allow(clippy::too_many_arguments)]
    #[pyo3(signature = (task_id, num_envs=1, plant=None, control_period_s=None, duration_s=None, randomize=None, set=None))]
    fn new(
        py: Python<'_>,
        task_id: &str,
        num_envs: usize,
        plant: Option<&str>,
        control_period_s: Option<f64>,
        duration_s: Option<f64>,
        randomize: Option<&Bound<'_, PyDict>>,
        set: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(bad("num_envs: give at least 1"));
        }
        let opts = TaskOptions {
            plant: plant.map(plant_kind).transpose()?,
            control_period: control_period_s,
            duration: duration_s,
        };
        let draws = draws_of(randomize)?;
        let mut task = py.detach(|| Task::new(task_id, &opts)).map_err(err)?;
        if let Some(set) = set {
            for (k, v) in set.iter() {
                let field: String = k
                    .extract()
                    .map_err(|_| bad("set: keys are scenario fields (str)"))?;
                let value = to_toml(&v, &format!("set['{field}']"))?;
                task.scenario = task.scenario.set(&field, value).map_err(|e| match e {
                    flexarm::Error::Scenario { message, .. } => {
                        bad(format!("set['{field}']: {message}"))
                    }
                    other => err(other),
                })?;
            }
        }
        let task = Arc::new(task);
        let envs = py
            .detach(|| {
                (0..num_envs)
                    .map(|_| Episode::new(task.clone(), draws.clone()))
                    .collect::<flexarm::Result<Vec<_>>>()
            })
            .map_err(err)?;
        Ok(Episodes {
            envs: Mutex::new(envs),
            task,
        })
    }

    /// The number of environments.
    #[getter]
    fn num_envs(&self) -> usize {
        lock(&self.envs).len()
    }
    /// The number of stages N (observation 6N, action N).
    #[getter]
    fn n_stages(&self) -> usize {
        self.task.n_stages()
    }
    /// The control period T, s.
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.task.period()
    }
    /// The episode's length in steps.
    #[getter]
    fn max_steps(&self) -> u64 {
        self.task.ticks()
    }
    /// The saturation limit per stage (V or A): action 1 is this input.
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.task.limits())
    }
    /// The flexible joints' range of the task's constraint, rad.
    #[getter]
    fn alpha_limit(&self) -> f64 {
        self.task.entry.alpha_limit_deg.to_radians()
    }
    /// The per-step cost's cap and reference cost (docs/TASKS.md).
    #[getter]
    fn cost_ref(&self) -> f64 {
        self.task.entry.cost_ref
    }
    #[getter]
    fn cost_cap(&self) -> f64 {
        self.task.cost_cap()
    }
    /// The task's scenario (its [controller] is the reference law).
    #[getter]
    fn scenario(&self) -> Scenario {
        Scenario {
            inner: self.task.scenario.clone(),
        }
    }

    /// reset(seeds) → obs (M, 6N): resets every environment, environment i with seeds[i] (an
    /// int starts a new series of episodes; None: the series' next episode).
    fn reset<'py>(
        &self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut guard = lock(&self.envs);
        let envs: &mut Vec<Episode> = &mut guard;
        if seeds.len() != envs.len() {
            return Err(bad(format!(
                "seeds: {} given for {} environment(s)",
                seeds.len(),
                envs.len()
            )));
        }
        let w = 6 * self.task.n_stages();
        let mut obs = vec![0.0; envs.len() * w];
        py.detach(|| {
            envs.par_iter_mut()
                .zip(seeds.par_iter())
                .zip(obs.par_chunks_mut(w))
                .try_for_each(|((e, s), o)| {
                    e.reset(*s)?;
                    e.observe(o);
                    Ok::<_, flexarm::Error>(())
                })
        })
        .map_err(err)?;
        rows(py, obs, w)
    }

    /// step(actions (M, N), autoreset) → (obs, reward, terminated, truncated, was_reset,
    /// info) (info as [`Episodes::info`] gives it after the step).
    /// With autoreset (Gymnasium's next-step mode) an environment whose episode ended at the
    /// previous step is reset instead (reward 0, both flags False, was_reset True).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        autoreset: bool,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyDict>,
    )> {
        let n = self.task.n_stages();
        let mut guard = lock(&self.envs);
        let envs: &mut Vec<Episode> = &mut guard;
        let m = envs.len();
        let shape = actions.as_array().shape().to_vec();
        if shape != [m, n] {
            return Err(bad(format!(
                "actions: shape {shape:?}, expected ({m}, {n}) (one row per environment, one value per stage)"
            )));
        }
        let a = actions.as_array();
        let a: Vec<f64> = a.iter().copied().collect();
        if let Some(i) = a.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "actions[{}, {}] = {}: actions must be finite",
                i / n,
                i % n,
                a[i]
            )));
        }
        if !autoreset {
            if let Some(i) = envs.iter().position(|e| e.ended()) {
                return Err(bad(format!(
                    "environment {i}: its episode has ended; call reset() before stepping again"
                )));
            }
        }
        let w = 6 * n;
        let mut b = Batch {
            obs: vec![0.0; m * w],
            reward: vec![0.0; m],
            terminated: vec![false; m],
            truncated: vec![false; m],
            reset: vec![false; m],
        };
        let one = |e: &mut Episode, a: &[f64], o: &mut [f64]| -> flexarm::Result<_> {
            if e.ended() {
                e.reset(None)?;
                e.observe(o);
                return Ok((0.0, false, false, true));
            }
            let t = e.step(a)?;
            e.observe(o);
            Ok((t.reward, t.terminated, t.truncated, false))
        };
        let res: Vec<_> = py.detach(|| {
            if m == 1 {
                vec![one(&mut envs[0], &a, &mut b.obs)]
            } else {
                envs.par_iter_mut()
                    .zip(a.par_chunks(n))
                    .zip(b.obs.par_chunks_mut(w))
                    .map(|((e, a), o)| one(e, a, o))
                    .collect()
            }
        });
        for (i, r) in res.into_iter().enumerate() {
            let (rw, te, tr, rs) = r.map_err(err)?;
            b.reward[i] = rw;
            b.terminated[i] = te;
            b.truncated[i] = tr;
            b.reset[i] = rs;
        }
        Ok((
            rows(py, b.obs, w)?,
            PyArray1::from_vec(py, b.reward),
            PyArray1::from_vec(py, b.terminated),
            PyArray1::from_vec(py, b.truncated),
            PyArray1::from_vec(py, b.reset),
            info_dict(py, &self.task, envs)?,
        ))
    }

    /// info() → dict of arrays, one row per environment: t (s), e1, alpha (true tracking error
    /// and deflection, rad), u (applied input, V or A), reference (M, N, 5: xd … x⁗d),
    /// state (true, M, 4N), constraint_values (M, 2N: |u_j|/ū_j − 1 for the applied input,
    /// 0 when it saturates, then |α_j| − α_limit; ≤ 0 is satisfied), constraint_violation
    /// (M,: 1 where a value is > 0), stop_reason (list of str or None), drawn (dict: each
    /// randomized field → its value per environment, (M,)).
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        info_dict(py, &self.task, &lock(&self.envs))
    }
}

/// The info dict of `envs` ([`Episodes::info`]).
fn info_dict<'py>(py: Python<'py>, task: &Task, envs: &[Episode]) -> PyResult<Bound<'py, PyDict>> {
    let n = task.n_stages();
    let m = envs.len();
    let lim = task.limits();
    let amax = task.entry.alpha_limit_deg.to_radians();
    let (mut t, mut e1, mut al, mut u, mut st, mut cv) = (
        Vec::with_capacity(m),
        Vec::with_capacity(m * n),
        Vec::with_capacity(m * n),
        Vec::with_capacity(m * n),
        Vec::with_capacity(m * 4 * n),
        Vec::with_capacity(m * 2 * n),
    );
    let mut refs = Vec::with_capacity(m * n * 5);
    let d = PyDict::new(py);
    let stop = pyo3::types::PyList::empty(py);
    let mut viol = Vec::with_capacity(m);
    let fields: Vec<String> = envs
        .first()
        .map(|e| e.drawn().map(|(f, _)| f.to_string()).collect())
        .unwrap_or_default();
    let mut drawn = vec![Vec::with_capacity(m); fields.len()];
    for e in envs.iter() {
        let s = e.stepper();
        let x = s.state();
        t.push(s.time());
        for (j, r) in s.references().iter().enumerate() {
            e1.push(x[4 * j] - r.xd);
            al.push(x[4 * j] - x[4 * j + 2]);
            refs.extend_from_slice(&ref_row(r));
        }
        u.extend_from_slice(s.applied());
        st.extend_from_slice(x);
        for (u, l) in s.applied().iter().zip(lim) {
            cv.push(u.abs() / l - 1.0);
        }
        for j in 0..n {
            cv.push((x[4 * j] - x[4 * j + 2]).abs() - amax);
        }
        viol.push(cv[cv.len() - 2 * n..].iter().any(|&c| c > 0.0) as i64);
        stop.append(e.stop_reason())?;
        for (col, (_, v)) in drawn.iter_mut().zip(e.drawn()) {
            col.push(v);
        }
    }
    d.set_item("t", PyArray1::from_vec(py, t))?;
    d.set_item("e1", rows(py, e1, n)?)?;
    d.set_item("alpha", rows(py, al, n)?)?;
    d.set_item("u", rows(py, u, n)?)?;
    d.set_item("state", rows(py, st, 4 * n)?)?;
    d.set_item("constraint_values", rows(py, cv, 2 * n)?)?;
    let r3 =
        numpy::ndarray::Array3::from_shape_vec((m, n, 5), refs).map_err(|e| bad(e.to_string()))?;
    d.set_item("reference", PyArray3::from_owned_array(py, r3))?;
    d.set_item("constraint_violation", PyArray1::from_vec(py, viol))?;
    d.set_item("stop_reason", stop)?;
    let dd = PyDict::new(py);
    for (f, col) in fields.iter().zip(drawn) {
        dd.set_item(f, PyArray1::from_vec(py, col))?;
    }
    d.set_item("drawn", dd)?;
    Ok(d)
}

fn ref_row(r: &RefSample) -> [f64; 5] {
    [r.xd, r.xd_dot, r.xd_ddot, r.xd_dddot, r.xd_ddddot]
}

fn rows(py: Python<'_>, v: Vec<f64>, w: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let m = v.len() / w.max(1);
    let a = numpy::ndarray::Array2::from_shape_vec((m, w), v).map_err(|e| bad(e.to_string()))?;
    Ok(PyArray2::from_owned_array(py, a))
}

/// BuiltinLaw(scenario, controller=None): a built-in law as a Python controller, with the
/// contract of your own: step(t, x, refs) → u (one input per stage, V or A, unsaturated).
/// `controller` is a law's name ("lqr") or a [controller] table as a dict; default the
/// scenario's own. Static laws only (no internal states: lqr, pole_placement, motor_pd,
/// decoupled_lqr, open_loop), since a law with states needs the loop's integration of them.
#[pyclass(module = "flexarm", name = "BuiltinLaw")]
pub struct BuiltinLaw {
    law: Box<dyn Controller>,
    ev: Mutex<Eval>,
    n: usize,
}

#[pymethods]
impl BuiltinLaw {
    #[new]
    #[pyo3(signature = (scenario, controller=None))]
    fn new(scenario: &Scenario, controller: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let mut sc = scenario.inner.clone();
        if let Some(c) = controller.filter(|c| !c.is_none()) {
            let table = match c.extract::<String>() {
                Ok(kind) => {
                    let mut t = toml::Table::new();
                    t.insert("kind".into(), toml::Value::String(kind));
                    toml::Value::Table(t)
                }
                Err(_) => to_toml(c, "controller")?,
            };
            sc = sc.set("controller", table).map_err(err)?;
        }
        let law = sc.controller().map_err(err)?;
        if law.n_states() > 0 {
            return Err(bad(format!(
                "controller '{}' has {} internal state(s); BuiltinLaw wraps static laws only (run a law with states by flexarm.run)",
                law.name(),
                law.n_states()
            )));
        }
        let n = sc.n_stages();
        let ev = Eval::new(n, 0).with_workspace_of(law.as_ref());
        Ok(BuiltinLaw {
            law,
            ev: Mutex::new(ev),
            n,
        })
    }

    /// The law's name.
    #[getter]
    fn name(&self) -> String {
        self.law.name()
    }

    /// step(t, x, refs) → u: t (s), x the measured state (4N; rad, rad/s), refs (N, 5) the
    /// reference [xd, ẋd, ẍd, x⃛d, x⁗d] per stage; u (N,) the law's input (V or A).
    fn step<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: PyReadonlyArray1<'py, f64>,
        refs: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.n;
        let x = x.as_slice()?;
        crate::finite("x", x, 4 * n)?;
        let shape = refs.as_array().shape().to_vec();
        if shape != [n, 5] {
            return Err(bad(format!("refs: shape {shape:?}, expected ({n}, 5)")));
        }
        let r: Vec<RefSample> = refs
            .as_array()
            .rows()
            .into_iter()
            .map(|row| RefSample {
                xd: row[0],
                xd_dot: row[1],
                xd_ddot: row[2],
                xd_dddot: row[3],
                xd_ddddot: row[4],
            })
            .collect();
        let mut ev = self.ev.lock().unwrap_or_else(|p| p.into_inner());
        self.law.eval(t, x, &r, &[], &mut ev);
        let u: Vec<f64> = ev.stages[..n].iter().map(|s| s.u).collect();
        Ok(PyArray1::from_vec(py, u))
    }
}

/// task_ids() → the registered tasks' ids (`scenarios/tasks/tasks.toml`).
#[pyfunction]
pub fn task_ids() -> Vec<String> {
    flexarm::task::ids()
}

/// evaluate(controller, suite="paper-v1", out="results", label=None, recompute_baselines=False)
/// → list of dicts, one per row, best first: ranks `controller` (a Python controller with
/// step(t, x, refs), a built-in law's name or a [controller] table as a dict) on every task,
/// plant and seed of a benchmark suite (a published suite's name or a suite file) beside the
/// suite's baselines, as `flexarm evaluate` does, and writes
/// out/leaderboard-<suite>/leaderboard.md and leaderboard.csv. Each row: rank, controller,
/// baseline (bool), score (the mean episode return; higher is better), failures, and per
/// (task, plant) "<task>/<plant>/<metric>" for reward, rms_e1_deg, max_e1_after_deg,
/// alpha_residual_deg, tv_u_per_s, failures, escapes, violation_s. A Python controller runs
/// as a digital law at the tasks' 1 ms period, one deep copy per run.
#[pyfunction]
#[pyo3(signature = (controller, suite="paper-v1", out=std::path::PathBuf::from("results"), label=None, recompute_baselines=false))]
pub fn evaluate(
    py: Python<'_>,
    controller: &Bound<'_, PyAny>,
    suite: &str,
    out: std::path::PathBuf,
    label: Option<String>,
    recompute_baselines: bool,
) -> PyResult<Vec<Py<PyDict>>> {
    use flexarm::leaderboard::{self as lb, Contender, Law as LbLaw, Suite};
    let suite = if suite.ends_with(".toml") {
        Suite::from_file(std::path::Path::new(suite))
    } else {
        Suite::builtin(suite)
    }
    .map_err(err)?;
    let raised = Arc::new(Mutex::new(None));
    let (default_label, law) = match crate::law_of(Some(controller))? {
        crate::Law::Own => return Err(bad("controller: None is not a law")),
        crate::Law::Table(t) => {
            let kind = t
                .get("kind")
                .and_then(|k| k.as_str())
                .unwrap_or("controller")
                .to_string();
            (kind, LbLaw::Table(t))
        }
        crate::Law::Python(obj) => {
            let name = crate::py_name(py, &obj);
            let (n2, r2, obj) = (name.clone(), raised.clone(), Arc::new(obj));
            let user = flexarm::scenario::UserLaw::digital(move |sc| {
                crate::py_law_for_run(&obj, &n2, sc.n_stages(), &r2)
            });
            (name, LbLaw::User(user))
        }
    };
    let contender = Contender {
        label: label.unwrap_or(default_label),
        law,
    };
    let dir = out.join(format!("leaderboard-{}", suite.spec.name));
    let res =
        py.detach(|| lb::evaluate(&suite, &[contender], recompute_baselines, &dir, &|_, _| {}));
    crate::reraise(
        py,
        &raised,
        "its runs stopped; the leaderboard counts them as failures",
    )?;
    let (rows, _) = res.map_err(err)?;
    let text = lb::csv(&rows);
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    lines
        .map(|l| {
            let d = PyDict::new(py);
            for (k, v) in head.iter().zip(l.split(',')) {
                match *k {
                    "controller" => d.set_item(k, v)?,
                    "baseline" => d.set_item(k, v == "yes")?,
                    "rank" => d.set_item(k, v.parse::<u64>().unwrap_or(0))?,
                    _ => d.set_item(k, v.parse::<f64>().unwrap_or(f64::NAN))?,
                }
            }
            Ok(d.unbind())
        })
        .collect()
}
