//! The Python module `suspgpu`: keyword arguments turned into the library's configuration, numpy
//! arrays in and out, every error a `ValueError` with the command line's message. The batch runs
//! with the GIL released.

use numpy::ndarray::IntoDimension;
use numpy::prelude::*;
use numpy::{AllowTypeChange, PyArray, PyArray1, PyArray2, PyArray3, PyArray4, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyAnyMethods;
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};
use suspgpu::config::{AxleSettings, Config, HalfCarSettings, Speeds};
use suspgpu::designs::half_car::{self, Values};
use suspgpu::designs::{self, DesignEvaluator, Evaluation, HalfCarEvaluation, Metric};
use suspgpu::error::parse_kind;
use suspgpu::eval::select::Backend;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::half_car::frequency::AxleSummary;
use suspgpu::model::semiactive::unread;
use suspgpu::model::{Design, HalfCarDesign, Model, Parameter, RoadClass, VehicleKind};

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
    vehicle: Vehicle,
    damper: Option<BTreeMap<String, f64>>,
    integrator: Option<String>,
    dt: Option<f64>,
    precision: Option<String>,
}

/// The `vehicle` keyword: the kind (`"quarter-car"`, `"half-car"`, as `--vehicle`) or the quarter
/// car's `[vehicle]` section as a dict; and the half car's own keywords.
#[derive(Default)]
struct Vehicle {
    kind: Option<String>,
    section: Option<BTreeMap<String, f64>>,
    half_car: HalfCar,
}

impl Vehicle {
    /// `vehicle` as given: a string is the kind, a dict the `[vehicle]` section.
    fn of(vehicle: Option<&Bound<'_, PyAny>>, half_car: HalfCar) -> PyResult<Self> {
        let Some(v) = vehicle else {
            return Ok(Vehicle {
                half_car,
                ..Vehicle::default()
            });
        };
        if let Ok(kind) = v.extract::<String>() {
            return Ok(Vehicle {
                kind: Some(kind),
                section: None,
                half_car,
            });
        }
        let section = v.extract::<BTreeMap<String, f64>>().map_err(|_| {
            PyValueError::new_err(format!(
                "invalid vehicle: {}; expected \"quarter-car\", \"half-car\" or a dict of the [vehicle] section's numbers",
                v.repr().map_or("?".into(), |r| r.to_string())
            ))
        })?;
        Ok(Vehicle {
            kind: None,
            section: Some(section),
            half_car,
        })
    }
}

/// The half car's keywords, named as its flags (`body_mass` is `--body-mass`), SI units.
#[derive(Default)]
struct HalfCar {
    body_mass: Option<f64>,
    pitch_inertia: Option<f64>,
    front_distance: Option<f64>,
    rear_distance: Option<f64>,
    seat_offset: Option<f64>,
    front_unsprung_mass: Option<f64>,
    rear_unsprung_mass: Option<f64>,
    front_tyre_stiffness: Option<f64>,
    rear_tyre_stiffness: Option<f64>,
}

