//! Learning from demonstration: `tasl.learn`, the `Model` it gives (save, load, generate,
//! hand to a task) and `tasl.eval`, the force-imitation metrics.

use crate::errors;
use crate::values::describe;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tasl::lfd::model::{LearnedModel, PositionTarget, GROUPS};
use tasl::lfd::{
    learn as learn_model, load_demonstrations, Demonstration, LatentChoice, LearnOptions,
    PreprocessOptions, ScalingMode,
};
use tasl::metrics::{
    bootstrap_wasserstein1, wasserstein1, BootstrapSettings, Episode, SignalChoice, WeightedSample,
};

/// A learned traPPCA model: the signals of the demonstrations as functions of the degree of
/// advancement ξ and a latent vector χ.
#[pyclass(frozen, module = "tasl")]
pub struct Model {
    model: Arc<LearnedModel>,
    report: Option<Py<PyAny>>,
}

impl Model {
    /// The model, shared with the tasks it is handed to.
    pub fn shared(&self) -> Arc<LearnedModel> {
        self.model.clone()
    }
}

/// Generated signals over a ξ grid (see `Model.generate`).
#[pyclass(frozen, get_all, module = "tasl")]
pub struct Generated {
    /// The degrees of advancement ξ, shape (N,).
    pub xi: Py<PyArray1<f64>>,
    /// p_f (m, relative to the initial pose), shape (N, 3).
    pub position: Py<PyArray2<f64>>,
    /// R_f as unit quaternions [qx, qy, qz, qw], shape (N, 4).
    pub orientation: Py<PyArray2<f64>>,
    /// Force (N, task frame), shape (N, 3).
    pub force: Py<PyArray2<f64>>,
    /// Moment (N·m, task frame), shape (N, 3).
    pub moment: Py<PyArray2<f64>>,
    /// ξ̇_f (1/s), shape (N,).
    pub xidot: Py<PyArray1<f64>>,
    /// The latent vector χ used, shape (M,).
    pub chi: Py<PyArray1<f64>>,
    /// Conditioning's warnings (targets missed, a latent vector far out in the prior).
    pub warnings: Vec<String>,
}

/// The ξ values asked for, or `samples` equally spaced over the model's range.
fn xi_grid(
    model: &LearnedModel,
    xi: Option<PyReadonlyArray1<'_, f64>>,
    samples: i64,
) -> PyResult<Vec<f64>> {
    if let Some(xi) = xi {
        let values: Vec<f64> = xi.as_array().iter().copied().collect();
        if let Some(x) = values.iter().find(|x| !x.is_finite()) {
            return Err(errors::option(format!("xi: {x} is not finite")));
        }
        return Ok(values);
    }
    if samples < 2 {
        return Err(errors::option(format!(
            "samples must be at least 2, got {samples}"
        )));
    }
    let (lo, hi) = model.xi_range();
    let n = samples as usize;
    Ok((0..n)
        .map(|k| lo + (hi - lo) * k as f64 / (n - 1) as f64)
        .collect())
}

/// The conditioning targets `(at, position)`, checked as `tasl generate` checks them.
fn targets(model: &LearnedModel, at: &[f64], position: &[f64]) -> PyResult<Vec<PositionTarget>> {
    let (lo, hi) = model.xi_range();
    if let Some(&xi) = at.iter().find(|&&x| !x.is_finite() || x < lo || x > hi) {
        return Err(errors::option(format!(
            "at={xi} is outside the model's range [{lo}, {hi}]"
        )));
    }
    if position.len() != 3 * at.len() || position.iter().any(|v| !v.is_finite()) {
        return Err(errors::option(format!(
            "position needs three finite numbers x, y, z per `at` ({} at, {} numbers)",
            at.len(),
            position.len()
        )));
    }
    Ok(at
        .iter()
        .zip(position.chunks_exact(3))
        .map(|(&xi, p)| PositionTarget {
            xi,
            position: Vector3::new(p[0], p[1], p[2]),
        })
        .collect())
}

