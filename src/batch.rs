//! The one batch layout both evaluators share: a scenario (car, damper, speeds, roads, time
//! grid) prepared once, and a list of items (a design at a speed), each driven over every road
//! realisation. Results are indexed `item * realisations + road`.

use crate::error::{positive, Error, Result};
use crate::model::spencer::Semiactive;
use crate::model::{
    BoucWen, Design, HalfCarDesign, Metrics, Model, QuarterCar, RoadProfile, RoadSet, Vehicle,
    VehicleKind,
};
use crate::sim::block::Grid;
use crate::sim::dispatch::StepperKind;
use crate::sim::kernel::{Lane, Shared};
use crate::sim::trace::{record, TraceNode};
use crate::sim::Integrator;
use rayon::prelude::*;
use std::sync::Arc;

/// Most road samples one [`Scenario::prepare`] may hold (8 bytes each): a guard against a step
/// or road length that would exhaust memory. Studies, benches and `eval --designs` prepare
/// in chunks of [`TABLE_MEMORY`] instead.
const MAX_ROAD_SAMPLES: usize = 500_000_000;

/// Most memory the road tables of one prepared chunk may take, bytes: roads that do not fit
/// are prepared and evaluated chunk by chunk, so that memory stays bounded whatever their
/// number (the tables of 10^5 roads at 20 m/s over 100 m are 8 GB).
pub const TABLE_MEMORY: usize = 1 << 29;

/// Most memory the per-road metrics of one batch may take, bytes (72 a trajectory of the quarter
/// car, 232 of the half car): they are all kept, for the means, the bootstrap and the paired
/// standard errors.
pub const RESULT_MEMORY: usize = 1 << 31;

/// Refuses a batch of `items` × `roads` trajectories whose per-road metrics (`copies` sets of
/// them at once) would not fit [`RESULT_MEMORY`]; `what` names the batch.
pub fn check_results(items: usize, roads: usize, copies: usize, what: &str) -> Result<()> {
    check_results_of::<Metrics>(items, roads, copies, what)
}

/// [`check_results`] for per-road results of type `M` (a half car's, say).
pub fn check_results_of<M>(items: usize, roads: usize, copies: usize, what: &str) -> Result<()> {
    let need = items as f64 * roads as f64 * copies as f64 * std::mem::size_of::<M>() as f64;
    if need > RESULT_MEMORY as f64 {
        return Err(Error::invalid(
            "roads",
            roads,
            &format!(
                "{what}: {items} items × {roads} roads{} of per-road metrics need {:.2} GB, above the limit of {:.2} GB: use fewer roads, speeds or items",
                if copies > 1 { format!(" × {copies}") } else { String::new() },
                need / 1e9,
                RESULT_MEMORY as f64 / 1e9
            ),
        ));
    }
    Ok(())
}

/// Steps of a grid over `duration` s with steps of at most `dt_max` s: ceil(duration / dt_max),
/// at least 1, so that the grid ends exactly at the duration.
pub fn grid_steps(duration: f64, dt_max: f64) -> f64 {
    (duration / dt_max).ceil().max(1.0)
}

/// Most steps one trajectory may take (a guard against a speed, step or length that could not
/// finish).
const MAX_STEPS: f64 = 1e9;

/// Largest η·dt the coil lag's RK4 step stays stable at (the real-axis RK4 limit is 2.785).
const MAX_COIL_LAG_STEP: f64 = 2.78;

/// Most rows `road_trace` returns (24 bytes each).
const MAX_TRACE_ROWS: u64 = 100_000_000;

/// Everything the time-domain runs of a study share.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub model: Model,
    /// The quarter car or the half car: every item of a batch has a design of its kind.
    pub vehicle: Vehicle,
    /// The damper at every corner (linear model: unused).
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

pub use crate::sim::MetricSet;

/// A design at one of the scenario's speeds (index into `Scenario::speeds`): a quarter car's
/// [`Design`] or a half car's [`HalfCarDesign`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Item<D = Design> {
    pub design: D,
    pub speed: usize,
}

/// The designs of a vehicle's `N` corners: what an item of its batch carries.
pub trait CornerDesigns<const N: usize>: Copy + Send + Sync {
    fn corners(&self) -> [Design; N];
    fn validate(&self) -> Result<()>;
}

