//! `flexarm._native`: the Python bindings of flexarm (PyO3). The pure-Python package `flexarm`
//! (`python/flexarm/__init__.py`) re-exports these names with their docstrings; units are SI
//! (s, rad, rad/s, V) except where a scenario field's name ends in `_deg`.
//!
//! Nothing here computes dynamics or control: every call goes to the same crate, loop,
//! sensors, saturation, metrics and writers as the `flexarm` command line.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use numpy::{PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use flexarm::control::DigitalController;
use flexarm::model::generate::{self, ArmInput, Plane, Preset};
use flexarm::model::{ArmDescription, Disturbance};
use flexarm::plant::{AnalyticChainPlant, AnalyticPlant, Plant as PlantTrait, RapierPlant};
use flexarm::reference::RefSample;
use flexarm::scenario::{PlantKind, Scenario as RsScenario};
use flexarm::Experiment;

mod analyze;
mod env;

pyo3::create_exception!(
    flexarm,
    FlexarmError,
    PyValueError,
    "A flexarm input error: the message names the file or argument, the field and the fix."
);

fn err(e: flexarm::Error) -> PyErr {
    FlexarmError::new_err(e.to_string())
}

fn bad(msg: impl Into<String>) -> PyErr {
    FlexarmError::new_err(msg.into())
}

fn plant_kind(name: &str) -> PyResult<PlantKind> {
    match name {
        "analytic" => Ok(PlantKind::Analytic),
        "rapier" => Ok(PlantKind::Rapier),
        other => Err(bad(format!(
            "plant '{other}': give \"analytic\" (the paper's model, or the articulated-body chain) or \"rapier\""
        ))),
    }
}

/// A Python value as a TOML value (bool, int, float, str, list or tuple, dict).
fn to_toml(v: &Bound<'_, PyAny>, what: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract()?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, val) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| bad(format!("{what}: table keys must be strings")))?;
            let sub = format!("{what}.{k}");
            t.insert(k, to_toml(&val, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let items: Vec<Bound<'_, PyAny>> = v.try_iter()?.collect::<PyResult<_>>()?;
        return items
            .iter()
            .enumerate()
            .map(|(i, x)| to_toml(x, &format!("{what}[{i}]")))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    // numpy scalars and arrays: a float, else a list.
    if let Ok(x) = v.extract::<f64>() {
        return Ok(toml::Value::Float(x));
    }
    if let Ok(list) = v.call_method0("tolist") {
        return to_toml(&list, what);
    }
    Err(bad(format!(
        "{what}: a {} cannot go into a scenario; give a bool, int, float, str, list or dict",
        v.get_type().name()?
    )))
}

/// A JSON value (a metric) as a Python object.
fn json_to_py(py: Python<'_>, v: &serde_json::Value) -> PyResult<Py<PyAny>> {
    Ok(match v {
        serde_json::Value::Null => py.None(),
        serde_json::Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any().unbind(),
        serde_json::Value::Number(n) => match n.as_i64() {
            Some(i) if n.is_i64() => i.into_pyobject(py)?.into_any().unbind(),
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN))
                .into_any()
                .unbind(),
        },
        serde_json::Value::String(s) => PyString::new(py, s).into_any().unbind(),
        other => PyString::new(py, &other.to_string()).into_any().unbind(),
    })
}

/// A scenario: a TOML file or a built-in one, resolved (every default filled, every field
/// checked). Units: SI, degrees where a field's name ends in `_deg`.
#[pyclass(module = "flexarm", name = "Scenario")]
#[derive(Clone)]
struct Scenario {
    inner: RsScenario,
}

