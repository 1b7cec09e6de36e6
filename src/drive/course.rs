//! One drive over every road realisation: the time grid of the speed profile, the road read in
//! space at x(t) under each corner (the half car's rear a wheelbase behind its front), and the
//! CPU kernel stepped with each axle's k_s of each step.

use super::actuator::StiffnessLaw;
use super::actuator::StiffnessTrack;
use super::profile::{Motion, SpeedProfile};
use crate::batch::Scenario;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::model::{
    Design, HalfCarDesign, HalfCarMetrics, Metrics, Model, RoadProfile, RoadSet, Vehicle,
};
use crate::sim::block::{Accumulator, Grid, LaneSums, Measure, MotionSums, Nodes, Road, Run};
use crate::sim::dispatch::{StepperKind, WithStepper};
use crate::sim::kernel::{
    weigh, Alone, Body, FixedDamper, Lane, LinearRk4, MrExactW, MrRk4, Rates, RigidBody, Shared,
    State, Stepper, Weighting, WkState,
};
use crate::sim::MetricSet;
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
    /// `model` on `roads` along `profile`, with the configuration's car (the quarter car or the
    /// half car), damper and integration.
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
        let course = Course::new(motion, scenario.grid(v0));
        // A measured profile under the half car: the rear starts at its start and the front a
        // wheelbase on (`Scenario::corner_starts`), so the front reads that much further.
        let reach = course.reach() + scenario.road_ahead();
        let shortest = scenario.roads.length();
        if shortest < reach {
            return Err(Error::invalid(
                "road length",
                format!("{reach:.3} m (the warm-up and the drive)"),
                &format!(
                    "the road profile is only {shortest:.3} m long{}",
                    scenario.wheelbase_note()
                ),
            ));
        }
        Ok(DriveSetup { scenario, course })
    }

    /// The metrics of `design` driven under `law` (which sets k_s), one per road realisation;
    /// in f64 (a drive is a reference run, not a search over thousands of designs). A quarter
    /// car's setup only (a half car's drives with [`DriveSetup::drive_half_car`]).
    pub fn drive(&self, law: StiffnessLaw, design: &Design) -> Vec<Metrics> {
        let sc = &self.scenario;
        let car = sc
            .quarter_car()
            .expect("a quarter car's setup: the half car drives with drive_half_car");
        let drive = Drive {
            setup: self,
            laws: [law],
            body: Alone,
            shared: [Shared::<f64>::new(car, &sc.damper)],
            lanes: [Lane::<f64>::new(sc.model, &sc.damper, design)],
        };
        fixed_damper(StepperKind::of(sc.model, &sc.damper, sc.integrator), drive)
    }

    /// The metrics of the half car's `design` driven with each axle's k_s set by its law in
    /// `laws` (front, rear), one per road realisation, in f64. A half car's setup only.
    pub fn drive_half_car(
        &self,
        laws: [StiffnessLaw; 2],
        design: &HalfCarDesign,
    ) -> Vec<HalfCarMetrics> {
        let sc = &self.scenario;
        let Vehicle::HalfCar(car) = &sc.vehicle else {
            panic!("a half car's setup: the quarter car drives with drive");
        };
        let drive = Drive {
            setup: self,
            laws,
            body: RigidBody::<f64>::new(car),
            shared: Shared::<f64>::half_car(car, &sc.damper),
            lanes: design
                .axles
                .map(|d| Lane::<f64>::new(sc.model, &sc.damper, &d)),
        };
        fixed_damper(StepperKind::of(sc.model, &sc.damper, sc.integrator), drive)
    }
}

/// Runs `code` with the stepper of `kind`, which is one of the fixed damper's: the drive
/// refuses a control law ([`DriveSetup::new`]), so only these four steppers are compiled for
/// it (each once per vehicle), not the controlled damper's.
fn fixed_damper<C: WithStepper>(kind: StepperKind, code: C) -> C::Output {
    match kind {
        StepperKind::LinearRk4 => code.run(LinearRk4),
        StepperKind::MrRk4 { law: None } => code.run(MrRk4 {
            damper: FixedDamper,
        }),
        StepperKind::MrExactW {
            law: None,
            back_tanh: false,
        } => code.run(MrExactW::<false, _> {
            damper: FixedDamper,
        }),
        StepperKind::MrExactW {
            law: None,
            back_tanh: true,
        } => code.run(MrExactW::<true, _> {
            damper: FixedDamper,
        }),
        StepperKind::MrRk4 { law: Some(law) } | StepperKind::MrExactW { law: Some(law), .. } => {
            panic!(
                "the drive runs the fixed damper, not law {}: DriveSetup::new refuses it",
                law.name()
            )
        }
    }
}

/// A failed trajectory's metrics: what a road skipped on a signal reports.
trait Failed {
    fn failed() -> Self;
}

