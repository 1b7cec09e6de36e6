//! `suspgpu drive`: a study's stiffness schedule tried on a car whose speed changes. The car
//! drives one long road per realisation (sampled in space, so a changing speed does not distort
//! it) while k_s follows the schedule through a first-order actuator, and the drive is compared
//! with the best fixed k_s and the classic one over the same drive and roads. The half car
//! drives the same way with its rear axle on the road a wheelbase behind the front and each
//! axle's stiffness following its own column of the schedule through its own actuator,
//! against the best fixed (k_f, k_r) and the classic design.

pub mod actuator;
pub mod compare;
pub mod course;
pub mod output;
pub mod profile;
pub mod schedule;

use crate::config::{Config, Objectives, StudyConfig};
use crate::error::Result;
use crate::model::objective::Summary;
use crate::model::{Design, HalfCarDesign, HalfCarMetrics, Metrics, Objective, Weights};
use actuator::{Actuator, StiffnessLaw};
use compare::{car_metrics, FixedAxles, FixedDrive, Gain, Tally};
use course::DriveSetup;
use schedule::Schedule;

/// The weights of J and the classic k_s (N/m) of a study's objective, as the study used them.
pub fn objective_terms(cfg: &Config, objective: Objective) -> (Weights, f64) {
    [Objectives::All, Objectives::Custom]
        .into_iter()
        .flat_map(|o| {
            StudyConfig {
                objective: o,
                ..cfg.study.clone()
            }
            .objectives(&cfg.weights)
        })
        .find(|(o, _, _)| *o == objective)
        .map(|(_, w, ks)| (w, ks))
        .expect("every objective is among All and Custom")
}

/// k_s from `schedule` through an actuator of time constant `tau` (s), advanced by the half
/// steps of the drive's grid.
pub fn scheduled_law<'a>(
    setup: &DriveSetup,
    schedule: &'a Schedule,
    tau: f64,
) -> Result<StiffnessLaw<'a>> {
    Ok(StiffnessLaw::Scheduled {
        schedule,
        actuator: Actuator::new(tau, setup.course.grid.dt / 2.0)?,
    })
}

/// Each axle's k_s from its schedule in `schedules` (front, rear) through an actuator of time
/// constant `tau` (s) of its own.
pub fn scheduled_laws<'a>(
    setup: &DriveSetup,
    schedules: &'a [Schedule; 2],
    tau: f64,
) -> Result<[StiffnessLaw<'a>; 2]> {
    let [front, rear] = schedules;
    Ok([
        scheduled_law(setup, front, tau)?,
        scheduled_law(setup, rear, tau)?,
    ])
}

/// What a drive found.
#[derive(Clone, Debug)]
pub struct DriveReport {
    pub schedule: Schedule,
    pub weights: Weights,
    /// The actuator's time constant τ, s.
    pub actuator_tau: f64,
    /// The scheduled drive, one per road realisation.
    pub scheduled: Vec<Metrics>,
    pub best_fixed: FixedDrive,
    pub classic: FixedDrive,
    /// The schedule's gain over the best fixed k_s and over the classic k_s.
    pub gain_over_best: Gain,
    pub gain_over_classic: Gain,
    /// Drives the search for the best fixed k_s took.
    pub evaluations: usize,
}