impl HalfCar {
    /// As the command line's flags read into the half car's settings.
    fn settings(&self) -> HalfCarSettings {
        let axle = |unsprung_mass, tyre_stiffness| AxleSettings {
            unsprung_mass,
            tyre_stiffness,
        };
        HalfCarSettings {
            body_mass: self.body_mass,
            pitch_inertia: self.pitch_inertia,
            a: self.front_distance,
            b: self.rear_distance,
            seat_offset: self.seat_offset,
            front: axle(self.front_unsprung_mass, self.front_tyre_stiffness),
            rear: axle(self.rear_unsprung_mass, self.rear_tyre_stiffness),
        }
    }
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
        if let Some(kind) = &self.vehicle.kind {
            cfg.vehicle_kind = check(parse_kind("vehicle", kind))?;
        }
        if let Some(vehicle) = section("vehicle", self.vehicle.section)? {
            cfg.vehicle = vehicle;
        }
        let half_car = self.vehicle.half_car.settings();
        half_car.apply(&mut cfg.half_car);
        // A keyword of the kind that does not run is refused by its flag, as on the command line.
        let given: Vec<&str> = (half_car.values().into_iter())
            .filter_map(|v| v.value.map(|_| v.flag))
            .collect();
        check(cfg.refuse_unused_in_car(&given))?;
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

/// Bytes the quarter car's arrays take per road and per (design, speed) (six floats and a
/// flag; seven floats and a count): the memory limit of a batch counts them beside the
/// library's own results, which they are made from while both are held.
const QUARTER_CAR_ARRAYS: (usize, usize) = (6 * 8 + 1, 8 * 8);

/// The half car's: per road six floats, five per axle and a flag, and the one per-axle array
/// being filled; per (design, speed) seven floats, five per axle and a count.
const HALF_CAR_ARRAYS: (usize, usize) = ((6 + 2 * 5) * 8 + 1 + 2 * 8, (8 + 2 * 5) * 8);

/// Per-road metrics of a half car's time-domain batch: arrays of shape (designs, speeds, roads),
/// the per-axle ones (designs, speeds, roads, 2), front then rear.
#[pyclass(frozen, module = "suspgpu")]
struct HalfCarPerRoad {
    #[pyo3(get, name = "J")]
    j: Py<PyArray3<f64>>,
    #[pyo3(get, name = "J1")]
    j1: Py<PyArray3<f64>>,
    #[pyo3(get, name = "J2")]
    j2: Py<PyArray3<f64>>,
    #[pyo3(get)]
    a_w: Py<PyArray3<f64>>,
    #[pyo3(get)]
    heave_rms: Py<PyArray3<f64>>,
    #[pyo3(get)]
    pitch_rms: Py<PyArray3<f64>>,
    #[pyo3(get)]
    body_force_rms: Py<PyArray4<f64>>,
    #[pyo3(get)]
    tyre_load_rms: Py<PyArray4<f64>>,
    #[pyo3(get)]
    travel_rms: Py<PyArray4<f64>>,
    #[pyo3(get)]
    travel_peak: Py<PyArray4<f64>>,
    #[pyo3(get)]
    lift_off_fraction: Py<PyArray4<f64>>,
    #[pyo3(get)]
    failed: Py<PyArray3<bool>>,
}

/// A half car's metrics: arrays of shape (designs, speeds), the per-axle ones
/// (designs, speeds, 2), front then rear.
#[pyclass(frozen, module = "suspgpu")]
struct HalfCarResults {
    #[pyo3(get, name = "J")]
    j: Py<PyArray2<f64>>,
    #[pyo3(get, name = "J1")]
    j1: Py<PyArray2<f64>>,
    #[pyo3(get, name = "J2")]
    j2: Py<PyArray2<f64>>,
    #[pyo3(get, name = "J_stderr")]
    j_stderr: Py<PyArray2<f64>>,
    #[pyo3(get)]
    a_w: Py<PyArray2<f64>>,
    #[pyo3(get)]
    heave_rms: Py<PyArray2<f64>>,
    #[pyo3(get)]
    pitch_rms: Py<PyArray2<f64>>,
    #[pyo3(get)]
    body_force_rms: Py<PyArray3<f64>>,
    #[pyo3(get)]
    tyre_load_rms: Py<PyArray3<f64>>,
    #[pyo3(get)]
    travel_rms: Py<PyArray3<f64>>,
    #[pyo3(get)]
    travel_peak: Py<PyArray3<f64>>,
    #[pyo3(get)]
    lift_off_fraction: Py<PyArray3<f64>>,
    #[pyo3(get)]
    ride_frequency: Py<PyArray2<f64>>,
    #[pyo3(get)]
    failed: Py<PyArray2<i64>>,
    #[pyo3(get)]
    speeds: Py<PyArray1<f64>>,
    #[pyo3(get)]
    per_road: Option<Py<HalfCarPerRoad>>,
}

/// One axle's term of a summary.
type AxleTerm = fn(&AxleSummary) -> f64;

/// The per-axle terms, as the arrays name them.
const AXLE_TERMS: [AxleTerm; 5] = [
    |a| a.body_force_rms,
    |a| a.tyre_load_rms,
    |a| a.travel_rms,
    |a| a.travel_peak,
    |a| a.lift_off_fraction,
];

impl HalfCarResults {
    fn new(
        py: Python<'_>,
        e: &HalfCarEvaluation,
        car: &suspgpu::model::HalfCar,
        designs: &[HalfCarDesign],
    ) -> PyResult<Self> {
        let s = [designs.len(), e.speeds.len()];
        let means = e.summary_values();
        let mean = |f: &dyn Fn(&Values) -> f64| shaped(py, means.iter().map(f).collect(), s);
        let axle_mean = |f: AxleTerm| {
            let values = means.iter().flat_map(|v| v.axles.iter().map(f)).collect();
            shaped(py, values, [s[0], s[1], 2])
        };
        let per_road = if e.per_road.is_empty() {
            None
        } else {
            let r = [designs.len(), e.speeds.len(), e.roads];
            let w = &e.weights;
            let of_road = |m| Values::of_road(m, w);
            let road = |f: &dyn Fn(&Values) -> f64| {
                shaped(py, e.per_road.iter().map(|m| f(&of_road(m))).collect(), r)
            };
            let axle_road = |f: AxleTerm| {
                let values = (e.per_road.iter())
                    .flat_map(|m| of_road(m).axles.map(|a| f(&a)))
                    .collect();
                shaped(py, values, [r[0], r[1], r[2], 2])
            };
            let [body, tyre, travel, peak, lift_off] = AXLE_TERMS;
            let failed = e.per_road.iter().map(|m| m.car.failed).collect();
            let p = HalfCarPerRoad {
                j: road(&|v| v.j)?,
                j1: road(&|v| v.j1)?,
                j2: road(&|v| v.j2)?,
                a_w: road(&|v| v.a_w)?,
                heave_rms: road(&|v| v.heave_rms)?,
                pitch_rms: road(&|v| v.pitch_rms)?,
                body_force_rms: axle_road(body)?,
                tyre_load_rms: axle_road(tyre)?,
                travel_rms: axle_road(travel)?,
                travel_peak: axle_road(peak)?,
                lift_off_fraction: axle_road(lift_off)?,
                failed: shaped(py, failed, r)?,
            };
            Some(Py::new(py, p)?)
        };
        let [body, tyre, travel, peak, lift_off] = AXLE_TERMS;
        let ride = designs
            .iter()
            .flat_map(|d| car.ride_frequencies(d))
            .collect();
        let stderr = e.summaries.iter().map(|x| x.summary.j_stderr).collect();
        Ok(HalfCarResults {
            j: mean(&|v| v.j)?,
            j1: mean(&|v| v.j1)?,
            j2: mean(&|v| v.j2)?,
            j_stderr: shaped(py, stderr, s)?,
            a_w: mean(&|v| v.a_w)?,
            heave_rms: mean(&|v| v.heave_rms)?,
            pitch_rms: mean(&|v| v.pitch_rms)?,
            body_force_rms: axle_mean(body)?,
            tyre_load_rms: axle_mean(tyre)?,
            travel_rms: axle_mean(travel)?,
            travel_peak: axle_mean(peak)?,
            lift_off_fraction: axle_mean(lift_off)?,
            ride_frequency: shaped(py, ride, [designs.len(), 2])?,
            failed: shaped(py, means.iter().map(|v| v.failed as i64).collect(), s)?,
            speeds: PyArray1::from_vec(py, e.speeds.clone()).unbind(),
            per_road,
        })
    }
}

/// The genes of one batch as the keywords give them: the quarter car's `ks`, `c`,
/// `damper_scale`, or the half car's per axle.
struct Genes<'py> {
    ks: Option<Bound<'py, PyAny>>,
    c: Option<Bound<'py, PyAny>>,
    damper_scale: Option<Bound<'py, PyAny>>,
    kf: Option<Bound<'py, PyAny>>,
    kr: Option<Bound<'py, PyAny>>,
    cf: Option<Bound<'py, PyAny>>,
    cr: Option<Bound<'py, PyAny>>,
    damper_scale_front: Option<Bound<'py, PyAny>>,
    damper_scale_rear: Option<Bound<'py, PyAny>>,
}