fn flat_numbers(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(x) = obj.extract::<f64>() {
        return Ok(vec![x]);
    }
    let n = crate::values::numbers_any(obj).map_err(|m| errors::option(format!("{what}: {m}")))?;
    Ok(n.values.into_vec())
}

/// The observation-noise variance for conditioning: a number, `"residual"`, or the model's σ².
fn noise(model: &LearnedModel, noise: Option<&Bound<'_, PyAny>>) -> PyResult<f64> {
    let value = match noise {
        None => model.position_noise(),
        Some(n) if n.extract::<String>().is_ok_and(|s| s == "residual") => {
            model.position_residual()
        }
        Some(n) => n.extract::<f64>().map_err(|_| {
            errors::option(format!(
                "noise must be a variance in m² or \"residual\", got {}",
                describe(n)
            ))
        })?,
    };
    if !(value.is_finite() && value >= 0.0) {
        return Err(errors::option(format!(
            "noise must be finite and >= 0, got {value}"
        )));
    }
    Ok(value)
}

#[pymethods]
impl Model {
    /// Reads a model file (JSON, as `tasl learn` writes it).
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
        let model = py
            .detach(|| LearnedModel::load(&path))
            .map_err(errors::lfd)?;
        Ok(Model {
            model: Arc::new(model),
            report: None,
        })
    }

    /// A model from the JSON text of a model file.
    #[staticmethod]
    #[pyo3(signature = (text, *, name="<json>"))]
    fn from_json(text: &str, name: &str) -> PyResult<Model> {
        let model = LearnedModel::from_json_str(name, text).map_err(errors::lfd)?;
        Ok(Model {
            model: Arc::new(model),
            report: None,
        })
    }

    /// Writes the model file (JSON).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.model.save(&path)).map_err(errors::lfd)
    }

    /// The model file's text (JSON).
    fn to_json(&self) -> String {
        self.model.to_json()
    }

    /// The latent dimension M.
    #[getter]
    fn latent_dim(&self) -> usize {
        self.model.latent_dim()
    }

    /// The range of ξ, (first, last).
    #[getter]
    fn xi_range(&self) -> (f64, f64) {
        self.model.xi_range()
    }

    /// The learned random-walk rate of the unexplained position variation (m² per unit ξ,
    /// per axis; zeros for a model learned without it).
    #[getter]
    fn position_drift(&self) -> [f64; 3] {
        self.model.position_drift()
    }

    /// What `learn` reported (a dict, as `tasl learn --report` writes it), or None for a
    /// model read from a file.
    #[getter]
    fn report(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.report.as_ref().map(|r| r.clone_ref(py))
    }

    /// Samples the model over ξ, as `tasl generate` does.
    ///
    /// Without `at`, the mean demonstration (χ = 0), or the latent vector `chi` if given. With
    /// `at` (one ξ or several) and `position` (x, y, z per `at`, m, relative to the initial
    /// pose), the model is conditioned to pass there: `drift="learned"` models the variation
    /// the components do not explain as a random walk (the default), `"none"` is the paper's
    /// conditioning by a latent vector alone; `noise` is the observation variance (m²),
    /// `"residual"` or the model's σ²; `max_latent` bounds ‖χ‖. `xi` gives the ξ values,
    /// else `samples` equally spaced over the model's range.
    #[pyo3(signature = (xi=None, *, samples=201, chi=None, at=None, position=None, drift="learned", noise=None, max_latent=None))]
    #[allow(clippy::too_many_arguments)]
    fn generate(
        &self,
        py: Python<'_>,
        xi: Option<PyReadonlyArray1<'_, f64>>,
        samples: i64,
        chi: Option<Vec<f64>>,
        at: Option<&Bound<'_, PyAny>>,
        position: Option<&Bound<'_, PyAny>>,
        drift: &str,
        noise: Option<&Bound<'_, PyAny>>,
        max_latent: Option<f64>,
    ) -> PyResult<Generated> {
        let model = &self.model;
        let grid = xi_grid(model, xi, samples)?;
        let m = model.latent_dim();
        let drift = match drift {
            "learned" => model.position_drift(),
            "none" => [0.0; 3],
            other => {
                return Err(errors::option(format!(
                    "drift must be \"learned\" or \"none\", got {other:?}"
                )))
            }
        };
        if let Some(b) = max_latent {
            if !(b.is_finite() && b > 0.0) {
                return Err(errors::option(format!(
                    "max_latent must be finite and > 0, got {b}"
                )));
            }
        }
        let (conditioned, chi, warnings) = match (at, position, chi) {
            (Some(_), _, Some(_)) => {
                return Err(errors::option(
                    "give either `chi` or `at` and `position`, not both",
                ))
            }
            (Some(at), Some(position), None) => {
                let at = flat_numbers(at, "at")?;
                let position = flat_numbers(position, "position")?;
                let targets = targets(model, &at, &position)?;
                let noise = self::noise(model, noise)?;
                let c =
                    py.detach(|| model.condition_with_drift(&targets, noise, &drift, max_latent));
                let warnings = c.warnings(&targets);
                let chi = c.chi.clone();
                (Some(c), chi, warnings)
            }
            (Some(_), None, _) | (None, Some(_), _) => {
                return Err(errors::option("`at` and `position` go together"))
            }
            (None, None, Some(chi)) => {
                if chi.len() != m || chi.iter().any(|x| !x.is_finite()) {
                    return Err(errors::option(format!(
                        "chi must be {m} finite numbers (the latent dimension), got {}",
                        chi.len()
                    )));
                }
                (None, chi, Vec::new())
            }
            (None, None, None) => (None, vec![0.0; m], Vec::new()),
        };
        let n = grid.len();
        let (mut p, mut o, mut f, mut mo, mut xd) = (
            Vec::with_capacity(3 * n),
            Vec::with_capacity(4 * n),
            Vec::with_capacity(3 * n),
            Vec::with_capacity(3 * n),
            Vec::with_capacity(n),
        );
        for &x in &grid {
            let g = match &conditioned {
                Some(c) => model.generate_conditioned(x, c),
                None => model.generate(x, &chi),
            };
            p.extend_from_slice(g.position.as_slice());
            o.extend_from_slice(g.orientation.quaternion().coords.as_slice());
            f.extend_from_slice(g.force.as_slice());
            mo.extend_from_slice(g.moment.as_slice());
            xd.push(g.xidot);
        }
        let rows = |v: Vec<f64>, k: usize| -> PyResult<Py<PyArray2<f64>>> {
            Ok(PyArray1::from_vec(py, v).reshape([n, k])?.unbind())
        };
        Ok(Generated {
            xi: PyArray1::from_vec(py, grid).unbind(),
            position: rows(p, 3)?,
            orientation: rows(o, 4)?,
            force: rows(f, 3)?,
            moment: rows(mo, 3)?,
            xidot: PyArray1::from_vec(py, xd).unbind(),
            chi: PyArray1::from_vec(py, chi).unbind(),
            warnings,
        })
    }

    fn __repr__(&self) -> String {
        let (lo, hi) = self.model.xi_range();
        format!(
            "Model(latent_dim={}, xi_range=({lo}, {hi}))",
            self.model.latent_dim()
        )
    }
}