#[pymethods]
impl Scenario {
    /// Scenario.load(path): reads and resolves a scenario file (TOML). Relative paths inside
    /// it (plant.urdf) are relative to the file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        RsScenario::from_file(&path)
            .map(|inner| Scenario { inner })
            .map_err(err)
    }

    /// Scenario.builtin(name): a scenario shipped inside the package ("paper_sine",
    /// "paper_square", "lqr_sine", "hardware/rig_1khz_sine", "nlink/track_sine_2dsfl", …;
    /// Scenario.builtin_names() lists them).
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        RsScenario::builtin(name)
            .map(|inner| Scenario { inner })
            .map_err(err)
    }

    /// The names Scenario.builtin accepts.
    #[staticmethod]
    fn builtin_names() -> Vec<String> {
        RsScenario::builtin_names()
    }

    /// scenario.set(path, value): sets a field by its dotted path, as in sweep files
    /// ("timing.period_s", "plant.initial_state_deg[0]", "controller" = a dict table), checks
    /// it with the same schema and resolver as a file, and returns the scenario (changed in
    /// place).
    fn set<'py>(
        mut slf: PyRefMut<'py, Self>,
        path: &str,
        value: &Bound<'py, PyAny>,
    ) -> PyResult<PyRefMut<'py, Self>> {
        let v = to_toml(value, path)?;
        slf.inner = slf.inner.set(path, v).map_err(err)?;
        Ok(slf)
    }

    /// The resolved scenario as TOML (every default written out): what a run saves as its
    /// scenario.toml.
    fn to_toml(&self) -> String {
        self.inner.resolved_toml()
    }

    /// The scenario's name (it names the output folder).
    #[getter]
    fn name(&self) -> String {
        self.inner.spec.name.clone()
    }

    /// The built-in LQR's gain K (V/rad, V s/rad on [y, ẏ, θ, θ̇]) for a scenario whose law is
    /// `kind = "lqr"`: the crate's own CARE solution (Newton–Kleinman) on the nominal model
    /// with the scenario's weights, as its runs use it.
    fn lqr_gain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let flexarm::scenario::ControllerSpec::Lqr(c) = &self.inner.spec.controller else {
            return Err(bad(format!(
                "lqr_gain(): scenario '{}' has no kind = \"lqr\" controller; set(\"controller\", \"lqr\") first",
                self.inner.spec.name
            )));
        };
        if self.inner.n_stages() != 1 {
            return Err(bad("lqr_gain(): the LQR is a single-stage (SRV02) law"));
        }
        let nominal = self.inner.nominal_params().coefficients();
        let lqr = flexarm::control::Lqr::new(c.weights, nominal, c.feedforward)
            .map_err(|e| bad(format!("controller.weights: {e}")))?;
        Ok(PyArray1::from_slice(py, lqr.gain().as_slice()))
    }

    /// The number of stages N of its arm.
    #[getter]
    fn n_stages(&self) -> usize {
        self.inner.n_stages()
    }

    /// The plant it runs on: "analytic" or "rapier".
    #[getter]
    fn plant(&self) -> &'static str {
        self.inner.plant_name()
    }

    /// The simulated arm (the URDF's, with the scenario's stiffness scale, payload, tilt).
    #[getter]
    fn true_arm(&self) -> Arm {
        Arm {
            desc: self.inner.true_arm(),
            urdf: None,
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario('{}', plant='{}', n_stages={}, period_s={}, duration_s={})",
            self.inner.spec.name,
            self.inner.plant_name(),
            self.inner.n_stages(),
            self.inner.spec.timing.period_s,
            self.inner.spec.timing.duration_s
        )
    }
}

/// A Python object with `step(t, x, refs)` (and optionally `reset(t0, x, refs)`) as a
/// digital law. The first exception it raises is kept for the caller.
struct PyLaw {
    obj: Py<PyAny>,
    name: String,
    n: usize,
    raised: Arc<Mutex<Option<PyErr>>>,
}

impl PyLaw {
    fn args<'py>(
        py: Python<'py>,
        t: f64,
        x: &[f64],
        r: &[RefSample],
    ) -> PyResult<(f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>)> {
        let rows: Vec<Vec<f64>> = r
            .iter()
            .map(|s| vec![s.xd, s.xd_dot, s.xd_ddot, s.xd_dddot, s.xd_ddddot])
            .collect();
        let refs = PyArray2::from_vec2(py, &rows).map_err(|e| bad(e.to_string()))?;
        Ok((t, PyArray1::from_slice(py, x), refs))
    }

    fn keep(&self, e: PyErr) -> String {
        let msg = Python::attach(|py| {
            let name = e
                .get_type(py)
                .name()
                .map(|n| n.to_string())
                .unwrap_or_default();
            format!("{name}: {}", e.value(py))
        });
        let mut slot = self.raised.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = Some(e);
        }
        msg
    }
}

impl DigitalController for PyLaw {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn n_stages(&self) -> usize {
        self.n
    }
    fn reset(&mut self, t0: f64, x: &[f64], r: &[RefSample]) -> Result<(), String> {
        let res = Python::attach(|py| -> PyResult<()> {
            let obj = self.obj.bind(py);
            if obj.hasattr("reset")? {
                obj.call_method1("reset", Self::args(py, t0, x, r)?)?;
            }
            Ok(())
        });
        res.map_err(|e| self.keep(e))
    }
    fn step(&mut self, t: f64, x: &[f64], r: &[RefSample], u: &mut [f64]) -> Result<(), String> {
        let n = self.n;
        let res = Python::attach(|py| -> PyResult<()> {
            let ret = self
                .obj
                .bind(py)
                .call_method1("step", Self::args(py, t, x, r)?)?;
            if let Ok(v) = ret.extract::<f64>() {
                if n == 1 && !ret.is_instance_of::<PyString>() {
                    u[0] = v;
                    return Ok(());
                }
            }
            let values: Vec<f64> = match ret.extract::<Vec<f64>>() {
                Ok(v) => v,
                Err(_) => match ret.extract::<PyReadonlyArray1<f64>>() {
                    Ok(a) => a.as_slice()?.to_vec(),
                    Err(_) => {
                        return Err(bad(format!(
                            "step() returned a {}: return a float{} (the input, V)",
                            ret.get_type().name()?,
                            if n == 1 {
                                ""
                            } else {
                                " or an array of one float per stage"
                            }
                        )))
                    }
                },
            };
            if values.len() != n {
                return Err(bad(format!(
                    "step() returned {} value(s) for a {n}-stage arm: return one per stage",
                    values.len()
                )));
            }
            u.copy_from_slice(&values);
            Ok(())
        });
        res.map_err(|e| self.keep(e))
    }
}

