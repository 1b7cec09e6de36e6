//! The Python module `suspgpu`: keyword arguments turned into the library's configuration, numpy
//! arrays in and out, every error a `ValueError` with the command line's message. The batch runs
//! with the GIL released.

use numpy::ndarray::IntoDimension;
use numpy::prelude::*;
use numpy::{AllowTypeChange, PyArray, PyArray1, PyArray2, PyArray3, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyAnyMethods;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use suspgpu::config::{Config, Speeds};
use suspgpu::designs::{self, DesignEvaluator, Evaluation, Metric};
use suspgpu::error::parse_kind;
use suspgpu::eval::select::Backend;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::semiactive::unread;
use suspgpu::model::{Model, Parameter, RoadClass};

fn value_error(e: suspgpu::Error) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The result of a library call, or a `ValueError` with its message.
fn check<T>(r: suspgpu::Result<T>) -> PyResult<T> {
    r.map_err(value_error)
}

/// A config section from a dict of numbers (the config file's names and SI units).
fn section<T: serde::de::DeserializeOwned>(
    name: &str,
    entries: Option<BTreeMap<String, f64>>,
) -> PyResult<Option<T>> {
    let Some(entries) = entries else {
        return Ok(None);
    };
    let table = serde_json::to_value(&entries).expect("numbers serialise");
    serde_json::from_value(table).map(Some).map_err(|e| {
        value_error(suspgpu::Error::invalid(
            name,
            format!("{entries:?}"),
            &e.to_string(),
        ))
    })
}

/// What every entry point shares: speeds, road, car and integration settings. A setting left
/// out (None) keeps the library's default (`Config::default()`, the command line's defaults).
#[derive(Default)]
struct Settings {
    speeds: Option<Vec<f64>>,
    roads: Option<usize>,
    road_class: Option<String>,
    psd: Option<String>,
    seed: Option<u64>,
    road_phases: Option<PathBuf>,
    road_profile: Option<PathBuf>,
    length: Option<f64>,
    vehicle: Option<BTreeMap<String, f64>>,
    damper: Option<BTreeMap<String, f64>>,
    integrator: Option<String>,
    dt: Option<f64>,
    precision: Option<String>,
}

impl Settings {
    /// The library's default configuration with these settings applied, validated.
    fn config(self) -> PyResult<Config> {
        let mut cfg = Config::default();
        if let Some(speeds) = self.speeds {
            cfg.speeds = check(Speeds::from_values(&speeds))?;
        }
        let road = &mut cfg.road;
        road.realisations = self.roads.unwrap_or(road.realisations);
        if let Some(class) = self.road_class {
            road.class = check(RoadClass::parse(&class))?;
        }
        if let Some(psd) = self.psd {
            road.psd = check(parse_kind("psd", &psd))?;
        }
        road.seed = self.seed.unwrap_or(road.seed);
        road.phases_file = self.road_phases;
        road.profile_file = self.road_profile;
        road.length = self.length.unwrap_or(road.length);
        if let Some(vehicle) = section("vehicle", self.vehicle)? {
            cfg.vehicle = vehicle;
        }
        cfg.damper = section("damper", self.damper)?;
        if let Some(integrator) = self.integrator {
            cfg.integration.integrator = check(parse_kind("integrator", &integrator))?;
        }
        cfg.integration.dt = self.dt;
        if let Some(precision) = self.precision {
            cfg.integration.precision = check(parse_kind("precision", &precision))?;
        }
        check(cfg.validate())?;
        Ok(cfg)
    }
}

/// The values of a 1-D array argument `name` (any strides, any numeric type): anything else,
/// a 2-D array say, is a `ValueError` that names the shape given and the one expected.
fn values(name: &str, unit: &str, a: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(array) = a.extract::<PyArrayLike1<'_, f64, AllowTypeChange>>() {
        return Ok(array.as_array().to_vec());
    }
    let shape = a
        .getattr("shape")
        .ok()
        .and_then(|s| s.extract::<Vec<usize>>().ok())
        .or_else(|| {
            let np = a.py().import("numpy").ok()?;
            np.call_method1("shape", (a,))
                .ok()?
                .extract::<Vec<usize>>()
                .ok()
        });
    let given = match shape {
        Some(shape) => format!("an array of shape {shape:?}"),
        None => format!(
            "a {}",
            a.get_type()
                .name()
                .map_or("value".into(), |n| n.to_string())
        ),
    };
    Err(PyValueError::new_err(format!(
        "invalid {name}: {given}; expected a 1-D array (shape [n]) of numbers in {unit}"
    )))
}