/// A demonstration given as a dict of columns (`t`, `px`, ..., `mz`, each a 1-D array): the
/// CSV text of it, parsed and validated by the library as a file would be.
fn demonstration_from_columns(label: &str, columns: &Bound<'_, PyDict>) -> PyResult<Demonstration> {
    let mut names = Vec::new();
    let mut data: Vec<Vec<f64>> = Vec::new();
    for (k, v) in columns.iter() {
        let name: String = k.extract().map_err(|_| {
            errors::option(format!(
                "{label}: column names must be str, got {}",
                describe(&k)
            ))
        })?;
        let values: Vec<f64> = crate::values::numbers_any(&v)
            .map_err(|m| errors::option(format!("{label}: column `{name}`: {m}")))?
            .values
            .into_vec();
        names.push(name);
        data.push(values);
    }
    let rows = data.first().map_or(0, Vec::len);
    if let Some((i, _)) = data.iter().enumerate().find(|(_, c)| c.len() != rows) {
        return Err(errors::option(format!(
            "{label}: column `{}` has {} values, column `{}` has {rows}",
            names[i],
            data[i].len(),
            names[0]
        )));
    }
    let mut text = names.join(",");
    text.push('\n');
    for r in 0..rows {
        let row: Vec<String> = data.iter().map(|c| format!("{:?}", c[r])).collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    Demonstration::from_csv_str(label, &text).map_err(errors::lfd)
}

/// The demonstrations `demos` stands for: a path (file or folder), or a list of paths and
/// dicts of columns.
fn demonstrations(demos: &Bound<'_, PyAny>) -> PyResult<Vec<Demonstration>> {
    let items: Vec<Bound<'_, PyAny>> = if demos.cast::<PyString>().is_ok()
        || demos.extract::<PathBuf>().is_ok()
        || demos.cast::<PyDict>().is_ok()
    {
        vec![demos.clone()]
    } else {
        demos
            .try_iter()
            .map_err(|_| {
                errors::option(format!(
                    "demos must be a path, a dict of columns, or a list of them; got {}",
                    describe(demos)
                ))
            })?
            .collect::<PyResult<_>>()?
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        if let Ok(columns) = item.cast::<PyDict>() {
            out.push(demonstration_from_columns(&format!("demos[{i}]"), columns)?);
        } else if let Ok(path) = item.extract::<PathBuf>() {
            out.extend(load_demonstrations(&[path]).map_err(errors::lfd)?);
        } else {
            return Err(errors::option(format!(
                "demos[{i}] must be a path or a dict of columns, got {}",
                describe(item)
            )));
        }
    }
    Ok(out)
}

fn count(name: &str, value: i64) -> PyResult<usize> {
    usize::try_from(value)
        .map_err(|_| errors::option(format!("{name} must not be negative, got {value}")))
}

/// The `latent` and `variance` options as the library's choice of M.
fn latent_choice(
    latent: Option<&Bound<'_, PyAny>>,
    variance: Option<f64>,
) -> PyResult<LatentChoice> {
    match (latent, variance) {
        (Some(_), Some(_)) => Err(errors::option("give `latent` or `variance`, not both")),
        (Some(l), None) => {
            if l.extract::<String>().is_ok_and(|s| s == "auto") {
                Ok(LatentChoice::HeldOut)
            } else {
                let m: i64 = l.extract().map_err(|_| {
                    errors::option(format!(
                        "latent must be a whole number or \"auto\", got {}",
                        describe(l)
                    ))
                })?;
                Ok(LatentChoice::Fixed(count("latent", m)?))
            }
        }
        (None, Some(v)) => Ok(LatentChoice::Variance(v)),
        (None, None) => Ok(LatentChoice::Variance(0.95)),
    }
}

/// Group weights `{"position": 2, ...}` in the order of the library's groups.
fn group_weights(weights: Option<&Bound<'_, PyDict>>) -> PyResult<[f64; 5]> {
    let mut w = [1.0; 5];
    let Some(weights) = weights else {
        return Ok(w);
    };
    let names: Vec<&str> = GROUPS.iter().map(|g| g.0).collect();
    for (k, v) in weights.iter() {
        let name: String = k.extract()?;
        let g = names.iter().position(|n| *n == name).ok_or_else(|| {
            errors::option(format!(
                "weights: unknown group `{name}` (groups: {})",
                names.join(", ")
            ))
        })?;
        let x: f64 = v.extract().map_err(|_| {
            errors::option(format!(
                "weights[{name:?}] must be a number, got {}",
                describe(&v)
            ))
        })?;
        if !(x.is_finite() && x > 0.0) {
            return Err(errors::option(format!(
                "the {name} weight must be finite and > 0, got {x}"
            )));
        }
        w[g] = x;
    }
    Ok(w)
}

/// Learns a traPPCA model from demonstrations, as `tasl learn` does.
///
/// `demos` is a CSV file or a folder of them (sorted by name), a dict of columns (`t`, `px`,
/// `py`, `pz`, `qx`, `qy`, `qz`, `qw`, `fx`, `fy`, `fz`, `mx`, `my`, `mz`), or a list of
/// those. `latent` is M or `"auto"` (held-out likelihood); without it, the smallest M that
/// explains `variance` (0.95) of the variance. The other options are `tasl learn`'s.
#[pyfunction]
#[pyo3(signature = (demos, *, latent=None, variance=None, segments=2, samples=50, force_threshold=0.9, moment_threshold=0.01, debounce=5, debounce_time=0.02, tare=0.0, xi_weight=0.5, smooth=0.2, scaling="std", weights=None))]
#[allow(clippy::too_many_arguments)]
pub fn learn(
    py: Python<'_>,
    demos: &Bound<'_, PyAny>,
    latent: Option<&Bound<'_, PyAny>>,
    variance: Option<f64>,
    segments: i64,
    samples: i64,
    force_threshold: f64,
    moment_threshold: f64,
    debounce: i64,
    debounce_time: f64,
    tare: f64,
    xi_weight: f64,
    smooth: f64,
    scaling: &str,
    weights: Option<&Bound<'_, PyDict>>,
) -> PyResult<Model> {
    let options = LearnOptions {
        preprocess: PreprocessOptions {
            segments: count("segments", segments)?,
            force_threshold,
            moment_threshold,
            debounce: count("debounce", debounce)?,
            debounce_time,
            tare_window: tare,
            xi_weight,
            smooth_window: smooth,
            samples: count("samples", samples)?,
            ..PreprocessOptions::default()
        },
        latent: latent_choice(latent, variance)?,
        scaling: match scaling {
            "std" => ScalingMode::Std,
            "none" => ScalingMode::None,
            other => {
                return Err(errors::option(format!(
                    "scaling must be \"std\" or \"none\", got {other:?}"
                )))
            }
        },
        group_weights: group_weights(weights)?,
    };
    let demos = demonstrations(demos)?;
    let (model, report) = py
        .detach(|| learn_model(&demos, &options))
        .map_err(errors::lfd)?;
    let text = serde_json::to_string(&report).expect("the learning report always serializes");
    let report = py.import("json")?.call_method1("loads", (text,))?;
    Ok(Model {
        model: Arc::new(model),
        report: Some(report.unbind()),
    })
}

/// The files a path of `eval` stands for: a folder with a `trace.csv` (a `tasl run --out`
/// folder) stands for it, any other folder for its *.csv files sorted by name.
fn expand(path: &Path) -> PyResult<Vec<PathBuf>> {
    if !path.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let trace = path.join("trace.csv");
    if trace.is_file() {
        return Ok(vec![trace]);
    }
    let io =
        |e: std::io::Error| errors::error(errors::Kind::File, format!("{}: {e}", path.display()));
    let mut found: Vec<PathBuf> = std::fs::read_dir(path)
        .map_err(io)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|f| f.is_file() && f.extension().is_some_and(|e| e.eq_ignore_ascii_case("csv")))
        .collect();
    if found.is_empty() {
        return Err(errors::error(
            errors::Kind::File,
            format!("{}: no .csv files in the directory", path.display()),
        ));
    }
    found.sort();
    Ok(found)
}