/// What `controller=` may be: None, a Python law, a built-in kind's name or a table.
enum Law {
    Own,
    Table(toml::Value),
    Python(Py<PyAny>),
}

fn law_of(c: Option<&Bound<'_, PyAny>>) -> PyResult<Law> {
    let Some(c) = c.filter(|c| !c.is_none()) else {
        return Ok(Law::Own);
    };
    if let Ok(kind) = c.extract::<String>() {
        let mut t = toml::Table::new();
        t.insert("kind".into(), toml::Value::String(kind));
        return Ok(Law::Table(toml::Value::Table(t)));
    }
    if c.is_instance_of::<PyDict>() {
        return Ok(Law::Table(to_toml(c, "controller")?));
    }
    if c.hasattr("step")? {
        return Ok(Law::Python(c.clone().unbind()));
    }
    Err(bad(format!(
        "controller: a {} has no step(t, x, refs) method; give an object with one, a built-in law's name (\"lqr\") or a [controller] table as a dict",
        c.get_type().name()?
    )))
}

/// The scenario `sc` on `plant` with the table law applied.
fn prepared(sc: &RsScenario, plant: Option<&str>, law: &Law) -> PyResult<RsScenario> {
    let mut s = match plant {
        Some(p) => sc.with_plant(plant_kind(p)?).map_err(err)?,
        None => sc.clone(),
    };
    if let Law::Table(t) = law {
        s = s.set("controller", t.clone()).map_err(err)?;
    }
    Ok(s)
}

/// One run's result: its metrics, trajectory and how it ended.
#[pyclass(module = "flexarm", name = "RunResult")]
struct RunResult {
    outcome: flexarm::Outcome,
}

#[pymethods]
impl RunResult {
    /// The metrics.json entries as a dict (key → value; SI or the unit in the key's name).
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.outcome.metrics() {
            d.set_item(k, json_to_py(py, &v)?)?;
        }
        Ok(d)
    }

    /// The trajectory.csv columns as a dict: column name → numpy array (SI units; the
    /// sliding variables only for a law that has them).
    #[getter]
    fn trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (k, v) in self.outcome.trajectory() {
            d.set_item(k, PyArray1::from_vec(py, v))?;
        }
        Ok(d)
    }

    /// Whether the run reached timing.duration_s.
    #[getter]
    fn completed(&self) -> bool {
        self.outcome.completed()
    }

    /// Why the run stopped early (None when it completed).
    #[getter]
    fn stop_reason(&self) -> Option<String> {
        self.outcome.stop_reason()
    }

    /// write(folder, plots=False): writes the folder `flexarm run` writes (scenario.toml,
    /// trajectory.csv, metrics.json, plots), replacing it whole; returns the files' paths.
    #[pyo3(signature = (folder, plots=false))]
    fn write(&self, py: Python<'_>, folder: PathBuf, plots: bool) -> PyResult<Vec<String>> {
        let files = py
            .detach(|| self.outcome.write(&folder, plots))
            .map_err(err)?;
        Ok(files.iter().map(|f| f.display().to_string()).collect())
    }

    /// animate(path): draws the arm moving into the GIF `path` (what `flexarm run --animate`
    /// writes as arm.gif: 25 frames per second, at most 30 s); returns the path.
    fn animate(&self, py: Python<'_>, path: PathBuf) -> PyResult<String> {
        let a = py.detach(|| self.outcome.animate(&path)).map_err(err)?;
        Ok(a.path.display().to_string())
    }

    fn __repr__(&self) -> String {
        format!(
            "RunResult(scenario='{}', controller='{}', completed={})",
            self.outcome.scenario.spec.name,
            self.outcome.output.controller,
            if self.outcome.completed() {
                "True"
            } else {
                "False"
            }
        )
    }
}