/// The optional 1-D array argument `name`.
fn optional_values(
    name: &str,
    unit: &str,
    a: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<Vec<f64>>> {
    a.map(|a| values(name, unit, a)).transpose()
}

/// Per-road metrics of a time-domain batch: arrays of shape (designs, speeds, roads).
#[pyclass(frozen, module = "suspgpu")]
struct PerRoad {
    #[pyo3(get, name = "J")]
    j: Py<PyArray3<f64>>,
    #[pyo3(get, name = "J1")]
    j1: Py<PyArray3<f64>>,
    #[pyo3(get, name = "J2")]
    j2: Py<PyArray3<f64>>,
    #[pyo3(get)]
    travel_rms: Py<PyArray3<f64>>,
    #[pyo3(get)]
    travel_peak: Py<PyArray3<f64>>,
    #[pyo3(get)]
    lift_off_fraction: Py<PyArray3<f64>>,
    #[pyo3(get)]
    failed: Py<PyArray3<bool>>,
}

/// Metrics of a batch: arrays of shape (designs, speeds), N and m.
#[pyclass(frozen, module = "suspgpu")]
struct Results {
    #[pyo3(get, name = "J")]
    j: Py<PyArray2<f64>>,
    #[pyo3(get, name = "J1")]
    j1: Py<PyArray2<f64>>,
    #[pyo3(get, name = "J2")]
    j2: Py<PyArray2<f64>>,
    #[pyo3(get, name = "J_stderr")]
    j_stderr: Py<PyArray2<f64>>,
    #[pyo3(get)]
    travel_rms: Py<PyArray2<f64>>,
    #[pyo3(get)]
    travel_peak: Py<PyArray2<f64>>,
    #[pyo3(get)]
    lift_off_fraction: Py<PyArray2<f64>>,
    #[pyo3(get)]
    failed: Py<PyArray2<i64>>,
    #[pyo3(get)]
    speeds: Py<PyArray1<f64>>,
    #[pyo3(get)]
    per_road: Option<Py<PerRoad>>,
}

/// `values` (row-major) as an array of `shape`.
fn shaped<T: numpy::Element, D: IntoDimension>(
    py: Python<'_>,
    values: Vec<T>,
    shape: D,
) -> PyResult<Py<PyArray<T, D::Dim>>> {
    Ok(PyArray1::from_vec(py, values).reshape(shape)?.unbind())
}

impl Results {
    fn new(py: Python<'_>, e: &Evaluation, designs: usize) -> PyResult<Self> {
        let s = [designs, e.speeds.len()];
        let mean = |m: Metric| shaped(py, e.summary(m), s);
        let per_road = if e.per_road.is_empty() {
            None
        } else {
            let r = [designs, e.speeds.len(), e.roads];
            let road = |m: Metric| shaped(py, e.road(m), r);
            let failed = e.per_road.iter().map(|m| m.failed).collect();
            let p = PerRoad {
                j: road(Metric::J)?,
                j1: road(Metric::J1)?,
                j2: road(Metric::J2)?,
                travel_rms: road(Metric::TravelRms)?,
                travel_peak: road(Metric::TravelPeak)?,
                lift_off_fraction: road(Metric::LiftOffFraction)?,
                failed: shaped(py, failed, r)?,
            };
            Some(Py::new(py, p)?)
        };
        let failed = e.summaries.iter().map(|x| x.failed as i64).collect();
        Ok(Results {
            j: mean(Metric::J)?,
            j1: mean(Metric::J1)?,
            j2: mean(Metric::J2)?,
            j_stderr: shaped(py, e.summaries.iter().map(|x| x.j_stderr).collect(), s)?,
            travel_rms: mean(Metric::TravelRms)?,
            travel_peak: mean(Metric::TravelPeak)?,
            lift_off_fraction: mean(Metric::LiftOffFraction)?,
            failed: shaped(py, failed, s)?,
            speeds: PyArray1::from_vec(py, e.speeds.clone()).unbind(),
            per_road,
        })
    }
}

/// The time-domain evaluator of one scenario: roads prepared once, the backend kept open.
#[pyclass(frozen, module = "suspgpu")]
struct Evaluator {
    cfg: Config,
    model: Model,
    inner: Mutex<DesignEvaluator>,
}

#[pymethods]
impl Evaluator {
    #[new]
    #[pyo3(signature = (model="mr", speeds=None, roads=None, road_class=None, psd=None,
        seed=None, road_phases=None, road_profile=None, length=None, vehicle=None, damper=None,
        integrator=None, dt=None, precision=None, backend="auto", adapter=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        model: &str,
        speeds: Option<Bound<'_, PyAny>>,
        roads: Option<usize>,
        road_class: Option<String>,
        psd: Option<String>,
        seed: Option<u64>,
        road_phases: Option<PathBuf>,
        road_profile: Option<PathBuf>,
        length: Option<f64>,
        vehicle: Option<BTreeMap<String, f64>>,
        damper: Option<BTreeMap<String, f64>>,
        integrator: Option<String>,
        dt: Option<f64>,
        precision: Option<String>,
        backend: &str,
        adapter: Option<String>,
    ) -> PyResult<Self> {
        // The car's damping is a gene the MR model does not read: refused as `--c` is.
        let damping = vehicle.as_ref().and_then(|v| v.get("damping").copied());
        let cfg = Settings {
            speeds: optional_values("speeds", "m/s", speeds.as_ref())?,
            roads,
            road_class,
            psd,
            seed,
            road_phases,
            road_profile,
            length,
            vehicle,
            damper,
            integrator,
            dt,
            precision,
        }
        .config()?;
        let model: Model = check(parse_kind("model", model))?;
        if let Some(c) = damping {
            check(cfg.refuse_unrun(model, Parameter::Damping, c))?;
        }
        let backend = check(Backend::parse(backend))?;
        let inner = py.detach(|| DesignEvaluator::open(&cfg, model, backend, adapter.as_deref()));
        Ok(Evaluator {
            cfg,
            model,
            inner: Mutex::new(check(inner)?),
        })
    }

    /// Every design at every speed over every road, as one batch (the GIL released).
    #[pyo3(signature = (ks, c=None, damper_scale=None))]
    fn evaluate(
        &self,
        py: Python<'_>,
        ks: Bound<'_, PyAny>,
        c: Option<Bound<'_, PyAny>>,
        damper_scale: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Results> {
        let ks = values("ks", "N/m", &ks)?;
        let c = optional_values("c", "N s/m", c.as_ref())?;
        let scale = optional_values("damper_scale", "(a factor)", damper_scale.as_ref())?;
        for (p, column) in [(Parameter::Damping, &c), (Parameter::DamperScale, &scale)] {
            // The model's refusal, as `eval --designs` refuses the column.
            if let Some(why) = column.as_ref().and_then(|_| unread(self.model, None, p)) {
                return Err(value_error(suspgpu::Error::invalid(
                    p.name(),
                    format!("(with model {})", self.model.name()),
                    &why,
                )));
            }
        }
        let designs = check(designs::from_columns(
            &self.cfg.vehicle,
            &ks,
            c.as_deref(),
            scale.as_deref(),
        ))?;
        let inner = &self.inner;
        let e = py.detach(|| {
            // A panicked batch left no half-written state behind the lock.
            let mut ev = inner.lock().unwrap_or_else(|p| p.into_inner());
            ev.evaluate(&designs)
        });
        Results::new(py, &check(e)?, designs.len())
    }

    /// "cpu" or "gpu".
    #[getter]
    fn backend(&self) -> String {
        self.lock().backend().name().to_string()
    }

    /// What runs the batches (CPU threads and vector units, or the adapter).
    #[getter]
    fn device(&self) -> String {
        self.lock().device()
    }

    /// Which backend runs and why, one line.
    #[getter]
    fn backend_line(&self) -> String {
        self.lock().backend_line().to_string()
    }

    /// Road realisations per (design, speed).
    #[getter]
    fn roads(&self) -> usize {
        self.lock().roads()
    }

    /// Vehicle speeds, m/s.
    #[getter]
    fn speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.lock().speeds().to_vec())
    }
}

