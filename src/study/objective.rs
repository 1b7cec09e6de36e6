//! Bulk objectives: a population of (design, speed) items scored in one call, as argmin's
//! `bulk_cost`. The time domain integrates every item over the prepared road realisations on an
//! [`Evaluator`]; the frequency domain computes the linear model's response from the road PSD.
//! The executor and the post-processing see only this trait.

use crate::batch::{
    check_results, check_results_of, Chunked, Item, MetricSet, Scenario, TABLE_MEMORY,
};
use crate::config::{Config, Genome, Method};
use crate::error::Error;
use crate::error::Result;
use crate::eval::Evaluator;
use crate::model::frequency::frequency_domain_summary;
use crate::model::frequency::FreqSum;
use crate::model::half_car::frequency::{self as half_car_frequency, HalfCarSummary};
use crate::model::objective::Summary;
use crate::model::road::Harmonics;
use crate::model::space::VehicleDesign;
use crate::model::{HalfCarMetrics, Metrics, RoadPsd, RoadSet, Vehicle, Weights};
use crate::optim::OptimizerKind;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What a study's time-domain runs hold at most, estimated before any of them runs.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryPlan {
    /// Road chunks per batch (1: prepared once and kept).
    pub chunks: usize,
    /// Road tables of one chunk, bytes (at most [`TABLE_MEMORY`]; twice the realisations'
    /// share in the half-step check, which has as many bytes a chunk).
    pub table_bytes: f64,
    /// Per-road metrics of the largest batch, bytes (at most [`crate::batch::RESULT_MEMORY`]).
    pub result_bytes: f64,
}

/// The memory of `config`'s time-domain runs on `roads` (with a target interval, on up to its
/// `max_roads`), refused with the estimate and the limit when a batch's per-road metrics or
/// one realisation's tables (at half the step, for the check) would not fit. None when no run
/// integrates in time.
pub fn memory_plan(config: &Config, roads: &Arc<RoadSet>) -> Result<Option<MemoryPlan>> {
    let Some(model) =
        (config.study.models.list().into_iter()).find(|&m| config.study.method(m) == Method::Time)
    else {
        return Ok(None);
    };
    // One table per (speed, class) slot.
    let slots: Vec<usize> = config.slots().iter().map(|&(speed, _)| speed).collect();
    let scenario = config.with_speeds(&slots)?.scenario(model, roads.clone())?;
    scenario.validate()?;
    let fine = Scenario {
        dt_max: scenario.dt_max / 2.0,
        ..scenario.clone()
    };
    fine.roads_per_chunk(TABLE_MEMORY)?;
    let chunk = scenario.roads_per_chunk(TABLE_MEMORY)?;
    let realisations = match config.study.target_ci {
        Some(_) => config.study.max_roads.max(roads.len()),
        None => roads.len(),
    };
    // Per slot: a generation (the GA's population), the bootstrap's scan of k_s, or the
    // optimum beside the classic design.
    let search = &config.search;
    let population = match search.optimizer {
        OptimizerKind::Ga => search.ga.population,
        OptimizerKind::Brent => 1,
    };
    // The half car's scan is a grid over k_f and k_r, and a batch holds its per-road metrics
    // beside the car's.
    let (scan, metrics_size) = match scenario.vehicle {
        Vehicle::QuarterCar(_) => (search.scan_points, std::mem::size_of::<Metrics>()),
        Vehicle::HalfCar(_) => (
            search.scan_points.pow(2),
            std::mem::size_of::<(HalfCarMetrics, Metrics)>(),
        ),
    };
    let scan = match search.genome {
        Genome::Stiffness => scan,
        Genome::StiffnessDamping | Genome::StiffnessControl => 0,
    };
    let items = slots.len() * population.max(scan).max(2);
    match scenario.vehicle {
        Vehicle::QuarterCar(_) => {
            check_results(items, realisations, 1, "the study's largest batch")?
        }
        Vehicle::HalfCar(_) => check_results_of::<(HalfCarMetrics, Metrics)>(
            items,
            realisations,
            1,
            "the study's largest batch",
        )?,
    }
    Ok(Some(MemoryPlan {
        chunks: realisations.div_ceil(chunk),
        table_bytes: chunk as f64 * scenario.table_bytes_per_road()?,
        result_bytes: (items * realisations * metrics_size) as f64,
    }))
}

/// What a study's objectives score: one vehicle's design at one speed.
pub type StudyItem = Item<VehicleDesign>;

/// Per-realisation metrics of a batch, indexed `item * roads + road` (the half car's: the
/// car's terms).
#[derive(Clone, Debug)]
pub struct PerRoad {
    pub roads: usize,
    pub metrics: Vec<Metrics>,
}

impl PerRoad {
    /// The realisations of item `i`.
    pub fn item(&self, i: usize) -> &[Metrics] {
        &self.metrics[i * self.roads..(i + 1) * self.roads]
    }
}