/// run(scenario, plant=None, controller=None, out=None, plots=False) → RunResult
///
/// Runs `scenario` once and returns its metrics and trajectory.
/// - plant: None (the scenario's own), "analytic" or "rapier".
/// - controller: None (the scenario's [controller]), a built-in law's name ("lqr",
///   "barrier_ismc", …), a [controller] table as a dict, or a Python object with
///   step(t, x, refs) → u (V: a float, or one per stage) and optionally reset(t0, x, refs).
///   x is the measured state [y1, ẏ1, θ1, θ̇1, …] (rad, rad/s, after the scenario's sensor
///   models), refs an (N, 5) array [xd, ẋd, ẍd, x⃛d, x⁗d] (rad, rad/s, …). A Python
///   controller is stepped once per sample in the sampled coupling (timing.period_s).
/// - out: a folder to write what `flexarm run` writes (scenario.toml, trajectory.csv,
///   metrics.json; the plots when plots=True).
///
/// Raises FlexarmError on bad input; an exception raised by the controller stops the run and
/// is the FlexarmError's __cause__. A non-finite u stops the run (completed is False,
/// stop_reason gives the time).
#[pyfunction]
#[pyo3(signature = (scenario, plant=None, controller=None, out=None, plots=false))]
fn run(
    py: Python<'_>,
    scenario: &Scenario,
    plant: Option<&str>,
    controller: Option<&Bound<'_, PyAny>>,
    out: Option<PathBuf>,
    plots: bool,
) -> PyResult<RunResult> {
    let law = law_of(controller)?;
    let sc = prepared(&scenario.inner, plant, &law)?;
    let raised = Arc::new(Mutex::new(None));
    let mut exp = Experiment::new(sc);
    if let Law::Python(obj) = law {
        let name = py_name(py, &obj);
        exp = exp.with_digital(PyLaw {
            obj,
            name,
            n: scenario.inner.n_stages(),
            raised: raised.clone(),
        });
    }
    let outcome = py.detach(|| exp.run()).map_err(err)?;
    let stop = outcome
        .stop_reason()
        .unwrap_or_else(|| "the run".to_string());
    reraise(py, &raised, &stop)?;
    if let Some(dir) = out {
        py.detach(|| outcome.write(&dir, plots)).map_err(err)?;
    }
    Ok(RunResult { outcome })
}

/// A Python controller as one run's law: a deep copy of `obj` (so that runs in parallel never
/// share its state), named as `run` names it.
fn py_law_for_run(
    obj: &Py<PyAny>,
    name: &str,
    n: usize,
    raised: &Arc<Mutex<Option<PyErr>>>,
) -> flexarm::Result<PyLaw> {
    let copy = Python::attach(|py| -> PyResult<Py<PyAny>> {
        let copy = py.import("copy")?.call_method1("deepcopy", (obj.bind(py),))?;
        Ok(copy.unbind())
    })
    .map_err(|e| flexarm::Error::Usage(format!("controller '{name}': copy.deepcopy failed ({e}); a controller must be copyable so that each run gets its own")))?;
    Ok(PyLaw {
        obj: copy,
        name: name.to_string(),
        n,
        raised: raised.clone(),
    })
}

/// The name a Python controller carries in reports: its `name` attribute, else its class's.
fn py_name(py: Python<'_>, obj: &Py<PyAny>) -> String {
    let o = obj.bind(py);
    o.getattr("name")
        .and_then(|n| n.extract::<String>())
        .unwrap_or_else(|_| {
            o.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "python".into())
        })
}

/// The first exception a Python controller raised, as the cause of a FlexarmError.
fn reraise(py: Python<'_>, raised: &Arc<Mutex<Option<PyErr>>>, what: &str) -> PyResult<()> {
    match raised.lock().unwrap_or_else(|p| p.into_inner()).take() {
        None => Ok(()),
        Some(e) => {
            let wrapped = FlexarmError::new_err(format!("the controller raised; {what}"));
            wrapped.set_cause(py, Some(e));
            Err(wrapped)
        }
    }
}