/// The designs of a batch: the quarter car's or the half car's.
enum Designs {
    QuarterCar(Vec<Design>),
    HalfCar(Vec<HalfCarDesign>),
}

impl Genes<'_> {
    /// The designs of `cfg`'s vehicle under `model`: a keyword of the other kind's axles is
    /// refused, as `--kf` is with the quarter car and `--ks` with the half car.
    fn designs(&self, cfg: &Config, model: Model) -> PyResult<Designs> {
        let quarter = [
            ("ks", &self.ks),
            ("c", &self.c),
            ("damper_scale", &self.damper_scale),
        ];
        let half = [
            ("kf", &self.kf),
            ("kr", &self.kr),
            ("cf", &self.cf),
            ("cr", &self.cr),
            ("damper_scale_front", &self.damper_scale_front),
            ("damper_scale_rear", &self.damper_scale_rear),
        ];
        let refuse = |given: &[(&str, &Option<Bound<'_, PyAny>>)], why: &str| match given
            .iter()
            .find(|(_, v)| v.is_some())
        {
            Some((name, _)) => Err(PyValueError::new_err(format!("invalid {name}: {why}"))),
            None => Ok(()),
        };
        match cfg.vehicle_kind {
            VehicleKind::QuarterCar => {
                refuse(&half, "sets an axle of the half car (vehicle=\"half-car\"); the quarter car has one: use ks, c and damper_scale")?;
                let Some(ks) = &self.ks else {
                    return Err(PyValueError::new_err(
                        "invalid ks: missing; the quarter car's designs need ks (N/m)",
                    ));
                };
                let ks = values("ks", "N/m", ks)?;
                let c = optional_values("c", "N s/m", self.c.as_ref())?;
                let scale =
                    optional_values("damper_scale", "(a factor)", self.damper_scale.as_ref())?;
                for (p, column) in [(Parameter::Damping, &c), (Parameter::DamperScale, &scale)] {
                    // The model's refusal, as `eval --designs` refuses the column.
                    if let Some(why) = column.as_ref().and_then(|_| unread(model, None, p)) {
                        return Err(value_error(suspgpu::Error::invalid(
                            p.name(),
                            format!("(with model {})", model.name()),
                            &why,
                        )));
                    }
                }
                Ok(Designs::QuarterCar(check(designs::from_columns(
                    &cfg.vehicle,
                    &ks,
                    c.as_deref(),
                    scale.as_deref(),
                ))?))
            }
            VehicleKind::HalfCar => {
                refuse(&quarter, "is the quarter car's gene, and the half car has one per axle: use kf, kr, cf, cr, damper_scale_front, damper_scale_rear")?;
                let axle = |name: &str, unit: &str, a: &Option<Bound<'_, PyAny>>| {
                    let Some(a) = a else {
                        return Err(PyValueError::new_err(format!(
                            "invalid {name}: missing; the half car's designs need kf and kr (N/m)"
                        )));
                    };
                    values(name, unit, a)
                };
                let (kf, kr) = (axle("kf", "N/m", &self.kf)?, axle("kr", "N/m", &self.kr)?);
                let genes = [
                    (Parameter::Damping, 0, "N s/m", &self.cf),
                    (Parameter::Damping, 1, "N s/m", &self.cr),
                    (
                        Parameter::DamperScale,
                        0,
                        "(a factor)",
                        &self.damper_scale_front,
                    ),
                    (
                        Parameter::DamperScale,
                        1,
                        "(a factor)",
                        &self.damper_scale_rear,
                    ),
                ];
                let mut given = Vec::new();
                for (p, axle, unit, a) in genes {
                    let name = half_car::column(p, axle);
                    if let Some(v) = optional_values(&name, unit, a.as_ref())? {
                        given.push((p, axle, v));
                    }
                }
                let given: Vec<(Parameter, usize, &[f64])> =
                    given.iter().map(|(p, a, v)| (*p, *a, &v[..])).collect();
                Ok(Designs::HalfCar(check(half_car::from_columns(
                    cfg, model, &kf, &kr, &given,
                ))?))
            }
        }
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
        integrator=None, dt=None, precision=None, backend="auto", adapter=None, body_mass=None,
        pitch_inertia=None, front_distance=None, rear_distance=None, seat_offset=None,
        front_unsprung_mass=None, rear_unsprung_mass=None, front_tyre_stiffness=None,
        rear_tyre_stiffness=None))]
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
        vehicle: Option<Bound<'_, PyAny>>,
        damper: Option<BTreeMap<String, f64>>,
        integrator: Option<String>,
        dt: Option<f64>,
        precision: Option<String>,
        backend: &str,
        adapter: Option<String>,
        body_mass: Option<f64>,
        pitch_inertia: Option<f64>,
        front_distance: Option<f64>,
        rear_distance: Option<f64>,
        seat_offset: Option<f64>,
        front_unsprung_mass: Option<f64>,
        rear_unsprung_mass: Option<f64>,
        front_tyre_stiffness: Option<f64>,
        rear_tyre_stiffness: Option<f64>,
    ) -> PyResult<Self> {
        let half_car = HalfCar {
            body_mass,
            pitch_inertia,
            front_distance,
            rear_distance,
            seat_offset,
            front_unsprung_mass,
            rear_unsprung_mass,
            front_tyre_stiffness,
            rear_tyre_stiffness,
        };
        let vehicle = Vehicle::of(vehicle.as_ref(), half_car)?;
        // The car's damping is a gene the MR model does not read: refused as `--c` is.
        let damping = (vehicle.section.as_ref()).and_then(|v| v.get("damping").copied());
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

    /// Every design at every speed over every road, as one batch (the GIL released): the
    /// quarter car's designs (`ks`, `c`, `damper_scale`) or the half car's (`kf`, `kr`, `cf`,
    /// `cr`, `damper_scale_front`, `damper_scale_rear`).
    #[pyo3(signature = (ks=None, c=None, damper_scale=None, *, kf=None, kr=None, cf=None,
        cr=None, damper_scale_front=None, damper_scale_rear=None))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        py: Python<'_>,
        ks: Option<Bound<'_, PyAny>>,
        c: Option<Bound<'_, PyAny>>,
        damper_scale: Option<Bound<'_, PyAny>>,
        kf: Option<Bound<'_, PyAny>>,
        kr: Option<Bound<'_, PyAny>>,
        cf: Option<Bound<'_, PyAny>>,
        cr: Option<Bound<'_, PyAny>>,
        damper_scale_front: Option<Bound<'_, PyAny>>,
        damper_scale_rear: Option<Bound<'_, PyAny>>,
    ) -> PyResult<Py<PyAny>> {
        let genes = Genes {
            ks,
            c,
            damper_scale,
            kf,
            kr,
            cf,
            cr,
            damper_scale_front,
            damper_scale_rear,
        };
        let inner = &self.inner;
        // A panicked batch left no half-written state behind the lock.
        let lock = || inner.lock().unwrap_or_else(|p| p.into_inner());
        match genes.designs(&self.cfg, self.model)? {
            Designs::QuarterCar(designs) => {
                let (road, item) = QUARTER_CAR_ARRAYS;
                let e = py.detach(|| lock().evaluate_holding(&designs, road, item));
                let r = Results::new(py, &check(e)?, designs.len())?;
                Ok(Py::new(py, r)?.into_any())
            }
            Designs::HalfCar(designs) => {
                let (road, item) = HALF_CAR_ARRAYS;
                let e = py.detach(|| lock().evaluate_holding(&designs, road, item));
                let r = HalfCarResults::new(py, &check(e)?, &self.cfg.half_car, &designs)?;
                Ok(Py::new(py, r)?.into_any())
            }
        }
    }

    /// "quarter-car" or "half-car".
    #[getter]
    fn vehicle(&self) -> &'static str {
        self.cfg.vehicle_kind.name()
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