/// The scores of a batch of items.
#[derive(Clone, Debug)]
pub struct Scores {
    /// Per item: the means over the realisations (or the frequency-domain values).
    pub summaries: Vec<Summary>,
    /// Time domain: every realisation of every item; None in the frequency domain.
    pub per_road: Option<PerRoad>,
}

/// Scores a population of items in one call.
pub trait BulkObjective {
    /// How J is computed.
    fn method(&self) -> Method;
    /// Every item of `items` under `weights`, with the metrics of `set` (a time-domain batch
    /// holds NaN in those it lacks; J under `weights` must not read them: refused).
    fn evaluate(
        &mut self,
        items: &[StudyItem],
        weights: &Weights,
        set: MetricSet,
    ) -> Result<Scores>;
    /// The items re-run at half the step: the estimated integration error; None where nothing
    /// is integrated.
    fn half_step_check(&mut self, items: &[StudyItem]) -> Result<Option<AccuracyCheck>>;
    /// Trajectories integrated so far (the half-step check's included).
    fn trajectories(&self) -> u64;
    /// Counts `items` evaluated before a resume as integrated (their costs are replayed).
    fn replayed(&mut self, items: usize);
}

/// The time domain: items integrated over the realisations, chunk by chunk when their road
/// tables do not fit [`TABLE_MEMORY`] at once.
pub struct TimeDomain<'a> {
    evaluator: &'a mut dyn Evaluator,
    prepared: &'a Chunked,
    trajectories: u64,
}

impl<'a> TimeDomain<'a> {
    pub fn new(evaluator: &'a mut dyn Evaluator, prepared: &'a Chunked) -> Self {
        TimeDomain {
            evaluator,
            prepared,
            trajectories: 0,
        }
    }
}

impl BulkObjective for TimeDomain<'_> {
    fn method(&self) -> Method {
        Method::Time
    }

    fn evaluate(
        &mut self,
        items: &[StudyItem],
        weights: &Weights,
        set: MetricSet,
    ) -> Result<Scores> {
        set.check(weights)?;
        let (metrics, summaries) =
            evaluate_vehicle(&mut *self.evaluator, self.prepared, items, set, weights)?;
        self.trajectories += metrics.len() as u64;
        Ok(Scores {
            summaries,
            per_road: Some(PerRoad {
                roads: self.prepared.realisations(),
                metrics,
            }),
        })
    }

    fn half_step_check(&mut self, items: &[StudyItem]) -> Result<Option<AccuracyCheck>> {
        let check = check_accuracy(&mut *self.evaluator, self.prepared, items, items.len())?;
        self.trajectories += 2 * check.trajectories as u64;
        Ok(Some(check))
    }

    fn trajectories(&self) -> u64 {
        self.trajectories
    }

    fn replayed(&mut self, items: usize) {
        self.trajectories += (items * self.prepared.realisations()) as u64;
    }
}

/// `items` integrated on the scenario's vehicle: the car's per-road metrics (indexed
/// `item * roads + road`) and each item's summary under `weights` (the half car's with its body
/// and axles). An item of another vehicle is an error.
fn evaluate_vehicle(
    evaluator: &mut dyn Evaluator,
    prepared: &Chunked,
    items: &[StudyItem],
    set: MetricSet,
    weights: &Weights,
) -> Result<(Vec<Metrics>, Vec<Summary>)> {
    let roads = prepared.realisations().max(1);
    match prepared.scenario().vehicle {
        Vehicle::QuarterCar(_) => {
            let items = items_of(items, VehicleDesign::quarter_car)?;
            let metrics = prepared.evaluate_set(evaluator, &items, set)?;
            let summaries = (metrics.chunks(roads))
                .map(|m| Summary::of(m, weights))
                .collect();
            Ok((metrics, summaries))
        }
        Vehicle::HalfCar(_) => {
            let items = items_of(items, VehicleDesign::half_car)?;
            let metrics = prepared.evaluate_half_car(evaluator, &items, set)?;
            let summaries = (metrics.chunks(roads))
                .map(|m| HalfCarSummary::of(m, weights).into())
                .collect();
            Ok((metrics.iter().map(|m| m.car).collect(), summaries))
        }
    }
}

/// The items with `pick`'s design, an error for a design of another vehicle.
fn items_of<D: Copy>(
    items: &[StudyItem],
    pick: fn(&VehicleDesign) -> Option<&D>,
) -> Result<Vec<Item<D>>> {
    items
        .iter()
        .map(|it| match pick(&it.design) {
            Some(&design) => Ok(Item {
                design,
                speed: it.speed,
            }),
            None => Err(another_vehicle(&it.design)),
        })
        .collect()
}