/// compare(scenarios, controllers, plants=("analytic",), out="results", plots=True) → list of
/// dicts: every controller on every scenario and plant, the report `flexarm compare` writes
/// (out/compare/report.md), and its metrics table (one dict per run: scenario, plant,
/// controller, then the metrics). `controllers` maps a label to a Python controller, a
/// built-in law's name ("lqr") or a [controller] table as a dict. Runs go in parallel; each
/// gets its own copy (copy.deepcopy) of a Python controller.
#[pyfunction]
#[pyo3(signature = (scenarios, controllers, plants=vec!["analytic".to_string()], out=PathBuf::from("results"), plots=true))]
fn compare(
    py: Python<'_>,
    scenarios: Vec<PyRef<'_, Scenario>>,
    controllers: &Bound<'_, PyDict>,
    plants: Vec<String>,
    out: PathBuf,
    plots: bool,
) -> PyResult<Vec<Py<PyDict>>> {
    use flexarm::compare::{CompareOptions, CompareSet, UserLaw};
    if scenarios.is_empty() {
        return Err(bad("scenarios: give at least one flexarm.Scenario"));
    }
    let scs: Vec<RsScenario> = scenarios.iter().map(|s| s.inner.clone()).collect();
    let mut specs = Vec::new();
    let mut users = Vec::new();
    for (label, c) in controllers.iter() {
        let label: String = label
            .extract()
            .map_err(|_| bad("controllers: keys are labels (str)"))?;
        match law_of(Some(&c))? {
            Law::Own => return Err(bad(format!("controllers['{label}']: None is not a law"))),
            Law::Table(t) => {
                let spec = t.try_into().map_err(|e: toml::de::Error| {
                    bad(format!("controllers['{label}']: {}", e.message().trim()))
                })?;
                specs.push((Some(label), spec));
            }
            Law::Python(obj) => users.push((label, obj)),
        }
    }
    let kinds = plants
        .iter()
        .map(|p| plant_kind(p))
        .collect::<PyResult<Vec<_>>>()?;
    if specs.is_empty() {
        return Err(bad("compare: give at least one built-in law beside the Python controllers (e.g. \"barrier_ismc\" or \"lqr\"): the report compares against the baselines"));
    }
    let raised = Arc::new(Mutex::new(None));
    let mut set = CompareSet::new("python", specs, scs).map_err(err)?;
    for (label, obj) in users {
        let name = label.clone();
        let raised = raised.clone();
        let obj = Arc::new(obj);
        set = set
            .with_user_law(
                &label,
                UserLaw::digital(move |sc| py_law_for_run(&obj, &name, sc.n_stages(), &raised)),
            )
            .map_err(err)?;
    }
    let opts = CompareOptions {
        plants: kinds,
        duration: None,
        progress: false,
        plots,
    };
    let (results, _files) = py
        .detach(|| flexarm::compare::compare(&set, &out, &opts))
        .map_err(err)?;
    reraise(py, &raised, "its runs stopped; the report marks them")?;
    results
        .iter()
        .map(|r| {
            let d = PyDict::new(py);
            d.set_item("scenario", &r.planned.scenario)?;
            d.set_item("plant", r.planned.plant)?;
            d.set_item("controller", &set.controllers[r.planned.controller].label)?;
            d.set_item("completed", r.output.stopped.is_none())?;
            d.set_item(
                "stop_reason",
                r.output.stopped.as_ref().map(|e| e.to_string()),
            )?;
            for (k, v) in r.entries() {
                d.set_item(k, json_to_py(py, &v)?)?;
            }
            Ok(d.unbind())
        })
        .collect()
}

/// rollout(scenarios, controller=None, plant=None, threads=None) → list of RunResult: many
/// runs in parallel in Rust with the interpreter released (a Python controller is copied per
/// run with copy.deepcopy and takes the interpreter for each of its steps). The results are
/// those of running the scenarios one by one, in their order, whatever `threads` (default:
/// one per core).
#[pyfunction]
#[pyo3(signature = (scenarios, controller=None, plant=None, threads=None))]
fn rollout(
    py: Python<'_>,
    scenarios: Vec<PyRef<'_, Scenario>>,
    controller: Option<&Bound<'_, PyAny>>,
    plant: Option<&str>,
    threads: Option<usize>,
) -> PyResult<Vec<RunResult>> {
    use rayon::prelude::*;
    let law = law_of(controller)?;
    let scs = scenarios
        .iter()
        .map(|s| prepared(&s.inner, plant, &law))
        .collect::<PyResult<Vec<_>>>()?;
    let py_obj = match &law {
        Law::Python(o) => Some((Arc::new(o.clone_ref(py)), py_name(py, o))),
        _ => None,
    };
    let raised = Arc::new(Mutex::new(None));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| bad(format!("threads: {e}")))?;
    let outcomes = py.detach(|| {
        pool.install(|| {
            scs.into_par_iter()
                .map(|sc| {
                    let n = sc.n_stages();
                    let mut exp = Experiment::new(sc);
                    if let Some((obj, name)) = &py_obj {
                        exp = exp.with_digital(py_law_for_run(obj, name, n, &raised)?);
                    }
                    exp.run()
                })
                .collect::<flexarm::Result<Vec<_>>>()
        })
    });
    let outcomes = outcomes.map_err(err)?;
    reraise(py, &raised, "the runs it stopped say where")?;
    Ok(outcomes
        .into_iter()
        .map(|outcome| RunResult { outcome })
        .collect())
}

