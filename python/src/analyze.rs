//! `flexarm.analyze`: the linear analysis of a scenario's closed loop (`src/analysis/`,
//! `docs/ANALYSIS.md`), the same function as `flexarm analyze`.

use std::path::PathBuf;

use numpy::{Complex64, PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use flexarm::analysis::{analyze as rs_analyze, bands, Axis, BandRule, Form, Options, Vary};

use crate::{bad, err, Scenario};

/// analyze(scenario, vary=None, along=None, out=None) -> dict: the scenario's closed loop
/// (plant, law and the law's states) linearized at rest, as the continuous loop's ODE
/// (eigenvalues λ in 1/s, stable when Re λ < 0) and as the sampled loop's one-period map at
/// timing.period_s (eigenvalues μ, stable when |μ| < 1).
///
/// - vary: "FIELD=FROM..TO[:STEPS]" (as `flexarm analyze --vary`), or (field, values) with a
///   sequence of numbers: one linearization at rest per value.
/// - along: N frozen points along the reference (t = i·duration/N) instead of at rest.
/// - out: a folder to write eigenvalues.csv, locus.png and analysis.md into.
///
/// Returns a dict: "at" (the field's values, the frozen times, or [0.0] at rest), "continuous"
/// and "sampled" (complex arrays, one row per point, the least stable eigenvalue first),
/// "states" (the state names), "form" (the scenario's coupling, which decides), "stable",
/// "verdict" ("stable", "marginal": a mode within 1e-4 1/s of the boundary, or "unstable"),
/// "margin" (per point: max Re λ, or max |μ| − 1), "crossing" (the field value or time where the
/// margin first crosses zero, or None), "report" (analysis.md's text) and "notes" (what the
/// linear model leaves out).
#[pyfunction]
#[pyo3(signature = (scenario, vary=None, along=None, out=None))]
pub fn analyze<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    vary: Option<&Bound<'py, PyAny>>,
    along: Option<usize>,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let vary = match vary {
        None => None,
        Some(v) if v.is_instance_of::<PyString>() => {
            Some(Vary::parse(&v.extract::<String>()?).map_err(err)?)
        }
        Some(v) => {
            let (field, values): (String, Vec<f64>) = v.extract().map_err(|_| {
                bad("analyze(vary=...): give \"FIELD=FROM..TO[:STEPS]\" or (field, [values])")
            })?;
            if values.is_empty() || values.iter().any(|x| !x.is_finite()) {
                return Err(bad(format!(
                    "analyze(vary=('{field}', ...)): give at least one finite value"
                )));
            }
            Some(Vary { field, values })
        }
    };
    let sc = scenario.inner.clone();
    let opts = Options { vary, along };
    let a = py.detach(|| rs_analyze(&sc, &opts)).map_err(err)?;
    if let Some(dir) = &out {
        py.detach(|| a.write(dir)).map_err(err)?;
    }
    let rows = a.points.len();
    let m = a.points[0].continuous.len();
    let table = |f: Form| -> PyResult<Bound<'py, PyArray2<Complex64>>> {
        let flat: Vec<Complex64> = a
            .points
            .iter()
            .flat_map(|p| {
                p.modes(f)
                    .iter()
                    .map(|e| Complex64::new(e.value.re, e.value.im))
            })
            .collect();
        PyArray1::from_vec(py, flat).reshape([rows, m])
    };
    let d = PyDict::new(py);
    let at: Vec<f64> = a.points.iter().map(|p| p.at).collect();
    d.set_item("at", PyArray1::from_vec(py, at))?;
    d.set_item("continuous", table(Form::Continuous)?)?;
    d.set_item("sampled", table(Form::Sampled)?)?;
    d.set_item("states", a.states.clone())?;
    d.set_item("form", a.form.name())?;
    d.set_item("stable", a.stable())?;
    d.set_item("verdict", a.overall().name())?;
    let margin: Vec<f64> = a.points.iter().map(|p| p.margin(a.form)).collect();
    d.set_item("margin", PyArray1::from_vec(py, margin))?;
    d.set_item("crossing", a.first_crossing().map(|c| c.at))?;
    d.set_item(
        "axis",
        match &a.axis {
            Axis::Rest => "rest".to_string(),
            Axis::Field(f) => f.clone(),
            Axis::Time => "t_s".to_string(),
        },
    )?;
    d.set_item("report", a.markdown())?;
    d.set_item("notes", a.notes.clone())?;
    Ok(d)
}

/// stiffness_bands(scenario, delta=0.2, fill=0.5) -> dict: the bands a barrier law needs to
/// hold a ±delta error of every spring (`docs/NLINK.md` §3, the same rule as
/// `flexarm analyze --bands`), from the nominal model along the scenario's reference.
///
/// The rule keeps each loop's slope λ/ε of the scenario's law and makes λ at least the worst
/// perturbation D of its surface, so that D fills at most `fill` of the band: λ = max(λ°,
/// D (1 − fill)/fill), ε = λ/(λ°/ε°).
///
/// Returns per stage (numpy arrays, SI): "d2" (max |Δα̈|, rad/s²), "d1_spring" (max |Δÿ|,
/// rad/s²), "d1" (with the motor loop's error, rad/s²), "lambda1", "eps1", "lambda2", "eps2";
/// "g" (max ‖∂ÿ/∂α‖∞, 1/s²), "gains" (one dict for every stage, the largest of each, ready for
/// `scenario.set("controller.gains", ...)`), "linear_stable" (the rule presumes the loop is
/// stable at rest) and "report" (bands.md's text). Raises FlexarmError for a law without
/// bands or a delta outside (0, 1).
#[pyfunction]
#[pyo3(signature = (scenario, delta=0.2, fill=0.5))]
pub fn stiffness_bands<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    delta: f64,
    fill: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = scenario.inner.clone();
    let rule = BandRule {
        delta,
        fill,
        ..BandRule::default()
    };
    let b = py.detach(|| bands(&sc, &rule)).map_err(err)?;
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&flexarm::analysis::StageBands) -> f64| {
        PyArray1::from_vec(py, b.stages.iter().map(f).collect())
    };
    d.set_item("d2", col(&|s| s.d2))?;
    d.set_item("d1_spring", col(&|s| s.d1_spring))?;
    d.set_item("d1", col(&|s| s.d1))?;
    d.set_item("lambda1", col(&|s| s.gains.lambda1))?;
    d.set_item("eps1", col(&|s| s.gains.eps1))?;
    d.set_item("lambda2", col(&|s| s.gains.lambda2))?;
    d.set_item("eps2", col(&|s| s.gains.eps2))?;
    d.set_item("g", b.g)?;
    let e = b.envelope();
    let gains = PyDict::new(py);
    gains.set_item("lambda1", e.lambda1)?;
    gains.set_item("eps1", e.eps1)?;
    gains.set_item("lambda2", e.lambda2)?;
    gains.set_item("eps2", e.eps2)?;
    d.set_item("gains", gains)?;
    d.set_item("linear_stable", b.linear_stable)?;
    d.set_item("report", b.markdown())?;
    Ok(d)
}