/// A design given to a batch of another vehicle: a study's own error, named.
fn another_vehicle(design: &VehicleDesign) -> Error {
    let kind = match design {
        VehicleDesign::QuarterCar(_) => "quarter-car",
        VehicleDesign::HalfCar(_) => "half-car",
    };
    Error::invalid(
        "design",
        format!("of the {kind}"),
        "is another vehicle's than the batch's: a study evaluates one vehicle",
    )
}

/// The linear model from the road PSD (paper eq. 9; the half car's, MODEL.md §9).
pub struct FrequencyDomain<'a> {
    pub vehicle: Vehicle,
    /// The road PSD per slot, indexed by `Item::speed` (a slot's road class sets its level).
    pub psd: Vec<RoadPsd>,
    pub harmonics: Harmonics,
    pub form: FreqSum,
    /// m/s, indexed by `Item::speed`.
    pub speeds: &'a [f64],
}

impl BulkObjective for FrequencyDomain<'_> {
    fn method(&self) -> Method {
        Method::Freq
    }

    /// Every metric, whatever `set` asks: the closed form has them all.
    fn evaluate(
        &mut self,
        items: &[StudyItem],
        weights: &Weights,
        _set: MetricSet,
    ) -> Result<Scores> {
        let summaries = items
            .iter()
            .map(|it| {
                crate::signal::check()?;
                let (psd, v) = (&self.psd[it.speed], self.speeds[it.speed]);
                let (h, form) = (&self.harmonics, self.form);
                match (&self.vehicle, &it.design) {
                    (Vehicle::QuarterCar(car), VehicleDesign::QuarterCar(d)) => {
                        frequency_domain_summary(car, d, psd, h, v, form, weights)
                    }
                    (Vehicle::HalfCar(car), VehicleDesign::HalfCar(d)) => {
                        half_car_frequency::frequency_domain_summary(
                            car, d, psd, h, v, form, weights,
                        )
                        .map(Summary::from)
                    }
                    (_, d) => Err(another_vehicle(d)),
                }
            })
            .collect::<Result<_>>()?;
        Ok(Scores {
            summaries,
            per_road: None,
        })
    }

    fn half_step_check(&mut self, _: &[StudyItem]) -> Result<Option<AccuracyCheck>> {
        Ok(None)
    }

    fn trajectories(&self) -> u64 {
        0
    }

    fn replayed(&mut self, _: usize) {}
}

/// The estimated integration error of a sample of items: each re-run at half the step.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AccuracyCheck {
    /// Trajectories re-run.
    pub trajectories: usize,
    /// Largest relative change of J1 and of J2 when the step is halved (NaN if one was NaN).
    #[serde(deserialize_with = "crate::serde_float::nan_if_null")]
    pub max_rel_change_j1: f64,
    #[serde(deserialize_with = "crate::serde_float::nan_if_null")]
    pub max_rel_change_j2: f64,
    /// Trajectories that failed at either step.
    pub failed: usize,
}

impl AccuracyCheck {
    /// The larger change of two checks, with their trajectories and failures added.
    pub fn worst(a: Option<Self>, b: Option<Self>) -> Option<Self> {
        let max_nan = |x: f64, y: f64| {
            if x.is_nan() || y.is_nan() {
                f64::NAN
            } else {
                x.max(y)
            }
        };
        match (a, b) {
            (Some(a), Some(b)) => Some(AccuracyCheck {
                trajectories: a.trajectories + b.trajectories,
                max_rel_change_j1: max_nan(a.max_rel_change_j1, b.max_rel_change_j1),
                max_rel_change_j2: max_nan(a.max_rel_change_j2, b.max_rel_change_j2),
                failed: a.failed + b.failed,
            }),
            (a, b) => a.or(b),
        }
    }
}

