//! One drive over every road realisation: the time grid of the speed profile, the road read in
//! space at x(t), and the CPU kernel stepped with the k_s of each step.

use super::actuator::StiffnessLaw;
use super::actuator::StiffnessTrack;
use super::profile::{Motion, SpeedProfile};
use crate::batch::Scenario;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::model::{Design, Metrics, Model, RoadProfile, RoadSet};
use crate::sim::block::{Accumulator, Grid, Nodes, Road, Run};
use crate::sim::dispatch::{StepperKind, WithStepper};
use crate::sim::kernel::{weigh, Alone, Lane, Rates, Shared, State, Stepper, Weighting, WkState};
use rayon::prelude::*;
use std::sync::Arc;

/// The time grid of a drive and where the car is at each half node.
#[derive(Clone, Debug, PartialEq)]
pub struct Course {
    pub motion: Motion,
    /// The evaluator's grid for the profile's duration T at the start speed v(0): dt = T /
    /// ceil(T / dt_max), the warm-up driven at v(0) and rounded up to whole steps.
    pub grid: Grid,
    /// Distance driven in the warm-up, m: the measured drive starts there.
    pub warm_distance: f64,
}

impl Course {
    pub fn new(motion: Motion, grid: Grid) -> Self {
        let warm_distance = motion.start_speed() * grid.warm_steps as f64 * grid.dt;
        Course {
            motion,
            grid,
            warm_distance,
        }
    }

    /// Time of half node j, s, from the start of the measured drive (negative in the warm-up).
    #[inline]
    pub fn time(&self, j: u64) -> f64 {
        (j as f64 * 0.5 - self.grid.warm_steps as f64) * self.grid.dt
    }

    /// Speed at half node j, m/s.
    #[inline]
    pub fn speed(&self, j: u64) -> f64 {
        self.motion.speed(self.time(j))
    }

    /// Distance along the road at half node j, m.
    #[inline]
    pub fn position(&self, j: u64) -> f64 {
        self.warm_distance + self.motion.distance(self.time(j))
    }

    /// How far along the road the drive reads, m.
    pub fn reach(&self) -> f64 {
        self.position(2 * self.grid.total_steps())
    }
}

/// Everything a drive shares: the car, the damper, the roads, the integrator and the course.
#[derive(Clone, Debug)]
pub struct DriveSetup {
    /// The scenario of the start speed: its grid is the drive's, its checks the evaluator's.
    pub scenario: Scenario,
    pub course: Course,
}

impl DriveSetup {
    /// `model` on `roads` along `profile`, with the configuration's car, damper and integration.
    pub fn new(
        cfg: &Config,
        model: Model,
        roads: Arc<RoadSet>,
        profile: &SpeedProfile,
    ) -> Result<Self> {
        if let (Model::Mr, Some(law)) = (model, cfg.law()?) {
            return Err(Error::invalid(
                "control",
                law.name(),
                "the drive runs the paper's fixed MR damper: drop --control (it follows k_s only)",
            ));
        }
        let motion = Motion::new(profile);
        let v0 = motion.start_speed();
        let mut scenario = cfg.scenario(model, roads)?;
        scenario.speeds = vec![v0];
        scenario.length = v0 * motion.duration();
        scenario.validate()?;
        // The drive runs the quarter car (the half car's drive is not written yet).
        scenario.quarter_car()?;
        let course = Course::new(motion, scenario.grid(v0));
        let reach = course.reach();
        let shortest = scenario.roads.length();
        if shortest < reach {
            return Err(Error::invalid(
                "road length",
                format!("{reach:.3} m (the warm-up and the drive)"),
                &format!("the road profile is only {shortest:.3} m long"),
            ));
        }
        Ok(DriveSetup { scenario, course })
    }

    /// The metrics of `design` driven under `law` (which sets k_s), one per road realisation;
    /// in f64 (a drive is a reference run, not a search over thousands of designs).
    pub fn drive(&self, law: StiffnessLaw, design: &Design) -> Vec<Metrics> {
        let sc = &self.scenario;
        let drive = Drive {
            setup: self,
            law,
            shared: Shared::<f64>::new(
                sc.quarter_car()
                    .expect("DriveSetup::new refuses the half car"),
                &sc.damper,
            ),
            lane: Lane::<f64>::new(sc.model, &sc.damper, design),
        };
        StepperKind::of(sc.model, &sc.damper, sc.integrator).with(drive)
    }
}

/// One design driven over every realisation.
struct Drive<'a> {
    setup: &'a DriveSetup,
    law: StiffnessLaw<'a>,
    shared: Shared<f64>,
    lane: Lane<f64>,
}