impl CornerDesigns<1> for Design {
    fn corners(&self) -> [Design; 1] {
        [*self]
    }
    fn validate(&self) -> Result<()> {
        Design::validate(self)
    }
}

impl CornerDesigns<2> for HalfCarDesign {
    fn corners(&self) -> [Design; 2] {
        self.axles
    }
    fn validate(&self) -> Result<()> {
        HalfCarDesign::validate(self)
    }
}

/// A scenario with its time grids and its roads (all, or a chunk of consecutive ones) sampled
/// at every half step, per speed and realisation: built once, read by every item of every
/// batch, never changed.
#[derive(Debug)]
pub struct Prepared {
    /// Unique per `prepare` call: evaluators key their caches (uploaded road tables) on it.
    pub id: u64,
    pub scenario: Scenario,
    /// Time grid per speed.
    pub grids: Vec<Grid>,
    /// z_r (m) under each corner at t = k dt / 2, k = 0..=2·total steps, as
    /// `[corner][speed][road]` (road counted from the chunk's first); private so that nothing
    /// changes them behind the `id` caches are keyed on.
    samples: Vec<Vec<Vec<Vec<f64>>>>,
}

/// A scenario ready to evaluate over all its roads: prepared once and kept when its tables fit
/// the budget, else prepared chunk by chunk at every batch (the profiles rebuilt from their
/// phases), with the same per-road results in the same order.
#[derive(Debug)]
pub struct Chunked {
    scenario: Scenario,
    grids: Vec<Grid>,
    /// Realisations per chunk (the last may hold fewer).
    chunk: usize,
    /// The only chunk, when every road fits one.
    whole: Option<Prepared>,
}

impl Scenario {
    pub fn validate(&self) -> Result<()> {
        self.vehicle.validate()?;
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
        if let Some(coil) = self.controller() {
            // RK4 on the coil lag u' = -eta (u - v) is stable only for eta dt below 2.785.
            let limit = MAX_COIL_LAG_STEP / coil.eta;
            if self.dt_max >= limit {
                return Err(Error::invalid(
                    "dt",
                    format!("{:?} s", self.dt_max),
                    &format!(
                        "the coil lag (eta {:?} 1/s) needs dt < {limit:.3e} s to stay stable",
                        coil.eta
                    ),
                ));
            }
            coil.period_steps(self.dt_max)?;
        }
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
        let need = self.warmup + self.length + self.road_ahead();
        if self.roads.length() < need {
            return Err(Error::invalid(
                "road length",
                need,
                &format!(
                    "the road profile is only {:.3} m long{}",
                    self.roads.length(),
                    self.wheelbase_note()
                ),
            ));
        }
        Ok(())
    }

    /// The quarter car, for what runs only it (the trace); the half car is refused.
    pub fn quarter_car(&self) -> Result<&QuarterCar> {
        match &self.vehicle {
            Vehicle::QuarterCar(car) => Ok(car),
            Vehicle::HalfCar(_) => Err(Error::invalid(
                "vehicle",
                VehicleKind::HalfCar.name(),
                "this runs the quarter car only (the trace): the half car runs in eval and drive",
            )),
        }
    }

    /// The controlled damper's coil and controller, where the MR model has one.
    fn controller(&self) -> Option<Semiactive> {
        self.damper.semiactive.filter(|_| self.model == Model::Mr)
    }

    /// The time grid at speed `v`.
    pub fn grid(&self, v: f64) -> Grid {
        let duration = self.length / v;
        let steps = grid_steps(duration, self.dt_max);
        let dt = duration / steps;
        let warm_steps = (self.warmup / v / dt).ceil();
        Grid {
            dt,
            steps: steps as u64,
            warm_steps: warm_steps as u64,
            // `validate` refuses a period that is not a whole number of steps.
            control_steps: self
                .controller()
                .and_then(|c| c.period_steps(self.dt_max).ok())
                .unwrap_or(1),
        }
    }