/// sweep(file, laws=None, out="results", plots=False, threads=None, resume=False) → the
/// results folder: runs a sweep file as `flexarm sweep` does (results.csv, summary.md, plots)
/// and returns out/<sweep name>. resume=True continues an interrupted run of the same file
/// from the rows it wrote (`flexarm sweep --resume`; docs/SWEEPS.md). `laws` maps a name to a
/// Python controller that the sweep's controller tables name with
/// `{ kind = "user", name = "…" }`; each case gets its own copy (copy.deepcopy).
#[pyfunction]
#[pyo3(signature = (file, laws=None, out=PathBuf::from("results"), plots=false, threads=None, resume=false))]
fn sweep(
    py: Python<'_>,
    file: PathBuf,
    laws: Option<&Bound<'_, PyDict>>,
    out: PathBuf,
    plots: bool,
    threads: Option<usize>,
    resume: bool,
) -> PyResult<String> {
    use flexarm::scenario::{ArmCache, ResolveOptions, UserLaw};
    use flexarm::sweep::{self, Sweep, SweepOptions};
    let raised = Arc::new(Mutex::new(None));
    let mut arms = ArmCache::new(ResolveOptions::default()).map_err(err)?;
    if let Some(laws) = laws {
        for (name, obj) in laws.iter() {
            let name: String = name
                .extract()
                .map_err(|_| bad("laws: keys are the names the sweep's tables use (str)"))?;
            let Law::Python(obj) = law_of(Some(&obj))? else {
                return Err(bad(format!("laws['{name}']: give a Python controller (an object with step(t, x, refs)); built-in laws are named by kind in the sweep file")));
            };
            let (label, raised, obj) = (name.clone(), raised.clone(), Arc::new(obj));
            arms = arms.with_law(
                &name,
                UserLaw::digital(move |sc| py_law_for_run(&obj, &label, sc.n_stages(), &raised)),
            );
        }
    }
    let arms = Arc::new(arms);
    let opts = SweepOptions {
        progress: false,
        plots,
        resume,
        ..Default::default()
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| bad(format!("threads: {e}")))?;
    // Detached from the interpreter from the start: checking the sweep resolves its cases on
    // worker threads, and a Python law's copy there needs to attach.
    let name = py
        .detach(|| {
            pool.install(|| -> flexarm::Result<String> {
                let sw = Sweep::from_file_in(&file, &arms)?;
                sweep::run::run(&sw, &out, &opts)?;
                Ok(sw.spec.name.clone())
            })
        })
        .map_err(err)?;
    reraise(
        py,
        &raised,
        "the cases it stopped are rows with status 'stopped' in results.csv",
    )?;
    Ok(out.join(name).display().to_string())
}

/// An arm description: a URDF with flexarm's extension (stages, motors, springs).
#[pyclass(module = "flexarm", name = "Arm")]
#[derive(Clone)]
struct Arm {
    desc: ArmDescription,
    /// The URDF text it came from (None for a scenario's true arm).
    urdf: Option<String>,
}

#[pymethods]
impl Arm {
    /// Arm.from_urdf(path): loads a URDF file.
    #[staticmethod]
    fn from_urdf(path: PathBuf) -> PyResult<Self> {
        let text =
            std::fs::read_to_string(&path).map_err(|e| bad(format!("{}: {e}", path.display())))?;
        let desc = ArmDescription::from_file(&path).map_err(err)?;
        Ok(Arm {
            desc,
            urdf: Some(text),
        })
    }

    /// Arm.preset(name, stages=None, plane=None): "srv02" (the paper's SRV02, N = 1),
    /// "quanser_2dsfl" (Quanser's 2-DOF serial flexible link, N = 2) or "chain" (`stages`
    /// SRV02 stages, plane "horizontal" or "vertical").
    #[staticmethod]
    #[pyo3(signature = (name, stages=None, plane=None))]
    fn preset(name: &str, stages: Option<usize>, plane: Option<&str>) -> PyResult<Self> {
        let plane = match plane {
            None | Some("horizontal") => Plane::Horizontal,
            Some("vertical") => Plane::Vertical,
            Some(p) => {
                return Err(bad(format!(
                    "plane '{p}': give \"horizontal\" or \"vertical\""
                )))
            }
        };
        let p = match (name, stages) {
            ("srv02", None) => Preset::Srv02,
            ("quanser_2dsfl", None) => Preset::Quanser2dsfl,
            ("chain", Some(n)) => Preset::Chain { stages: n, plane },
            ("chain", None) => return Err(bad("preset 'chain': give stages=N (1 … 64)")),
            ("srv02" | "quanser_2dsfl", Some(_)) => {
                return Err(bad(format!(
                    "preset '{name}' has a fixed stage count; stages= is for \"chain\""
                )))
            }
            (other, _) => {
                return Err(bad(format!(
                    "preset '{other}': give \"srv02\", \"quanser_2dsfl\" or \"chain\""
                )))
            }
        };
        let text = generate::render(&ArmInput::Preset(p), false).map_err(err)?;
        let desc = ArmDescription::from_urdf_str(&text, name).map_err(err)?;
        Ok(Arm {
            desc,
            urdf: Some(text),
        })
    }

    /// The number of stages N.
    #[getter]
    fn n_stages(&self) -> usize {
        self.desc.n_stages()
    }

    /// The URDF text (for a file or a preset).
    fn to_urdf(&self) -> PyResult<String> {
        self.urdf
            .clone()
            .ok_or_else(|| bad("this arm was derived from a scenario and has no URDF of its own; use the scenario's plant.urdf"))
    }

    fn __repr__(&self) -> String {
        format!("Arm(n_stages={})", self.desc.n_stages())
    }
}

/// The analytic plant of an arm: the paper's 4-state model when it is exact, else the
/// articulated-body chain.
enum Analytic {
    Four(AnalyticPlant),
    Chain(AnalyticChainPlant),
}