impl Failed for Metrics {
    fn failed() -> Self {
        Metrics {
            failed: true,
            ..Metrics::default()
        }
    }
}

impl Failed for HalfCarMetrics {
    fn failed() -> Self {
        HalfCarMetrics {
            car: Metrics::failed(),
            ..HalfCarMetrics::default()
        }
    }
}

/// One design of a vehicle of `N` corners on `body` driven over every realisation.
struct Drive<'a, B, const N: usize> {
    setup: &'a DriveSetup,
    /// What sets each corner's k_s.
    laws: [StiffnessLaw<'a>; N],
    body: B,
    shared: [Shared<f64>; N],
    lanes: [Lane<f64>; N],
}

impl<B: Measure<f64, N>, const N: usize> WithStepper for Drive<'_, B, N>
where
    B::Metrics: Failed,
{
    type Output = Vec<B::Metrics>;

    fn run<S: Stepper>(self, stepper: S) -> Vec<B::Metrics> {
        let sc = &self.setup.scenario;
        let roads = &sc.roads;
        (0..roads.len())
            .into_par_iter()
            .map(|i| {
                // Asked to stop: the roads left are not driven (the caller checks the signal).
                if crate::signal::raised() {
                    return B::Metrics::failed();
                }
                let road = roads.profile(i).expect("index within the road set");
                let road = CourseRoad {
                    offsets: corner_offsets(sc, &road),
                    road: &road,
                    course: &self.setup.course,
                };
                trajectory(
                    stepper,
                    &self.body,
                    &self.shared,
                    self.lanes,
                    self.laws,
                    road,
                )
            })
            .collect()
    }
}

/// Where each corner reads `profile` when the course is at x, as x + offset (m): the
/// scenario's corner starts ([`Scenario::corner_starts`]: the quarter car at 0; the half car's
/// rear a wheelbase behind its front on a harmonic road, read one period on; on a measured
/// profile the rear at its start and the front a wheelbase on).
fn corner_offsets<const N: usize>(sc: &Scenario, profile: &RoadProfile) -> [f64; N] {
    let starts = sc.corner_starts(profile);
    assert_eq!(starts.len(), N, "a start per corner");
    std::array::from_fn(|c| match profile.period() {
        Some(period) => starts[c].rem_euclid(period),
        None => starts[c],
    })
}

/// The road read in space at the course's x(t) under each corner, half step by half step.
struct CourseRoad<'a, const N: usize> {
    road: &'a RoadProfile,
    /// Corner c reads the road at x + offsets[c], m ([`corner_offsets`]).
    offsets: [f64; N],
    course: &'a Course,
}

impl<const N: usize> Road<f64, N> for CourseRoad<'_, N> {
    fn at(&self, j: usize) -> [f64; N] {
        let x = self.course.position(j as u64);
        self.offsets.map(|offset| self.road.at(x + offset))
    }
}

/// A drive's nodes: each corner's k_s from its law at each step's middle, the metric sums of
/// every node (the Wk cascades included), each node's folded into the compensated sums at once.
struct Driven<'a, 's, B, const N: usize> {
    course: &'s Course,
    body: B,
    tracks: [StiffnessTrack<'a>; N],
    wk: Weighting<f64>,
    wk_state: [WkState<f64>; N],
    acc: [Accumulator<f64>; N],
    /// The body's heave, pitch and seat (where it has its own motion, [`Body::MOTION`]).
    motion: MotionSums<f64>,
}

impl<B: Body<f64, N>, const N: usize> Driven<'_, '_, B, N> {
    /// Node rates `r` at states `st`, summed with trapezoid weight `wgt` (none in the
    /// warm-up); the Wk cascades run at every node.
    #[inline(always)]
    fn add(&mut self, sh: &[Shared<f64>; N], st: &[State<f64>; N], r: &[Rates<f64>; N], wgt: f64) {
        for c in 0..N {
            let weighted = weigh(&self.wk, &mut self.wk_state[c], r[c].sprung_force);
            if wgt > 0.0 {
                self.acc[c].add(&sh[c], &r[c], weighted, st[c].zs - st[c].zu, wgt);
            }
        }
        if B::MOTION {
            let m = self.body.motion(r);
            let seat = weigh(&self.wk, &mut self.motion.wk_state, m.seat);
            if wgt > 0.0 {
                self.motion.add::<true>(&m, seat, wgt);
                self.motion.fold::<true>();
            }
        }
    }
}

impl<B: Body<f64, N>, const N: usize> Nodes<f64, N> for Driven<'_, '_, B, N> {
    /// Each law follows the speed to the end of the last step and the middle of this one.
    fn lane(&mut self, n: usize, ln: &mut [Lane<f64>; N]) {
        let n = n as u64;
        let (end, middle) = (self.course.speed(2 * n), self.course.speed(2 * n + 1));
        for (track, ln) in self.tracks.iter_mut().zip(ln.iter_mut()) {
            if n > 0 {
                track.advance(end);
            }
            ln.ks = if n < self.course.grid.total_steps() {
                track.advance(middle)
            } else {
                track.k()
            };
        }
    }