/// One side of `eval`: episodes from files (paths, folders) or arrays of signal values.
fn episodes(
    side: &Bound<'_, PyAny>,
    column: &Option<String>,
    what: &str,
) -> PyResult<Vec<Episode>> {
    let choice = match column {
        Some(c) => SignalChoice::Column(c.clone()),
        None => SignalChoice::ForceNorm,
    };
    let items: Vec<Bound<'_, PyAny>> = if side.extract::<PathBuf>().is_ok() {
        vec![side.clone()]
    } else {
        side.try_iter()
            .map_err(|_| {
                errors::option(format!(
                    "{what} must be a path or a list of paths or arrays, got {}",
                    describe(side)
                ))
            })?
            .collect::<PyResult<_>>()?
    };
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        if let Ok(path) = item.extract::<PathBuf>() {
            for f in expand(&path)? {
                out.push(Episode::load(&f, &choice).map_err(errors::metrics)?);
            }
        } else {
            let n = crate::values::numbers_any(item)
                .map_err(|m| errors::option(format!("{what}[{i}]: {m}")))?;
            if n.ndim() != 1 {
                return Err(errors::option(format!(
                    "{what}[{i}] must be a 1-D array of signal values, got {}",
                    n.describe()
                )));
            }
            let values: Vec<f64> = n.values.into_vec();
            let kept: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
            out.push(Episode {
                source: PathBuf::from(format!("{what}[{i}]")),
                signal: "values".into(),
                skipped: values.len() - kept.len(),
                values: kept,
            });
        }
    }
    if out.is_empty() {
        return Err(errors::option(format!("{what}: no episodes")));
    }
    Ok(out)
}