impl WithStepper for Drive<'_> {
    type Output = Vec<Metrics>;

    fn run<S: Stepper>(self, stepper: S) -> Vec<Metrics> {
        let roads = &self.setup.scenario.roads;
        (0..roads.len())
            .into_par_iter()
            .map(|i| {
                // Asked to stop: the roads left are not driven (the caller checks the signal).
                if crate::signal::raised() {
                    return Metrics {
                        failed: true,
                        ..Metrics::default()
                    };
                }
                let road = roads.profile(i).expect("index within the road set");
                trajectory(
                    stepper,
                    &self.shared,
                    self.lane,
                    self.law,
                    &road,
                    &self.setup.course,
                )
            })
            .collect()
    }
}

/// The road read in space at the course's x(t), half step by half step.
struct CourseRoad<'a> {
    road: &'a RoadProfile,
    course: &'a Course,
}

impl Road<f64> for CourseRoad<'_> {
    fn at(&self, j: usize) -> [f64; 1] {
        [self.road.at(self.course.position(j as u64))]
    }
}

/// A drive's nodes: k_s from the law at each step's middle, the metric sums of every node (the
/// Wk cascade included).
struct Driven<'a, 's> {
    course: &'s Course,
    track: StiffnessTrack<'a>,
    wk: Weighting<f64>,
    wk_state: WkState<f64>,
    acc: Accumulator<f64>,
}

impl Nodes<f64> for Driven<'_, '_> {
    /// The law follows the speed to the end of the last step and the middle of this one.
    fn lane(&mut self, n: usize, [ln]: &mut [Lane<f64>; 1]) {
        let n = n as u64;
        if n > 0 {
            self.track.advance(self.course.speed(2 * n));
        }
        ln.ks = if n < self.course.grid.total_steps() {
            self.track.advance(self.course.speed(2 * n + 1))
        } else {
            self.track.k()
        };
    }

    fn node(
        &mut self,
        [sh]: &[Shared<f64>; 1],
        n: usize,
        [st]: &[State<f64>; 1],
        [r]: &[Rates<f64>; 1],
    ) {
        let weighted = weigh(&self.wk, &mut self.wk_state, r.sprung_force);
        let wgt = self.course.grid.weight(n as u64);
        if wgt > 0.0 {
            self.acc.add(sh, r, weighted, st.zs - st.zu, wgt);
        }
    }
}

/// One trajectory along the course on `road`: the loop of `sim::block::integrate_block` for one
/// lane, with the road read at x(t) and k_s taken from the law at each step's middle.
fn trajectory<S: Stepper>(
    stepper: S,
    sh: &Shared<f64>,
    lane: Lane<f64>,
    law: StiffnessLaw,
    road: &RoadProfile,
    course: &Course,
) -> Metrics {
    let grid = &course.grid;
    let total = grid.total_steps() as usize;
    let sh = std::slice::from_ref(sh).try_into().expect("one corner");
    let mut run = Run::new(
        stepper,
        Alone,
        sh,
        [lane],
        CourseRoad { road, course },
        grid,
    );
    let mut driven = Driven {
        course,
        track: law.start(course.speed(0)),
        wk: Weighting::<f64>::new(grid.dt),
        wk_state: WkState::<f64>::at_rest(),
        acc: Accumulator::<f64>::default(),
    };
    run.steps(sh, 0..total, &mut driven);
    let [r] = run.last(sh, total, &mut driven);
    let [st] = run.st;
    let [sh] = sh;
    let weighted = weigh(&driven.wk, &mut driven.wk_state, r.sprung_force);
    driven.acc.add(sh, &r, weighted, st.zs - st.zu, 0.5);
    driven.acc.metrics(grid, &st, sh.sprung_mass)
}

/// One row of the drive trace: what the schedule asks for and what the actuator gives.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TraceRow {
    pub t_s: f64,
    pub v_m_s: f64,
    pub ks_scheduled_n_per_m: f64,
    pub ks_actual_n_per_m: f64,
}

/// The law's k_s at the measured nodes n = warm-up + i · stride of the drive, about `rows` of
/// them, and at its last node.
pub fn trace(course: &Course, law: StiffnessLaw, rows: u64) -> Vec<TraceRow> {
    let grid = &course.grid;
    let stride = grid.steps.div_ceil(rows.max(1)).max(1);
    let kept = |node: u64| {
        node >= grid.warm_steps
            && ((node - grid.warm_steps).is_multiple_of(stride) || node == grid.total_steps())
    };
    let mut track = law.start(course.speed(0));
    let mut out = Vec::new();
    for j in 0..=2 * grid.total_steps() {
        if j > 0 {
            track.advance(course.speed(j));
        }
        if j.is_multiple_of(2) && kept(j / 2) {
            out.push(TraceRow {
                t_s: course.time(j),
                v_m_s: course.speed(j),
                ks_scheduled_n_per_m: track.target(),
                ks_actual_n_per_m: track.k(),
            });
        }
    }
    out
}
