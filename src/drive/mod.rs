//! `suspgpu drive`: a study's stiffness schedule tried on a car whose speed changes. The car
//! drives one long road per realisation (sampled in space, so a changing speed does not distort
//! it) while k_s follows the schedule through a first-order actuator, and the drive is compared
//! with the best fixed k_s and the classic one over the same drive and roads.

pub mod actuator;
pub mod compare;
pub mod course;
pub mod output;
pub mod profile;
pub mod schedule;

use crate::config::{Config, Objectives, StudyConfig};
use crate::error::Result;
use crate::model::objective::Summary;
use crate::model::{Design, Metrics, Objective, Weights};
use actuator::{Actuator, StiffnessLaw};
use compare::{FixedDrive, Gain, Tally};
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
