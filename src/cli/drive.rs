//! `suspgpu drive`: a study's stiffness schedule in a drive whose speed changes, against the
//! best fixed and the classic k_s over the same drive and roads.

use super::args::{load_config, PhysicsArgs};
use crate::config::Config;
use crate::drive::course::{trace, DriveSetup};
use crate::drive::output::{drive_rows, table};
use crate::drive::profile::SpeedProfile;
use crate::drive::schedule::Schedule;
use crate::drive::{objective_terms, scheduled_law};
use crate::error::Result;
use crate::model::{Model, RoadSet};
use crate::output::files::{to_csv, write_atomic};
use crate::output::folder::RunFolder;
use crate::output::progress::CountBar;
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;

/// Rows of the drive trace (its ends included).
const TRACE_ROWS: u64 = 1000;

#[derive(Debug, Clone, Args)]
pub struct DriveArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    /// The study's schedule.csv (`suspgpu run` writes it): k_s against speed.
    #[arg(long, value_name = "FILE")]
    pub schedule: PathBuf,
    /// The schedule's model to drive (default: the model of the file's first row).
    #[arg(long, value_enum)]
    pub model: Option<Model>,
    /// ramp:V0:V1:T (from V0 to V1 m/s in T s) or a CSV file t_s,v_m_s (piecewise linear).
    #[arg(long, value_name = "PROFILE", value_parser = speed_profile)]
    pub speed_profile: SpeedProfile,
    /// Time constant τ of the stiffness actuator dk/dt = (k_sched(v) - k) / τ, s (0: no lag).
    #[arg(
        long,
        value_name = "S",
        default_value_t = 0.5,
        allow_hyphen_values = true
    )]
    pub actuator_tau: f64,
    /// Bounds of the search for the best fixed k_s, N/m: the study's (default: the
    /// configuration's).
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true, value_parser = super::run::ks_bounds)]
    pub ks_bounds: Option<[f64; 2]>,
    /// Folder for drive.csv and drive_trace.csv (created if needed; empty, or --force).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the results of an earlier run in --out.
    #[arg(long, requires = "out")]
    pub force: bool,
    /// No progress on stderr, nor the lines saying what runs (notes and errors stay).
    #[arg(short, long)]
    pub quiet: bool,
}

fn speed_profile(text: &str) -> std::result::Result<SpeedProfile, String> {
    SpeedProfile::parse(text).map_err(|e| e.to_string())
}

/// What the drive tells the user about its inputs, before it runs.
fn notes(a: &DriveArgs, cfg: &Config, setup: &DriveSetup, schedule: &Schedule) -> Vec<String> {
    let mut notes = Vec::new();
    let [lo, hi] = setup.course.motion.speed_range();
    let [s_lo, s_hi] = schedule.speed_range();
    if lo < s_lo || hi > s_hi {
        notes.push(format!(
            "the drive's speeds {lo}..{hi} m/s leave the schedule's {s_lo}..{s_hi} m/s: outside it k_s is held at the end rows' value"
        ));
    }
    if !schedule.unused_columns.is_empty() {
        notes.push(format!(
            "the schedule's column(s) {} are not followed: the drive varies k_s only, the damping is the configuration's",
            schedule.unused_columns.join(", ")
        ));
    }
    let roads = &setup.scenario.roads;
    if !matches!(**roads, RoadSet::Measured(_)) {
        let period = 1.0 / cfg.road.harmonics.d_omega;
        let reach = setup.course.reach();
        if reach > period {
            notes.push(format!(
                "the harmonic road repeats every {period:.1} m (1/dOmega): the drive reads {reach:.1} m, {:.1} periods (--d-omega sets the period)",
                reach / period
            ));
        }
    }
    let p = &a.physics;
    for (flag, given) in [
        ("--length", p.length.is_some()),
        ("--speeds", p.speeds.is_some()),
        ("--precision", p.precision.is_some()),
    ] {
        if given {
            notes.push(format!(
                "{flag} is not used: the speed profile sets the drive, which runs in f64"
            ));
        }
    }
    notes
}

/// Refuses a drive whose step is past the stability limit (MODEL.md §8) for a k_s it drives:
/// the schedule's rows, the bounds of the best fixed k_s and the classic one, at the lowest and
/// highest speed of the drive.
fn check_steps(
    cfg: &Config,
    setup: &DriveSetup,
    schedule: &Schedule,
    bounds: [f64; 2],
    classic_ks: f64,
) -> Result<()> {
    let ks = schedule.ks.iter().chain(&bounds).chain([&classic_ks]);
    let designs: Vec<_> = ks.map(|&k| cfg.vehicle.design(k)).collect();
    let dt = setup.course.grid.dt;
    let [low, high] = setup.course.motion.speed_range();
    let source = "the schedule's rows, --ks-bounds and the classic k_s";
    cfg.check_steps_at(schedule.model, &designs, &[(low, dt), (high, dt)], source)
}

pub fn run(a: DriveArgs) -> Result<()> {
    let cfg = load_config(&a.physics)?;
    super::refuse_half_car(&cfg, "drive")?;
    let schedule = Schedule::read(&a.schedule, a.model)?;
    // Checked and locked before the drive runs, as a study's.
    let folder = a
        .out
        .as_deref()
        .map(|dir| RunFolder::open(dir, false, a.force))
        .transpose()?;
    let (weights, classic_ks) = objective_terms(&cfg, schedule.objective);
    let roads = Arc::new(cfg.road.build()?);
    let setup = DriveSetup::new(&cfg, schedule.model, roads, &a.speed_profile)?;
    super::tell(
        a.quiet,
        &format!(
            "drive: {}, schedule {} ({} {}, {} speeds)",
            a.speed_profile.describe(),
            a.schedule.display(),
            schedule.model.name(),
            schedule.objective.name(),
            schedule.speeds.len()
        ),
    );
    for note in notes(&a, &cfg, &setup, &schedule) {
        eprintln!("note: {note}");
    }
    let bounds = a.ks_bounds.unwrap_or(cfg.search.ks_bounds);
    let design = cfg.vehicle.design(classic_ks);
    check_steps(&cfg, &setup, &schedule, bounds, classic_ks)?;
    let mut bar = CountBar::drives(a.quiet);
    let report = crate::drive::run(
        &setup,
        schedule,
        a.actuator_tau,
        &design,
        bounds,
        classic_ks,
        weights,
        &mut |done, total| bar.tell(done, total),
    )?;
    drop(bar);
    super::tell(
        a.quiet,
        &format!(
            "best fixed k_s: {} drives (log scan of the k_s bounds {:?} N/m, then Brent)",
            report.evaluations, bounds
        ),
    );
    super::emit(&table(&setup, &report))?;
    if let Some(folder) = folder {
        let law = scheduled_law(&setup, &report.schedule, a.actuator_tau)?;
        let files = [
            ("drive.csv", to_csv(&drive_rows(&report))),
            (
                "drive_trace.csv",
                to_csv(&trace(&setup.course, law, TRACE_ROWS)),
            ),
        ];
        for (name, text) in files {
            write_atomic(&folder.staging().join(name), text.as_bytes())?;
        }
        for path in folder.commit()? {
            eprintln!("wrote {}", path.display());
        }
    }
    Ok(())
}