/// Plant(arm, kind="analytic", substeps=1): an arm's plant stepped from Python.
///
/// kind "analytic": the paper's 4-state model where it is exact (the SRV02), else the
/// articulated-body chain; RK4 with `substeps` steps per advance. kind "rapier": the rapier
/// multibody with its default options. At rest, without a disturbance. State
/// [y1, ẏ1, θ1, θ̇1, …] (rad, rad/s), input one voltage per stage (V).
#[pyclass(module = "flexarm", name = "Plant")]
struct Plant {
    plant: Mutex<Box<dyn PlantTrait>>,
    /// The analytic plant again, for derivative() (None on rapier).
    analytic: Option<Mutex<Analytic>>,
    n: usize,
}

fn analytic_of(arm: &ArmDescription, substeps: u32) -> PyResult<Analytic> {
    use flexarm::scenario::factory::AnalyticModel;
    let n = arm.n_stages();
    Ok(match AnalyticModel::for_arm(arm) {
        AnalyticModel::FourState => {
            let p = arm.stages[0].lumped();
            Analytic::Four(
                AnalyticPlant::new(p.coefficients(), Disturbance::NONE, substeps)
                    .with_coulomb(arm.stages[0].coulomb, p.jeq),
            )
        }
        AnalyticModel::Chain => {
            let model = Arc::new(flexarm::dynamics::ChainModel::new(arm).map_err(err)?);
            Analytic::Chain(
                AnalyticChainPlant::new(model, vec![Disturbance::NONE; n], substeps)
                    .map_err(err)?,
            )
        }
    })
}

/// ẋ = f(t, x, u) of the analytic plant `a`.
fn derivative_of(a: &mut Analytic, t: f64, x: &[f64], u: &[f64]) -> Vec<f64> {
    match a {
        Analytic::Four(p) => {
            let s = flexarm::model::State::from_column_slice(x);
            p.derivative(t, &s, u[0]).as_slice().to_vec()
        }
        Analytic::Chain(p) => {
            let mut dx = vec![0.0; x.len()];
            p.derivative(t, x, u, &mut dx);
            dx
        }
    }
}

/// The input u as one float per stage (V): a float for one stage, else a sequence of `n`
/// finite floats.
fn inputs(u: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    let u: Vec<f64> = match u.extract::<f64>() {
        Ok(v) => vec![v],
        Err(_) => u
            .extract::<Vec<f64>>()
            .map_err(|_| bad("u: give a float or one float per stage (V)"))?,
    };
    finite("u", &u, n)?;
    Ok(u)
}

fn finite(name: &str, v: &[f64], len: usize) -> PyResult<()> {
    if v.len() != len {
        return Err(bad(format!("{name}: {} values given, {len} expected (4 per stage: y, ẏ, θ, θ̇ for x; one per stage for u)", v.len())));
    }
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(bad(format!(
            "{name}[{i}] = {}: must be a finite number",
            v[i]
        )));
    }
    Ok(())
}

#[pymethods]
impl Plant {
    /// Plant(arm, kind="analytic", substeps=1): the arm's analytic model (RK4, `substeps`
    /// steps per advance) or its rapier multibody (default options), at rest, without a
    /// disturbance.
    #[new]
    #[pyo3(signature = (arm, kind="analytic", substeps=1))]
    fn new(arm: &Arm, kind: &str, substeps: u32) -> PyResult<Self> {
        if substeps == 0 {
            return Err(bad("substeps: must be ≥ 1"));
        }
        let n = arm.desc.n_stages();
        let (plant, analytic): (Box<dyn PlantTrait>, _) = match plant_kind(kind)? {
            PlantKind::Analytic => match analytic_of(&arm.desc, substeps)? {
                Analytic::Four(p) => (Box::new(p.clone()), Some(Mutex::new(Analytic::Four(p)))),
                Analytic::Chain(p) => (Box::new(p.clone()), Some(Mutex::new(Analytic::Chain(p)))),
            },
            PlantKind::Rapier => (
                Box::new(
                    RapierPlant::new(&arm.desc, &vec![Disturbance::NONE; n], Default::default())
                        .map_err(err)?,
                ),
                None,
            ),
        };
        Ok(Plant {
            plant: Mutex::new(plant),
            analytic,
            n,
        })
    }

    /// reset(x0): sets the state, x0 = [y1, ẏ1, θ1, θ̇1, y2, …] (rad, rad/s; 4 per stage).
    fn reset(&self, x0: PyReadonlyArray1<'_, f64>) -> PyResult<()> {
        let x = x0.as_slice()?;
        finite("x0", x, 4 * self.n)?;
        self.plant
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .reset(x)
            .map_err(err)
    }

    /// advance(t0, dt, u): integrates over [t0, t0 + dt] (s) with the input u held (V per
    /// stage; a float for one stage).
    fn advance(&self, t0: f64, dt: f64, u: &Bound<'_, PyAny>) -> PyResult<()> {
        let u = inputs(u, self.n)?;
        if !(t0.is_finite() && dt.is_finite() && dt > 0.0) {
            return Err(bad(format!(
                "t0 = {t0}, dt = {dt}: t0 must be finite and dt > 0 (s)"
            )));
        }
        self.plant
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .advance(t0, dt, &u)
            .map_err(err)
    }