    fn node(&mut self, sh: &[Shared<f64>; N], n: usize, st: &[State<f64>; N], r: &[Rates<f64>; N]) {
        let wgt = self.course.grid.weight(n as u64);
        self.add(sh, st, r, wgt);
    }
}

/// One trajectory along the course on `road`: the loop of `sim::block::integrate_block` for one
/// lane, with the road read at x(t) under each corner and each corner's k_s taken from its law
/// at each step's middle.
fn trajectory<S: Stepper, B: Measure<f64, N>, const N: usize>(
    stepper: S,
    body: &B,
    sh: &[Shared<f64>; N],
    lanes: [Lane<f64>; N],
    laws: [StiffnessLaw; N],
    road: CourseRoad<N>,
) -> B::Metrics {
    let course = road.course;
    let grid = &course.grid;
    let total = grid.total_steps() as usize;
    let mut run = Run::new(stepper, *body, sh, lanes, road, grid);
    let mut driven = Driven {
        course,
        body: *body,
        tracks: laws.map(|law| law.start(course.speed(0))),
        wk: Weighting::<f64>::new(grid.dt),
        wk_state: [WkState::<f64>::at_rest(); N],
        acc: [Accumulator::<f64>::default(); N],
        motion: MotionSums::zero(),
    };
    run.steps(sh, 0..total, &mut driven);
    let r = run.last(sh, total, &mut driven);
    let st = run.st;
    driven.add(sh, &st, &r, 0.5);
    let sums = LaneSums {
        corners: &driven.acc,
        ends: &st,
        motion: &driven.motion,
        lane: 0,
    };
    body.metrics(MetricSet::All, grid, sh, &sums)
}

/// One row of the drive trace: what the schedule asks for and what the actuator gives.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct TraceRow {
    pub t_s: f64,
    pub v_m_s: f64,
    pub ks_scheduled_n_per_m: f64,
    pub ks_actual_n_per_m: f64,
}

/// One row of the half car's drive trace: each axle's scheduled and actual stiffness.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct AxleTraceRow {
    pub t_s: f64,
    pub v_m_s: f64,
    pub kf_scheduled_n_per_m: f64,
    pub kf_actual_n_per_m: f64,
    pub kr_scheduled_n_per_m: f64,
    pub kr_actual_n_per_m: f64,
}

/// The law's k_s at the measured nodes n = warm-up + i · stride of the drive, about `rows` of
/// them, and at its last node.
pub fn trace(course: &Course, law: StiffnessLaw, rows: u64) -> Vec<TraceRow> {
    traced(course, [law], rows)
        .into_iter()
        .map(|(t_s, v_m_s, [(target, k)])| TraceRow {
            t_s,
            v_m_s,
            ks_scheduled_n_per_m: target,
            ks_actual_n_per_m: k,
        })
        .collect()
}

/// [`trace`] of the half car's laws, front and rear.
pub fn trace_axles(course: &Course, laws: [StiffnessLaw; 2], rows: u64) -> Vec<AxleTraceRow> {
    traced(course, laws, rows)
        .into_iter()
        .map(
            |(t_s, v_m_s, [(kf_target, kf), (kr_target, kr)])| AxleTraceRow {
                t_s,
                v_m_s,
                kf_scheduled_n_per_m: kf_target,
                kf_actual_n_per_m: kf,
                kr_scheduled_n_per_m: kr_target,
                kr_actual_n_per_m: kr,
            },
        )
        .collect()
}

/// A kept node of a trace: t (s), v (m/s) and each law's (target, k) (N/m).
type Traced<const N: usize> = (f64, f64, [(f64, f64); N]);

/// The nodes [`trace`] keeps.
fn traced<const N: usize>(course: &Course, laws: [StiffnessLaw; N], rows: u64) -> Vec<Traced<N>> {
    let grid = &course.grid;
    let stride = grid.steps.div_ceil(rows.max(1)).max(1);
    let kept = |node: u64| {
        node >= grid.warm_steps
            && ((node - grid.warm_steps).is_multiple_of(stride) || node == grid.total_steps())
    };
    let mut tracks = laws.map(|law| law.start(course.speed(0)));
    let mut out = Vec::new();
    for j in 0..=2 * grid.total_steps() {
        if j > 0 {
            for track in &mut tracks {
                track.advance(course.speed(j));
            }
        }
        if j.is_multiple_of(2) && kept(j / 2) {
            out.push((
                course.time(j),
                course.speed(j),
                tracks.map(|t| (t.target(), t.k())),
            ));
        }
    }
    out
}