/// The linear model from the road PSD (paper eq. 9), the quarter car's or the half car's
/// (exact with the wheelbase delay): no roads, no backend.
#[pyfunction]
#[pyo3(signature = (ks=None, c=None, speeds=None, road_class=None, psd=None, vehicle=None,
    form="continuous", *, kf=None, kr=None, cf=None, cr=None, body_mass=None,
    pitch_inertia=None, front_distance=None, rear_distance=None, seat_offset=None,
    front_unsprung_mass=None, rear_unsprung_mass=None, front_tyre_stiffness=None,
    rear_tyre_stiffness=None))]
#[allow(clippy::too_many_arguments)]
fn frequency_domain(
    py: Python<'_>,
    ks: Option<Bound<'_, PyAny>>,
    c: Option<Bound<'_, PyAny>>,
    speeds: Option<Bound<'_, PyAny>>,
    road_class: Option<String>,
    psd: Option<String>,
    vehicle: Option<Bound<'_, PyAny>>,
    form: &str,
    kf: Option<Bound<'_, PyAny>>,
    kr: Option<Bound<'_, PyAny>>,
    cf: Option<Bound<'_, PyAny>>,
    cr: Option<Bound<'_, PyAny>>,
    body_mass: Option<f64>,
    pitch_inertia: Option<f64>,
    front_distance: Option<f64>,
    rear_distance: Option<f64>,
    seat_offset: Option<f64>,
    front_unsprung_mass: Option<f64>,
    rear_unsprung_mass: Option<f64>,
    front_tyre_stiffness: Option<f64>,
    rear_tyre_stiffness: Option<f64>,
) -> PyResult<Py<PyAny>> {
    let half_car = HalfCar {
        body_mass,
        pitch_inertia,
        front_distance,
        rear_distance,
        seat_offset,
        front_unsprung_mass,
        rear_unsprung_mass,
        front_tyre_stiffness,
        rear_tyre_stiffness,
    };
    let cfg = Settings {
        speeds: optional_values("speeds", "m/s", speeds.as_ref())?,
        road_class,
        psd,
        vehicle: Vehicle::of(vehicle.as_ref(), half_car)?,
        ..Settings::default()
    }
    .config()?;
    let form: FreqSum = check(parse_kind("form", form))?;
    let genes = Genes {
        ks,
        c,
        damper_scale: None,
        kf,
        kr,
        cf,
        cr,
        damper_scale_front: None,
        damper_scale_rear: None,
    };
    match genes.designs(&cfg, Model::Linear)? {
        Designs::QuarterCar(designs) => {
            let e = py.detach(|| designs::frequency_domain(&cfg, &designs, form));
            Ok(Py::new(py, Results::new(py, &check(e)?, designs.len())?)?.into_any())
        }
        Designs::HalfCar(designs) => {
            let e = py.detach(|| half_car::frequency_domain(&cfg, &designs, form));
            let r = HalfCarResults::new(py, &check(e)?, &cfg.half_car, &designs)?;
            Ok(Py::new(py, r)?.into_any())
        }
    }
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
    m.add_class::<HalfCarResults>()?;
    m.add_class::<HalfCarPerRoad>()?;
    m.add_function(wrap_pyfunction!(frequency_domain, m)?)?;
    m.add_function(wrap_pyfunction!(road, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