/// Re-runs up to `sample` items at half the step and compares J1 and J2 (each trajectory, over
/// every road). A failed trajectory is counted, never compared; a NaN change propagates.
pub fn check_accuracy(
    evaluator: &mut dyn Evaluator,
    coarse: &Chunked,
    items: &[StudyItem],
    sample: usize,
) -> Result<AccuracyCheck> {
    let scenario = coarse.scenario();
    let stride = items.len().div_ceil(sample.max(1)).max(1);
    let picked: Vec<StudyItem> = items.iter().step_by(stride).copied().collect();
    let fine = Scenario {
        dt_max: scenario.dt_max / 2.0,
        ..scenario.clone()
    }
    .chunked(TABLE_MEMORY)?;
    let set = MetricSet::Unweighted;
    let weights = Weights::default();
    let (a, _) = evaluate_vehicle(evaluator, coarse, &picked, set, &weights)?;
    let (b, _) = evaluate_vehicle(evaluator, &fine, &picked, set, &weights)?;
    let mut check = AccuracyCheck {
        trajectories: a.len(),
        max_rel_change_j1: 0.0,
        max_rel_change_j2: 0.0,
        failed: 0,
    };
    let worst = |acc: f64, x: f64, y: f64| {
        let change = ((x - y) / y).abs();
        if change.is_nan() || acc.is_nan() {
            f64::NAN
        } else {
            acc.max(change)
        }
    };
    for (x, y) in a.iter().zip(&b) {
        if x.failed || y.failed {
            check.failed += 1;
            continue;
        }
        check.max_rel_change_j1 = worst(check.max_rel_change_j1, x.j1, y.j1);
        check.max_rel_change_j2 = worst(check.max_rel_change_j2, x.j2, y.j2);
    }
    Ok(check)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Speeds;
    use crate::eval::cpu::CpuEvaluator;
    use crate::model::Model;
    use crate::sim::Precision;

    /// A 30 m study of 4 roads at two speeds.
    fn config() -> Config {
        let mut c = Config::default();
        c.road.realisations = 4;
        c.road.length = 30.0;
        c.speeds = Speeds::parse("15,30").unwrap();
        c
    }

    /// The objective over roads in chunks (a budget of one road's tables: 4 chunks) scores
    /// a population as over the roads prepared whole: the same per-road metrics, in order,
    /// and so the same means.
    #[test]
    fn the_time_domain_in_chunks_scores_as_unchunked() {
        let c = config();
        let roads = Arc::new(c.road.build().unwrap());
        let scenario = c.scenario(Model::Mr, roads).unwrap();
        let per_road = scenario.table_bytes_per_road().unwrap() as usize;
        let chunked = scenario.clone().chunked(per_road).unwrap();
        let whole = scenario.chunked(TABLE_MEMORY).unwrap();
        assert_eq!((chunked.chunks(), whole.chunks()), (4, 1));
        let designs = [9_000.0, 21_000.0, 35_000.0].map(|ks| c.vehicle_design(ks));
        let items: Vec<StudyItem> = designs
            .iter()
            .flat_map(|&design| (0..2).map(move |speed| Item { design, speed }))
            .collect();
        let mut cpu = CpuEvaluator::new(Precision::F64);
        let a = TimeDomain::new(&mut cpu, &chunked)
            .evaluate(&items, &c.weights, MetricSet::All)
            .unwrap();
        let mut cpu = CpuEvaluator::new(Precision::F64);
        let b = TimeDomain::new(&mut cpu, &whole)
            .evaluate(&items, &c.weights, MetricSet::All)
            .unwrap();
        let (pa, pb) = (a.per_road.unwrap(), b.per_road.unwrap());
        assert_eq!(pa.metrics.len(), items.len() * 4);
        assert!(pb
            .metrics
            .iter()
            .all(|m| !m.failed && m.j1 > 0.0 && m.j2 > 0.0));
        assert_eq!(pa.metrics, pb.metrics);
        assert!(a.summaries.iter().all(|s| s.j.is_finite()));
        assert_eq!(a.summaries, b.summaries);
    }

    /// `--roads 100000 --speeds 20 --population 8` fits: its tables come in chunks of at most
    /// TABLE_MEMORY, counted here from the grid (100 m at 20 m/s, dt 1 ms: 5000 steps,
    /// 10 001 half-step samples of 8 B a road), and its largest batch is the bootstrap's scan.
    #[test]
    fn a_study_of_100000_roads_is_planned_in_chunks_within_the_limits() {
        let mut c = Config::default();
        c.road.realisations = 100_000;
        c.speeds = Speeds::parse("20").unwrap();
        c.search.ga.population = 8;
        let roads = Arc::new(c.road.build().unwrap());
        let plan = memory_plan(&c, &roads)
            .unwrap()
            .expect("the MR model runs in time");
        let steps = (c.road.length / 20.0 / c.integration.dt_max(None)).ceil();
        let per_road = 8.0 * (2.0 * steps + 1.0);
        let per_chunk = (TABLE_MEMORY as f64 / per_road).floor();
        assert_eq!(plan.chunks, (100_000.0 / per_chunk).ceil() as usize);
        assert!(plan.chunks > 1);
        assert_eq!(plan.table_bytes, per_chunk * per_road);
        assert!(plan.table_bytes <= TABLE_MEMORY as f64);
        let scan = c.search.scan_points as f64;
        assert_eq!(
            plan.result_bytes,
            scan * 100_000.0 * std::mem::size_of::<Metrics>() as f64
        );
        // Ten times the roads at five speeds would not fit: refused with the estimate.
        c.road.realisations = 1_000_000;
        c.speeds = Speeds::parse("10:30").unwrap();
        let roads = Arc::new(c.road.build().unwrap());
        let err = memory_plan(&c, &roads).unwrap_err().to_string();
        assert!(err.contains("GB, above the limit"), "{err}");
    }
}