impl Evaluator {
    fn lock(&self) -> MutexGuard<'_, DesignEvaluator> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The linear model from the road PSD (paper eq. 9): no roads, no backend.
#[pyfunction]
#[pyo3(signature = (ks, c=None, speeds=None, road_class=None, psd=None, vehicle=None,
    form="continuous"))]
#[allow(clippy::too_many_arguments)]
fn frequency_domain(
    py: Python<'_>,
    ks: Bound<'_, PyAny>,
    c: Option<Bound<'_, PyAny>>,
    speeds: Option<Bound<'_, PyAny>>,
    road_class: Option<String>,
    psd: Option<String>,
    vehicle: Option<BTreeMap<String, f64>>,
    form: &str,
) -> PyResult<Results> {
    let cfg = Settings {
        speeds: optional_values("speeds", "m/s", speeds.as_ref())?,
        road_class,
        psd,
        vehicle,
        ..Settings::default()
    }
    .config()?;
    let form: FreqSum = check(parse_kind("form", form))?;
    let ks = values("ks", "N/m", &ks)?;
    let c = optional_values("c", "N s/m", c.as_ref())?;
    let designs = check(designs::from_columns(&cfg.vehicle, &ks, c.as_deref(), None))?;
    let e = py.detach(|| designs::frequency_domain(&cfg, &designs, form));
    Results::new(py, &check(e)?, designs.len())
}

