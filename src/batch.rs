//! The one batch layout both evaluators share: a scenario (car, damper, speeds, roads, time
//! grid) prepared once, and a list of items (a design at a speed), each driven over every road
//! realisation. Results are indexed `item * realisations + road`.

use crate::error::{positive, Error, Result};
use crate::model::{BoucWen, Design, Model, QuarterCar, RoadSet};
use crate::sim::block::Grid;
use crate::sim::Integrator;
use rayon::prelude::*;
use std::sync::Arc;

/// Most road samples a prepared scenario may hold (8 bytes each): a guard against a step or
/// road length that would exhaust memory.
const MAX_ROAD_SAMPLES: usize = 500_000_000;

/// Most steps one trajectory may take (a guard against a speed, step or length that could not
/// finish).
const MAX_STEPS: f64 = 1e9;

/// Most rows `road_trace` returns (24 bytes each).
const MAX_TRACE_ROWS: u64 = 100_000_000;

/// Everything the time-domain runs of a study share.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub model: Model,
    pub car: QuarterCar,
    pub damper: BoucWen,
    /// Vehicle speeds, m/s.
    pub speeds: Vec<f64>,
    pub roads: Arc<RoadSet>,
    /// Measured road length L, m (T = L / v).
    pub length: f64,
    /// Road driven before measuring starts, m (0: measure from rest, as the paper).
    pub warmup: f64,
    pub integrator: Integrator,
    /// Largest step, s; the step is T / ceil(T / dt_max).
    pub dt_max: f64,
    /// Road amplitude factor per speed slot (empty: 1 at every slot): a slot of another road
    /// class reads the same realisations scaled by its amplitude ratio (common random numbers).
    pub road_scale: Vec<f64>,
}

/// One road realisation at the nodes of a time grid.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadTrace {
    /// Step, s.
    pub dt: f64,
    /// Time, s.
    pub t: Vec<f64>,
    /// Distance driven x = v t, m.
    pub x: Vec<f64>,
    /// Road height z_r(x), m.
    pub z: Vec<f64>,
}

/// A design at one of the scenario's speeds (index into `Scenario::speeds`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Item {
    pub design: Design,
    pub speed: usize,
}

/// A scenario with its time grids and its roads sampled at every half step, per speed and
/// realisation: built once, read by every item of every batch, never changed.
#[derive(Debug)]
pub struct Prepared {
    /// Unique per `prepare` call: evaluators key their caches (uploaded road tables) on it.
    pub id: u64,
    pub scenario: Scenario,
    /// Time grid per speed.
    pub grids: Vec<Grid>,
    /// z_r (m) at t = k dt / 2, k = 0..=2·total steps, as `[speed][road]`; private so that
    /// nothing changes them behind the `id` caches are keyed on.
    samples: Vec<Vec<Vec<f64>>>,
}

impl Scenario {
    pub fn validate(&self) -> Result<()> {
        self.car.validate()?;
        if self.model == Model::Mr {
            self.damper.validate()?;
            if self.integrator == Integrator::ExactW {
                self.damper.validate_exact_w()?;
            }
        }
        if self.speeds.is_empty() {
            return Err(Error::invalid(
                "speeds",
                "(none)",
                "need at least one speed",
            ));
        }
        for &v in &self.speeds {
            positive("speed", v, "m/s")?;
        }
        positive("road length", self.length, "m")?;
        crate::error::non_negative("warm-up length", self.warmup, "m")?;
        positive("dt", self.dt_max, "s")?;
        for &v in &self.speeds {
            let steps = (self.warmup + self.length) / v / self.dt_max;
            if steps.is_nan() || steps > MAX_STEPS {
                return Err(Error::invalid(
                    "speed",
                    format!("{v:?} m/s"),
                    &format!(
                        "{:?} m at dt {:?} s takes {steps:.3e} steps at this speed, at most {MAX_STEPS:e}: use a higher speed, a shorter road or a larger dt",
                        self.warmup + self.length,
                        self.dt_max
                    ),
                ));
            }
        }
        if !self.road_scale.is_empty() && self.road_scale.len() != self.speeds.len() {
            return Err(Error::invalid(
                "road scale",
                self.road_scale.len(),
                &format!("needs one factor per speed slot ({})", self.speeds.len()),
            ));
        }
        if self.roads.is_empty() {
            return Err(Error::invalid("roads", 0, "need at least 1 realisation"));
        }
        let need = self.warmup + self.length;
        for p in &self.roads.profiles {
            if p.length() < need {
                return Err(Error::invalid(
                    "road length",
                    need,
                    &format!("the road profile is only {:.3} m long", p.length()),
                ));
            }
        }
        Ok(())
    }