fn side_dict<'py>(
    py: Python<'py>,
    episodes: &[Episode],
    sample: &WeightedSample,
) -> PyResult<Bound<'py, PyDict>> {
    let mut signals: Vec<&str> = episodes.iter().map(|e| e.signal.as_str()).collect();
    signals.dedup();
    let d = PyDict::new(py);
    d.set_item("signal", signals.join(" / "))?;
    let files: Vec<String> = episodes
        .iter()
        .map(|e| e.source.display().to_string())
        .collect();
    d.set_item("files", files)?;
    d.set_item("episodes", episodes.len())?;
    d.set_item(
        "samples",
        episodes.iter().map(|e| e.values.len()).sum::<usize>(),
    )?;
    d.set_item(
        "skipped_rows",
        episodes.iter().map(|e| e.skipped).sum::<usize>(),
    )?;
    let s = sample.summary();
    for (k, v) in [
        ("mean", s.mean),
        ("std", s.std),
        ("median", s.median),
        ("min", s.min),
        ("max", s.max),
    ] {
        d.set_item(k, v)?;
    }
    Ok(d)
}

/// Force-imitation metrics between demonstrations and executions, as `tasl eval` computes
/// them (seed 001, section 5.1.3): the equal-mass weighted statistics of each side and the
/// Wasserstein-1 distance with a bootstrap confidence interval.
///
/// Each side is a path (a CSV, a `tasl run` output folder, a folder of CSVs) or a list of
/// paths or of 1-D arrays of signal values. `column` chooses the executions' signal (default:
/// the force norm), `demo_column` the demonstrations'. Returns a dict as `tasl eval --json`
/// writes it.
#[pyfunction]
#[pyo3(name = "eval", signature = (demos, runs, *, column=None, demo_column=None, resamples=1000, level=0.95, seed=0))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    demos: &Bound<'py, PyAny>,
    runs: &Bound<'py, PyAny>,
    column: Option<String>,
    demo_column: Option<String>,
    resamples: i64,
    level: f64,
    seed: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let seed = u64::try_from(seed)
        .map_err(|_| errors::option(format!("seed must not be negative, got {seed}")))?;
    let demos = episodes(demos, &demo_column, "demos")?;
    let runs = episodes(runs, &column, "runs")?;
    let values = |e: &[Episode]| -> Vec<Vec<f64>> { e.iter().map(|e| e.values.clone()).collect() };
    let (u, v) = (values(&demos), values(&runs));
    let su = WeightedSample::equal_mass(&u).map_err(errors::metrics)?;
    let sv = WeightedSample::equal_mass(&v).map_err(errors::metrics)?;
    let settings = BootstrapSettings {
        resamples: count("resamples", resamples)?,
        level,
        seed,
    };
    let ci = py
        .detach(|| bootstrap_wasserstein1(&u, &v, &settings))
        .map_err(errors::metrics)?;
    let report = PyDict::new(py);
    report.set_item("demonstrations", side_dict(py, &demos, &su)?)?;
    report.set_item("executions", side_dict(py, &runs, &sv)?)?;
    let w = PyDict::new(py);
    w.set_item("value", wasserstein1(&su, &sv))?;
    w.set_item("ci", PyList::new(py, [ci.lower, ci.upper])?)?;
    w.set_item("resamples", settings.resamples)?;
    w.set_item("level", settings.level)?;
    w.set_item("seed", settings.seed)?;
    report.set_item("wasserstein1", w)?;
    Ok(report)
}