/// Drives the schedule and the fixed stiffnesses over `setup`, telling `progress` (drives done,
/// drives planned) after each; the search for the best fixed k_s runs over `bounds` (N/m).
#[allow(clippy::too_many_arguments)]
pub fn run(
    setup: &DriveSetup,
    schedule: Schedule,
    actuator_tau: f64,
    design: &Design,
    bounds: [f64; 2],
    classic_ks: f64,
    weights: Weights,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<DriveReport> {
    // The schedule's drive, the search's and the classic one.
    let mut tally = Tally::new(1 + compare::PLANNED + 1, progress);
    let scheduled = setup.drive(scheduled_law(setup, &schedule, actuator_tau)?, design);
    tally.drove();
    let (best_fixed, evaluations) =
        compare::best_fixed(setup, design, bounds, &weights, &mut tally)?;
    let classic = compare::fixed(setup, design, classic_ks);
    tally.drove();
    // A signal skips the drives left: their metrics are not results.
    crate::signal::check()?;
    let drives = [
        ("the schedule".to_string(), &scheduled),
        (
            format!("the best fixed k_s = {:e} N/m", best_fixed.ks),
            &best_fixed.metrics,
        ),
        (
            format!("the classic k_s = {classic_ks:e} N/m"),
            &classic.metrics,
        ),
    ];
    for (name, metrics) in drives {
        Summary::of(metrics, &weights).require(|| format!("{name} over the drive"))?;
    }
    Ok(DriveReport {
        gain_over_best: Gain::of(&scheduled, &best_fixed.metrics, &weights),
        gain_over_classic: Gain::of(&scheduled, &classic.metrics, &weights),
        schedule,
        weights,
        actuator_tau,
        scheduled,
        best_fixed,
        classic,
        evaluations,
    })
}

/// What a half car's drive found: the schedule per axle against the best fixed (k_f, k_r) and
/// the classic design, every drive's J the car's (MODEL.md §14).
#[derive(Clone, Debug)]
pub struct HalfCarDriveReport {
    /// Front, rear: one schedule per axle over the same speeds.
    pub schedules: [Schedule; 2],
    pub weights: Weights,
    /// The actuators' time constant τ, s (the same at each axle).
    pub actuator_tau: f64,
    /// The scheduled drive, one per road realisation.
    pub scheduled: Vec<HalfCarMetrics>,
    pub best_fixed: FixedAxles,
    pub classic: FixedAxles,
    /// The schedule's gain over the best fixed (k_f, k_r) and over the classic design.
    pub gain_over_best: Gain,
    pub gain_over_classic: Gain,
    /// Drives the search for the best fixed (k_f, k_r) took.
    pub evaluations: usize,
}

/// [`run`] for the half car: the schedules per axle, the best fixed (k_f, k_r) with each axle
/// within `bounds` (N/m) and the classic k_s at both axles.
#[allow(clippy::too_many_arguments)]
pub fn run_half_car(
    setup: &DriveSetup,
    schedules: [Schedule; 2],
    actuator_tau: f64,
    design: &HalfCarDesign,
    bounds: [f64; 2],
    classic_ks: f64,
    weights: Weights,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<HalfCarDriveReport> {
    let mut tally = Tally::new(1 + compare::PLANNED_AXLES + 1, progress);
    let scheduled = setup.drive_half_car(scheduled_laws(setup, &schedules, actuator_tau)?, design);
    tally.drove();
    let (best_fixed, evaluations) =
        compare::best_fixed_axles(setup, design, bounds, &weights, &mut tally)?;
    let classic = compare::fixed_axles(setup, design, [classic_ks; 2]);
    tally.drove();
    crate::signal::check()?;
    let [bf, br] = best_fixed.ks;
    let drives = [
        ("the schedule".to_string(), &scheduled),
        (
            format!("the best fixed k_f = {bf:e}, k_r = {br:e} N/m"),
            &best_fixed.metrics,
        ),
        (
            format!("the classic k_f = k_r = {classic_ks:e} N/m"),
            &classic.metrics,
        ),
    ];
    for (name, metrics) in drives {
        Summary::of(&car_metrics(metrics), &weights)
            .require(|| format!("{name} over the half car's drive"))?;
    }
    let car = car_metrics(&scheduled);
    Ok(HalfCarDriveReport {
        gain_over_best: Gain::of(&car, &car_metrics(&best_fixed.metrics), &weights),
        gain_over_classic: Gain::of(&car, &car_metrics(&classic.metrics), &weights),
        schedules,
        weights,
        actuator_tau,
        scheduled,
        best_fixed,
        classic,
        evaluations,
    })
}
