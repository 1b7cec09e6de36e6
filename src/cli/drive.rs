//! `suspgpu drive`: a study's stiffness schedule in a drive whose speed changes, against the
//! best fixed and the classic k_s over the same drive and roads; with `--vehicle half-car` the
//! half car's schedule per axle against the best fixed (k_f, k_r) and the classic design.

use super::args::{load_config, PhysicsArgs};
use crate::config::Config;
use crate::drive::course::{trace, trace_axles, DriveSetup};
use crate::drive::output::{drive_rows, half_car_drive_rows, half_car_table, table};
use crate::drive::profile::SpeedProfile;
use crate::drive::schedule::Schedule;
use crate::drive::{objective_terms, scheduled_law, scheduled_laws};
use crate::error::Result;
use crate::model::half_car::AXLE_NAMES;
use crate::model::{Design, HalfCarDesign, Model, RoadSet, VehicleKind};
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
    /// The study's schedule.csv (`suspgpu run` writes it): k_s against speed (with `--vehicle
    /// half-car`: k_f and k_r, columns kf_n_per_m and kr_n_per_m).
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
    /// configuration's); the half car's k_f and k_r each within them.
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
    let half_car = cfg.vehicle_kind == VehicleKind::HalfCar;
    let (stiffness, varied) = match half_car {
        false => ("k_s is", "k_s"),
        true => ("k_f and k_r are", "k_f and k_r"),
    };
    let mut notes = Vec::new();
    let [lo, hi] = setup.course.motion.speed_range();
    let [s_lo, s_hi] = schedule.speed_range();
    if lo < s_lo || hi > s_hi {
        notes.push(format!(
            "the drive's speeds {lo}..{hi} m/s leave the schedule's {s_lo}..{s_hi} m/s: outside it {stiffness} held at the end rows' value"
        ));
    }
    if !schedule.unused_columns.is_empty() {
        notes.push(format!(
            "the schedule's column(s) {} are not followed: the drive varies {varied} only, the damping is the configuration's",
            schedule.unused_columns.join(", ")
        ));
    }
    let roads = &setup.scenario.roads;
    if half_car && matches!(**roads, RoadSet::Measured(_)) {
        notes.push(format!(
            "the measured profile has no road behind its start: the rear axle starts there and the front {:.3} m (the wheelbase) on, so the first wheelbase is met by the rear axle only",
            cfg.half_car.wheelbase()
        ));
    }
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
    if cfg.vehicle_kind == VehicleKind::HalfCar {
        return run_half_car(a, cfg);
    }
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
        write_files(folder, files)?;
    }
    Ok(())
}

/// [`check_steps`] for the half car: each axle as its corner's quarter car (exact at DI = 1, as
/// [`Config::check_half_car_steps`]) at its schedule's rows, the bounds and the classic k_s.
fn check_half_car_steps(
    cfg: &Config,
    setup: &DriveSetup,
    schedules: &[Schedule; 2],
    bounds: [f64; 2],
    classic_ks: f64,
) -> Result<()> {
    let dt = setup.course.grid.dt;
    let [low, high] = setup.course.motion.speed_range();
    let classic = cfg.vehicle.design(classic_ks);
    let corners = cfg.half_car.corners(&HalfCarDesign {
        axles: [classic; 2],
    });
    for ((corner, schedule), name) in corners.into_iter().zip(schedules).zip(AXLE_NAMES) {
        let at_corner = Config {
            vehicle: corner,
            ..cfg.clone()
        };
        let ks = schedule.ks.iter().chain(&bounds).chain([&classic_ks]);
        let designs: Vec<Design> = ks.map(|&k| cfg.vehicle.design(k)).collect();
        let source = format!("{name} axle: the schedule's rows, --ks-bounds and the classic k_s");
        at_corner.check_steps_at(
            schedules[0].model,
            &designs,
            &[(low, dt), (high, dt)],
            &source,
        )?;
    }
    Ok(())
}

/// `drive --vehicle half-car`: the schedule per axle (kf_n_per_m, kr_n_per_m), the rear axle on
/// the road a wheelbase behind the front, against the best fixed (k_f, k_r) and the classic
/// k_s at both axles.
fn run_half_car(a: DriveArgs, cfg: Config) -> Result<()> {
    let schedules = Schedule::read_axles(&a.schedule, a.model)?;
    let folder = a
        .out
        .as_deref()
        .map(|dir| RunFolder::open(dir, false, a.force))
        .transpose()?;
    let (model, objective) = (schedules[0].model, schedules[0].objective);
    let (weights, classic_ks) = objective_terms(&cfg, objective);
    let roads = Arc::new(cfg.road.build()?);
    let setup = DriveSetup::new(&cfg, model, roads, &a.speed_profile)?;
    super::tell(
        a.quiet,
        &format!(
            "drive: half car, {}, schedule {} ({} {}, {} speeds, k_f and k_r)",
            a.speed_profile.describe(),
            a.schedule.display(),
            model.name(),
            objective.name(),
            schedules[0].speeds.len()
        ),
    );
    for note in notes(&a, &cfg, &setup, &schedules[0]) {
        eprintln!("note: {note}");
    }
    let bounds = a.ks_bounds.unwrap_or(cfg.search.ks_bounds);
    let design = HalfCarDesign {
        axles: [cfg.vehicle.design(classic_ks); 2],
    };
    check_half_car_steps(&cfg, &setup, &schedules, bounds, classic_ks)?;
    let mut bar = CountBar::drives(a.quiet);
    let report = crate::drive::run_half_car(
        &setup,
        schedules,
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
            "best fixed (k_f, k_r): {} drives (a 5 x 5 log grid of the bounds {:?} N/m at each axle, then Nelder-Mead)",
            report.evaluations, bounds
        ),
    );
    super::emit(&half_car_table(&setup, &report))?;
    if let Some(folder) = folder {
        let laws = scheduled_laws(&setup, &report.schedules, a.actuator_tau)?;
        let files = [
            ("drive.csv", to_csv(&half_car_drive_rows(&report))),
            (
                "drive_trace.csv",
                to_csv(&trace_axles(&setup.course, laws, TRACE_ROWS)),
            ),
        ];
        write_files(folder, files)?;
    }
    Ok(())
}

/// Writes a drive's files into `folder`, staged then committed as one set, and says where.
fn write_files(folder: RunFolder, files: [(&str, String); 2]) -> Result<()> {
    for (name, text) in files {
        write_atomic(&folder.staging().join(name), text.as_bytes())?;
    }
    for path in folder.commit()? {
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