    /// The time grid at speed `v`.
    pub fn grid(&self, v: f64) -> Grid {
        let duration = self.length / v;
        let steps = (duration / self.dt_max).ceil().max(1.0);
        let dt = duration / steps;
        let warm_steps = (self.warmup / v / dt).ceil();
        Grid {
            dt,
            steps: steps as u64,
            warm_steps: warm_steps as u64,
        }
    }

    /// Realisation `index` as the run reads it at speed `speed` (m/s): the road at the nodes of
    /// that speed's time grid (warm-up included).
    pub fn road_trace(&self, speed: f64, index: usize) -> Result<RoadTrace> {
        self.validate()?;
        positive("speed", speed, "m/s")?;
        let Some(profile) = self.roads.profiles.get(index) else {
            return Err(Error::invalid(
                "realisation",
                index,
                &format!(
                    "the road has {} realisation(s): use 0..{} (or more roads)",
                    self.roads.len(),
                    self.roads.len() - 1
                ),
            ));
        };
        let grid = self.grid(speed);
        if grid.total_steps() >= MAX_TRACE_ROWS {
            return Err(Error::invalid(
                "dt",
                self.dt_max,
                &format!(
                    "the trace would have {} rows, at most {MAX_TRACE_ROWS}: use a larger dt or a shorter road",
                    grid.total_steps() + 1
                ),
            ));
        }
        let t: Vec<f64> = (0..=grid.total_steps())
            .map(|k| k as f64 * grid.dt)
            .collect();
        let x: Vec<f64> = t.iter().map(|t| speed * t).collect();
        let z = x.iter().map(|&x| profile.at(x)).collect();
        Ok(RoadTrace {
            dt: grid.dt,
            t,
            x,
            z,
        })
    }

    /// Validates the scenario, builds its grids and samples its roads.
    pub fn prepare(self) -> Result<Prepared> {
        self.validate()?;
        let grids: Vec<Grid> = self.speeds.iter().map(|&v| self.grid(v)).collect();
        // The warm-up is rounded up to whole steps: the run reads the road that far.
        let reach = self
            .speeds
            .iter()
            .zip(&grids)
            .map(|(&v, g)| v * g.dt * g.total_steps() as f64)
            .fold(0.0, f64::max);
        if let Some(p) = self.roads.profiles.iter().find(|p| p.length() < reach) {
            return Err(Error::invalid(
                "road length",
                format!("{reach:.3} m (warm-up, rounded to whole steps, plus measured length)"),
                &format!("the road profile is only {:.3} m long", p.length()),
            ));
        }
        let count: f64 = grids
            .iter()
            .map(|g| (2 * g.total_steps() + 1) as f64 * self.roads.len() as f64)
            .sum();
        if count > MAX_ROAD_SAMPLES as f64 {
            return Err(Error::invalid(
                "dt",
                self.dt_max,
                &format!(
                    "the runs would need {count:.3e} road samples (at most {MAX_ROAD_SAMPLES}): use a larger dt, fewer roads or a shorter road"
                ),
            ));
        }
        // Every (speed, road) table in one parallel pass.
        let roads = self.roads.len();
        let mut tables: Vec<Vec<f64>> = (0..grids.len() * roads)
            .into_par_iter()
            .map(|t| {
                let (speed, road) = (t / roads, t % roads);
                let g = &grids[speed];
                let half = self.speeds[speed] * g.dt / 2.0;
                let table = self.roads.profiles[road]
                    .sample_uniform(half, 2 * g.total_steps() as usize + 1);
                match self.road_scale.get(speed) {
                    Some(&k) if k != 1.0 => table.into_iter().map(|z| k * z).collect(),
                    _ => table,
                }
            })
            .collect();
        let samples = (0..grids.len())
            .map(|_| tables.drain(..roads).collect())
            .collect();
        static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        Ok(Prepared {
            id: NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
            scenario: self,
            grids,
            samples,
        })
    }
}

impl Prepared {
    /// Road samples as `[speed][road]`: z_r (m) at every half step of the speed's grid.
    pub fn samples(&self) -> &[Vec<Vec<f64>>] {
        &self.samples
    }

    pub fn realisations(&self) -> usize {
        self.scenario.roads.len()
    }

    /// Checks the items of a batch against the scenario.
    pub fn check_items(&self, items: &[Item]) -> Result<()> {
        for it in items {
            if it.speed >= self.grids.len() {
                return Err(Error::invalid(
                    "speed index",
                    it.speed,
                    &format!("the scenario has {} speeds", self.grids.len()),
                ));
            }
            it.design.validate()?;
        }
        Ok(())
    }

    /// Trajectory-steps a batch of `items` integrates (the throughput unit).
    pub fn trajectory_steps(&self, items: &[Item]) -> u64 {
        items
            .iter()
            .map(|it| self.grids[it.speed].total_steps())
            .sum::<u64>()
            * self.realisations() as u64
    }
}