    /// The state (a numpy copy): [y1, ẏ1, θ1, θ̇1, …] (rad, rad/s).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let p = self.plant.lock().unwrap_or_else(|p| p.into_inner());
        PyArray1::from_slice(py, p.state())
    }

    /// derivative(t, x, u): ẋ = f(t, x, u) of the analytic plant (rad/s, rad/s²), e.g. for
    /// linearization by finite differences. Not defined for rapier.
    fn derivative<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        x: PyReadonlyArray1<'_, f64>,
        u: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let Some(a) = &self.analytic else {
            return Err(bad("derivative(): defined for the analytic plant only (rapier integrates its own multibody)"));
        };
        let x = x.as_slice()?;
        finite("x", x, 4 * self.n)?;
        let u = inputs(u, self.n)?;
        let mut a = a.lock().unwrap_or_else(|p| p.into_inner());
        Ok(PyArray1::from_vec(py, derivative_of(&mut a, t, x, &u)))
    }
}

/// linearize(arm, x=None, u=None) → (A, B, C, D): the analytic model about (x, u) (rest by
/// default). State [y1, ẏ1, θ1, θ̇1, …], input one voltage per stage, output the full state
/// (C = I, D = 0). The 4-state SRV02 model is affine, so its A and B are exact (paper Eq. 9);
/// the chain's are central differences of its derivative (step 1e-6 in rad, rad/s and V).
#[pyfunction]
#[pyo3(signature = (arm, x=None, u=None))]
fn linearize<'py>(
    py: Python<'py>,
    arm: &Arm,
    x: Option<PyReadonlyArray1<'_, f64>>,
    u: Option<PyReadonlyArray1<'_, f64>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let n = arm.desc.n_stages();
    let nx = 4 * n;
    let x0 = match &x {
        Some(x) => x.as_slice()?.to_vec(),
        None => vec![0.0; nx],
    };
    let u0 = match &u {
        Some(u) => u.as_slice()?.to_vec(),
        None => vec![0.0; n],
    };
    finite("x", &x0, nx)?;
    finite("u", &u0, n)?;
    let mut plant = analytic_of(&arm.desc, 1)?;
    let affine = matches!(plant, Analytic::Four(_)) && !arm.desc.stages[0].coulomb.is_active();
    let mut f = |x: &[f64], u: &[f64]| derivative_of(&mut plant, 0.0, x, u);
    let mut a = vec![vec![0.0; nx]; nx];
    let mut b = vec![vec![0.0; n]; nx];
    let f0 = f(&x0, &u0);
    let h = 1e-6;
    for j in 0..nx + n {
        let (mut xp, mut up) = (x0.clone(), u0.clone());
        let (mut xm, mut um) = (x0.clone(), u0.clone());
        let col: Vec<f64> = if affine {
            // f(x0 + e_j) − f(x0): exact up to round-off for an affine f.
            if j < nx {
                xp[j] += 1.0
            } else {
                up[j - nx] += 1.0
            }
            f(&xp, &up).iter().zip(&f0).map(|(p, q)| p - q).collect()
        } else {
            if j < nx {
                xp[j] += h;
                xm[j] -= h;
            } else {
                up[j - nx] += h;
                um[j - nx] -= h;
            }
            let (fp, fm) = (f(&xp, &up), f(&xm, &um));
            fp.iter()
                .zip(&fm)
                .map(|(p, q)| (p - q) / (2.0 * h))
                .collect()
        };
        for i in 0..nx {
            if j < nx {
                a[i][j] = col[i];
            } else {
                b[i][j - nx] = col[i];
            }
        }
    }
    let c: Vec<Vec<f64>> = (0..nx)
        .map(|i| (0..nx).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
        .collect();
    let d = vec![vec![0.0; n]; nx];
    let arr = |m: &Vec<Vec<f64>>| PyArray2::from_vec2(py, m).map_err(|e| bad(e.to_string()));
    PyTuple::new(py, [arr(&a)?, arr(&b)?, arr(&c)?, arr(&d)?])
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FlexarmError", m.py().get_type::<FlexarmError>())?;
    m.add_class::<Scenario>()?;
    m.add_class::<RunResult>()?;
    m.add_class::<Arm>()?;
    m.add_class::<Plant>()?;
    m.add_class::<env::Episodes>()?;
    m.add_class::<env::BuiltinLaw>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(analyze::analyze, m)?)?;
    m.add_function(wrap_pyfunction!(analyze::stiffness_bands, m)?)?;
    m.add_function(wrap_pyfunction!(compare, m)?)?;
    m.add_function(wrap_pyfunction!(rollout, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(env::task_ids, m)?)?;
    m.add_function(wrap_pyfunction!(env::evaluate, m)?)?;
    Ok(())
}