/// Time s, distance m and road height m at the nodes of a time grid.
type Trace<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
);

/// One road realisation at one speed, as `suspgpu road` writes it: (t s, x m, z m).
#[pyfunction]
#[pyo3(signature = (speed, realisation=0, roads=None, road_class=None, psd=None, seed=None,
    road_phases=None, road_profile=None, length=None, integrator=None, dt=None))]
#[allow(clippy::too_many_arguments)]
fn road<'py>(
    py: Python<'py>,
    speed: f64,
    realisation: usize,
    roads: Option<usize>,
    road_class: Option<String>,
    psd: Option<String>,
    seed: Option<u64>,
    road_phases: Option<PathBuf>,
    road_profile: Option<PathBuf>,
    length: Option<f64>,
    integrator: Option<String>,
    dt: Option<f64>,
) -> PyResult<Trace<'py>> {
    let cfg = Settings {
        speeds: Some(vec![speed]),
        roads,
        road_class,
        psd,
        seed,
        road_phases,
        road_profile,
        length,
        integrator,
        dt,
        ..Settings::default()
    }
    .config()?;
    let trace = py.detach(|| -> suspgpu::Result<_> {
        let set = Arc::new(cfg.road.build()?);
        cfg.scenario(Model::Linear, set)?
            .road_trace(speed, realisation)
    });
    let t = check(trace)?;
    Ok((
        t.t.into_pyarray(py),
        t.x.into_pyarray(py),
        t.z.into_pyarray(py),
    ))
}

#[pymodule(name = "suspgpu")]
fn suspgpu_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // At import, before any adapter is opened; the folder lives as long as the interpreter.
    static RUNTIME_DIR: std::sync::OnceLock<Option<tempfile::TempDir>> = std::sync::OnceLock::new();
    RUNTIME_DIR.get_or_init(suspgpu::eval::ensure_runtime_dir);
    m.add_class::<Evaluator>()?;
    m.add_class::<Results>()?;
    m.add_class::<PerRoad>()?;
    m.add_function(wrap_pyfunction!(frequency_domain, m)?)?;
    m.add_function(wrap_pyfunction!(road, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