    /// Realisation `index` as the run reads it at speed `speed` (m/s): the road at the nodes of
    /// that speed's time grid (warm-up included).
    pub fn road_trace(&self, speed: f64, index: usize) -> Result<RoadTrace> {
        self.validate()?;
        positive("speed", speed, "m/s")?;
        let Some(profile) = self.roads.profile(index) else {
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

    /// Validates the scenario and builds its grids, checking that the roads reach as far as
    /// they are read.
    fn checked_grids(&self) -> Result<Vec<Grid>> {
        self.validate()?;
        let grids: Vec<Grid> = self.speeds.iter().map(|&v| self.grid(v)).collect();
        // The warm-up is rounded up to whole steps: the run reads the road that far.
        let reach = self
            .speeds
            .iter()
            .zip(&grids)
            .map(|(&v, g)| v * g.dt * g.total_steps() as f64)
            .fold(0.0, f64::max)
            + self.road_ahead();
        if self.roads.length() < reach {
            return Err(Error::invalid(
                "road length",
                format!("{reach:.3} m (warm-up, rounded to whole steps, plus measured length)"),
                &format!(
                    "the road profile is only {:.3} m long{}",
                    self.roads.length(),
                    self.wheelbase_note()
                ),
            ));
        }
        Ok(grids)
    }

    /// Validates the scenario, builds its grids and samples all its roads at once.
    pub fn prepare(self) -> Result<Prepared> {
        let grids = self.checked_grids()?;
        let count = samples_per_road(&grids) * self.corners() as f64 * self.roads.len() as f64;
        if count > MAX_ROAD_SAMPLES as f64 {
            return Err(Error::invalid(
                "dt",
                self.dt_max,
                &format!(
                    "the runs would need {count:.3e} road samples, above the limit of {MAX_ROAD_SAMPLES}: use a larger dt, fewer roads or a shorter road"
                ),
            ));
        }
        let roads = self.roads.len();
        Ok(self.prepare_roads(grids, 0, roads))
    }

    /// Bytes of road tables one realisation needs at every speed.
    pub fn table_bytes_per_road(&self) -> Result<f64> {
        Ok(samples_per_road(&self.checked_grids()?) * self.corners() as f64 * 8.0)
    }

    /// Realisations per chunk whose tables fit `budget` bytes (all of them when they fit);
    /// refused when one realisation alone does not fit.
    pub fn roads_per_chunk(&self, budget: usize) -> Result<usize> {
        let per_road = self.table_bytes_per_road()?;
        if per_road > budget as f64 {
            return Err(Error::invalid(
                "dt",
                self.dt_max,
                &format!(
                    "one realisation's road tables at these speeds need {:.2} GB, above the limit of {:.2} GB a chunk: use a larger dt, fewer speeds or a shorter road",
                    per_road / 1e9,
                    budget as f64 / 1e9
                ),
            ));
        }
        Ok(((budget as f64 / per_road) as usize).clamp(1, self.roads.len()))
    }

    /// The scenario over all its roads in chunks whose tables fit `budget` bytes (one,
    /// prepared now, when all fit).
    pub fn chunked(self, budget: usize) -> Result<Chunked> {
        let chunk = self.roads_per_chunk(budget)?;
        let grids = self.checked_grids()?;
        let roads = self.roads.len();
        let whole = (chunk == roads).then(|| self.prepare_roads(grids.clone(), 0, roads));
        Ok(Chunked {
            scenario: self,
            grids,
            chunk,
            whole,
        })
    }

    /// Corners that meet the road: 1, or the half car's 2.
    pub fn corners(&self) -> usize {
        match self.vehicle {
            Vehicle::QuarterCar(_) => 1,
            Vehicle::HalfCar(_) => 2,
        }
    }

    /// Where each corner is on `profile` at t = 0, m (MODEL.md §9): the quarter car at 0; the
    /// half car's front at 0 and its rear a wheelbase L behind, read one period on on a harmonic
    /// road (the same sum). A measured profile has no road behind its start, so there the rear
    /// starts at 0 and the front at L: the profile's first wheelbase is driven by the rear only.
    pub fn corner_starts(&self, profile: &RoadProfile) -> Vec<f64> {
        match &self.vehicle {
            Vehicle::QuarterCar(_) => vec![0.0],
            Vehicle::HalfCar(car) => {
                let l = car.wheelbase();
                match profile.is_periodic() {
                    true => vec![0.0, -l],
                    false => vec![l, 0.0],
                }
            }
        }
    }

    /// Road a run reads beyond the distance it drives, m: a measured profile's first
    /// wheelbase under the half car ([`Scenario::corner_starts`]).
    pub fn road_ahead(&self) -> f64 {
        match (&self.vehicle, self.roads.length().is_finite()) {
            (Vehicle::HalfCar(car), true) => car.wheelbase(),
            _ => 0.0,
        }
    }

    /// What the road-length error adds under the half car on a measured profile.
    pub fn wheelbase_note(&self) -> &'static str {
        match self.road_ahead() > 0.0 {
            true => " (the half car's rear axle starts at the profile's start, its front a wheelbase on)",
            false => "",
        }
    }

    /// Roads `first..first + count` sampled on `grids` (this scenario's) under every corner:
    /// each profile is built once, sampled at every speed and dropped, in parallel over the
    /// roads.
    fn prepare_roads(&self, grids: Vec<Grid>, first: usize, count: usize) -> Prepared {
        let per_road: Vec<Vec<Vec<Vec<f64>>>> = (first..first + count)
            .into_par_iter()
            .map(|road| {
                let profile = self.roads.profile(road).expect("a road of the set");
                let starts = self.corner_starts(&profile);
                starts
                    .iter()
                    .map(|&start| {
                        grids
                            .par_iter()
                            .zip(&self.speeds)
                            .enumerate()
                            .map(|(slot, (g, &v))| {
                                let table = profile.sample_uniform_from(
                                    start,
                                    v * g.dt / 2.0,
                                    2 * g.total_steps() as usize + 1,
                                );
                                match self.road_scale.get(slot) {
                                    Some(&k) if k != 1.0 => {
                                        table.into_iter().map(|z| k * z).collect()
                                    }
                                    _ => table,
                                }
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let mut samples = vec![vec![Vec::with_capacity(count); grids.len()]; self.corners()];
        for corners in per_road {
            for (corner, tables) in samples.iter_mut().zip(corners) {
                for (speed, table) in corner.iter_mut().zip(tables) {
                    speed.push(table);
                }
            }
        }
        Prepared {
            id: next_id(),
            scenario: self.clone(),
            grids,
            samples,
        }
    }
}

/// A new [`Prepared::id`].
fn next_id() -> u64 {
    static NEXT_ID: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    NEXT_ID.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// Half-step samples one road needs over `grids`.
fn samples_per_road(grids: &[Grid]) -> f64 {
    grids.iter().map(|g| (2 * g.total_steps() + 1) as f64).sum()
}

/// Trajectory-steps of `items` over `roads` realisations on `grids` (the throughput unit).
fn trajectory_steps<D>(grids: &[Grid], roads: usize, items: &[Item<D>]) -> u64 {
    items
        .iter()
        .map(|it| grids[it.speed].total_steps())
        .sum::<u64>()
        * roads as u64
}

impl Chunked {
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Time grid per speed.
    pub fn grids(&self) -> &[Grid] {
        &self.grids
    }

    pub fn realisations(&self) -> usize {
        self.scenario.roads.len()
    }

    /// How many chunks a batch prepares (1: prepared once, kept).
    pub fn chunks(&self) -> usize {
        self.realisations().div_ceil(self.chunk)
    }

    /// Trajectory-steps a batch of `items` integrates.
    pub fn trajectory_steps<D>(&self, items: &[Item<D>]) -> u64 {
        trajectory_steps(&self.grids, self.realisations(), items)
    }

    /// The scenario prepared whole, where its tables fit at once.
    pub fn whole(&self) -> Option<&Prepared> {
        self.whole.as_ref()
    }

    /// Prepares the chunks one after the other (the whole scenario once, where it was prepared
    /// whole) and hands each to `f` with the index of its first road.
    pub fn for_each_chunk(&self, mut f: impl FnMut(usize, &Prepared) -> Result<()>) -> Result<()> {
        if let Some(whole) = &self.whole {
            return f(0, whole);
        }
        let roads = self.realisations();
        for first in (0..roads).step_by(self.chunk) {
            let count = self.chunk.min(roads - first);
            f(
                first,
                &self
                    .scenario
                    .prepare_roads(self.grids.clone(), first, count),
            )?;
        }
        Ok(())
    }
}

impl From<Prepared> for Chunked {
    /// A scenario prepared whole, as its only chunk.
    fn from(whole: Prepared) -> Self {
        Chunked {
            scenario: whole.scenario.clone(),
            grids: whole.grids.clone(),
            chunk: whole.realisations().max(1),
            whole: Some(whole),
        }
    }
}

impl Prepared {
    /// Road samples under the first corner (the quarter car's only one) as `[speed][road]`:
    /// z_r (m) at every half step of the speed's grid.
    pub fn samples(&self) -> &[Vec<Vec<f64>>] {
        &self.samples[0]
    }

    /// Road samples under corner `corner` as `[speed][road]`.
    pub fn corner_samples(&self, corner: usize) -> &[Vec<Vec<f64>>] {
        &self.samples[corner]
    }

    /// Corner `corner` of a half car's runs as a quarter car: the corner's quarter car (sprung
    /// mass m_i, that axle's wheel and tyre) on the very samples that corner reads. At DI = 1
    /// it is that corner exactly (MODEL.md §9), which is what the half car is checked against.
    pub fn corner_as_quarter_car(&self, corner: usize) -> Result<Prepared> {
        let Vehicle::HalfCar(car) = &self.scenario.vehicle else {
            return Err(Error::invalid(
                "vehicle",
                self.scenario.vehicle.kind().name(),
                "only a half car has corners to take apart",
            ));
        };
        let Some(quarter) = car.corners(&HalfCarDesign::default()).get(corner).cloned() else {
            return Err(Error::invalid(
                "corner",
                corner,
                "the half car has corners 0 and 1",
            ));
        };
        Ok(Prepared {
            id: next_id(),
            scenario: Scenario {
                vehicle: Vehicle::QuarterCar(quarter),
                ..self.scenario.clone()
            },
            grids: self.grids.clone(),
            samples: vec![self.samples[corner].clone()],
        })
    }

    /// Realisations prepared (the chunk's).
    pub fn realisations(&self) -> usize {
        self.samples[0].first().map_or(0, Vec::len)
    }

    /// Checks the items of a batch against the scenario: its vehicle's designs, its speeds.
    pub fn check_items<D: CornerDesigns<N>, const N: usize>(
        &self,
        items: &[Item<D>],
    ) -> Result<()> {
        let kind = self.scenario.vehicle.kind();
        if self.scenario.corners() != N {
            return Err(Error::invalid(
                "designs",
                format!("{N} corner(s) each"),
                &format!(
                    "the scenario's {} has {} corner(s)",
                    kind.name(),
                    self.scenario.corners()
                ),
            ));
        }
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
    pub fn trajectory_steps<D>(&self, items: &[Item<D>]) -> u64 {
        trajectory_steps(&self.grids, self.realisations(), items)
    }
}

impl Scenario {
    /// The nodes of the last `window` seconds (all of them on a shorter run) of `design` at
    /// speed slot `slot` on road realisation `road`, integrated in f64 by the kernel's stepper
    /// for the scenario's model, damper, law and integrator.
    pub fn trace(
        &self,
        design: &Design,
        slot: usize,
        road: usize,
        window: f64,
    ) -> Result<Vec<TraceNode>> {
        self.validate()?;
        positive("trace window", window, "s")?;
        let &speed = self.speeds.get(slot).ok_or_else(|| {
            Error::invalid(
                "speed slot",
                slot,
                &format!("the scenario has {} speed(s)", self.speeds.len()),
            )
        })?;
        let profile = self.roads.profile(road).ok_or_else(|| {
            Error::invalid(
                "realisation",
                road,
                &format!("the road has {} realisation(s)", self.roads.len()),
            )
        })?;
        let grid = self.grid(speed);
        let total = grid.total_steps() as usize;
        let scale = self.road_scale.get(slot).copied().unwrap_or(1.0);
        // The samples a batch reads: z_r at every half step, scaled to the slot's class.
        let z: Vec<f64> = profile
            .sample_uniform(speed * grid.dt / 2.0, 2 * total + 1)
            .into_iter()
            .map(|z| scale * z)
            .collect();
        Ok(record(
            StepperKind::of(self.model, &self.damper, self.integrator),
            Shared::new(self.quarter_car()?, &self.damper),
            Lane::new(self.model, &self.damper, design),
            z,
            grid,
            total.saturating_sub((window / grid.dt).round() as usize),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::cpu::CpuEvaluator;
    use crate::eval::Evaluator;
    use crate::model::road::{Harmonics, PsdConvention};
    use crate::model::{RoadClass, RoadPsd};
    use crate::sim::Precision;

    /// Two speeds, `roads` paper class-C roads over 20 m.
    fn scenario(roads: usize) -> Scenario {
        let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::C);
        Scenario {
            model: Model::Mr,
            vehicle: Vehicle::QuarterCar(QuarterCar::default()),
            damper: BoucWen::default(),
            speeds: vec![10.0, 25.0],
            roads: Arc::new(RoadSet::random(&psd, &Harmonics::default(), roads, 5).unwrap()),
            length: 20.0,
            warmup: 0.0,
            integrator: Integrator::ExactW,
            dt_max: 1e-3,
            road_scale: Vec::new(),
        }
    }

    fn items() -> Vec<Item> {
        [12_000.0, 30_000.0]
            .iter()
            .flat_map(|&ks| {
                (0..2).map(move |speed| Item {
                    design: Design::default().with_ks(ks),
                    speed,
                })
            })
            .collect()
    }

    /// Roads evaluated in chunks (a budget of two roads' tables, so 3 chunks of 5 roads) give
    /// the per-road metrics of the whole set prepared at once, bit for bit and in order.
    #[test]
    fn chunked_roads_give_the_unchunked_metrics_bit_for_bit() {
        let s = scenario(5);
        let per_road = s.table_bytes_per_road().unwrap();
        let chunked = s.clone().chunked(2 * per_road as usize + 1).unwrap();
        assert_eq!(chunked.chunks(), 3);
        let items = items();
        let mut cpu = CpuEvaluator::new(Precision::F64);
        let got = chunked.evaluate(&mut cpu, &items).unwrap();
        let whole = s.prepare().unwrap();
        let want = cpu.evaluate(&whole, &items).unwrap();
        assert_eq!(got.len(), items.len() * 5);
        assert!(want
            .iter()
            .all(|m| !m.failed && m.j1.is_finite() && m.j2 > 0.0));
        for (k, (a, b)) in got.iter().zip(&want).enumerate() {
            assert_eq!(
                (
                    a.j1.to_bits(),
                    a.j2.to_bits(),
                    a.travel_peak.to_bits(),
                    a.steps
                ),
                (
                    b.j1.to_bits(),
                    b.j2.to_bits(),
                    b.travel_peak.to_bits(),
                    b.steps
                ),
                "item {} road {}",
                k / 5,
                k % 5
            );
        }
        assert_eq!(got, want);
    }

    /// A budget that holds every road prepares them once (the fast path); one that holds no
    /// single road is refused with the estimate and the limit.
    #[test]
    fn the_budget_decides_chunks_and_refuses_a_road_that_cannot_fit() {
        let s = scenario(4);
        let per_road = s.table_bytes_per_road().unwrap();
        // 2 · (ceil(2 s / 1 ms) + ceil(0.8 s / 1 ms)) + 2 half-step samples, 8 B each.
        assert_eq!(per_road, 8.0 * (2.0 * (2000.0 + 800.0) + 2.0));
        let all = s.clone().chunked(TABLE_MEMORY).unwrap();
        assert_eq!(all.chunks(), 1);
        assert!(all.whole.is_some());
        let err = s.chunked(per_road as usize - 1).unwrap_err().to_string();
        assert!(err.contains("GB") && err.contains("limit"), "{err}");
    }

    /// Per-road metrics beyond the limit are refused with the estimate, before any run.
    #[test]
    fn results_beyond_the_limit_are_refused_with_the_estimate() {
        let items = RESULT_MEMORY / std::mem::size_of::<Metrics>() / 1000;
        assert!(check_results(items, 1000, 1, "a batch").is_ok());
        let err = check_results(items + 1, 1000, 1, "a batch")
            .unwrap_err()
            .to_string();
        let limit = format!(
            "GB, above the limit of {:.2} GB",
            RESULT_MEMORY as f64 / 1e9
        );
        assert!(err.contains(&limit), "{err}");
    }
}
