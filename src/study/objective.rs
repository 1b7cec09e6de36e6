//! Bulk objectives: a population of (design, speed) items scored in one call, as argmin's
//! `bulk_cost`. The time domain integrates every item over the prepared road realisations on an
//! [`Evaluator`]; the frequency domain computes the linear model's response from the road PSD.
//! The executor and the post-processing see only this trait.

use super::single::frequency_domain_summary;
use crate::batch::{Item, Prepared, Scenario};
use crate::config::Method;
use crate::error::Result;
use crate::eval::Evaluator;
use crate::model::frequency::FreqSum;
use crate::model::objective::Summary;
use crate::model::road::Harmonics;
use crate::model::{Metrics, QuarterCar, RoadPsd, Weights};
use serde::{Deserialize, Serialize};

/// Per-realisation metrics of a batch, indexed `item * roads + road`.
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
    /// Every item of `items` under `weights`.
    fn evaluate(&mut self, items: &[Item], weights: &Weights) -> Result<Scores>;
    /// The items re-run at half the step: the estimated integration error; None where nothing
    /// is integrated.
    fn half_step_check(&mut self, items: &[Item]) -> Result<Option<AccuracyCheck>>;
    /// Trajectories integrated so far (the half-step check's included).
    fn trajectories(&self) -> u64;
    /// Counts `items` evaluated before a resume as integrated (their costs are replayed).
    fn replayed(&mut self, items: usize);
}

/// The time domain: items integrated over the prepared realisations.
pub struct TimeDomain<'a> {
    evaluator: &'a mut dyn Evaluator,
    prepared: &'a Prepared,
    trajectories: u64,
}

impl<'a> TimeDomain<'a> {
    pub fn new(evaluator: &'a mut dyn Evaluator, prepared: &'a Prepared) -> Self {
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

    fn evaluate(&mut self, items: &[Item], weights: &Weights) -> Result<Scores> {
        let metrics = self.evaluator.evaluate(self.prepared, items)?;
        self.trajectories += metrics.len() as u64;
        let per_road = PerRoad {
            roads: self.prepared.realisations(),
            metrics,
        };
        Ok(Scores {
            summaries: (0..items.len())
                .map(|i| Summary::of(per_road.item(i), weights))
                .collect(),
            per_road: Some(per_road),
        })
    }

    fn half_step_check(&mut self, items: &[Item]) -> Result<Option<AccuracyCheck>> {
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

/// The linear model from the road PSD (paper eq. 9).
pub struct FrequencyDomain<'a> {
    pub car: &'a QuarterCar,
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

    fn evaluate(&mut self, items: &[Item], weights: &Weights) -> Result<Scores> {
        let summaries = items
            .iter()
            .map(|it| {
                frequency_domain_summary(
                    self.car,
                    &it.design,
                    &self.psd[it.speed],
                    &self.harmonics,
                    self.speeds[it.speed],
                    self.form,
                    weights,
                )
            })
            .collect::<Result<_>>()?;
        Ok(Scores {
            summaries,
            per_road: None,
        })
    }

    fn half_step_check(&mut self, _: &[Item]) -> Result<Option<AccuracyCheck>> {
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
    coarse: &Prepared,
    items: &[Item],
    sample: usize,
) -> Result<AccuracyCheck> {
    let scenario = &coarse.scenario;
    let stride = items.len().div_ceil(sample.max(1)).max(1);
    let picked: Vec<Item> = items.iter().step_by(stride).copied().collect();
    let fine = Scenario {
        dt_max: scenario.dt_max / 2.0,
        ..scenario.clone()
    }
    .prepare()?;
    let a = evaluator.evaluate(coarse, &picked)?;
    let b = evaluator.evaluate(&fine, &picked)?;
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
