//! Progress of `eval --designs` and `drive`: the library tells (done, total) from none to all,
//! the bar is drawn on a terminal only and never with --quiet, and it changes no number;
//! --quiet also hides the lines saying what runs (the backend, the drive), as `run -q` does.

use crate::common::cli::{cmd, describe, eval_args, s, text, Scratch, BIN};
use crate::common::roads;
use suspgpu::config::{Config, Speeds};
use suspgpu::designs::{frequency_domain_parts, DesignEvaluator};
use suspgpu::drive::course::DriveSetup;
use suspgpu::drive::profile::SpeedProfile;
use suspgpu::drive::schedule::Schedule;
use suspgpu::eval::select::Backend;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::{Design, Model, Objective, RoadClass, Weights};
use suspgpu::sim::Integrator;

/// The reports are (0, total) first and (total, total) last, `done` never falls, and the total
/// only grows.
fn assert_counts_up(reports: &[(usize, usize)], total: usize) {
    assert_eq!(reports.first(), Some(&(0, reports[0].1)), "{reports:?}");
    assert_eq!(reports.last(), Some(&(total, total)), "{reports:?}");
    for w in reports.windows(2) {
        assert!(w[0].0 <= w[1].0 && w[0].1 <= w[1].1, "{reports:?}");
    }
}

fn designs(cfg: &Config, n: usize) -> Vec<Design> {
    (0..n)
        .map(|i| cfg.vehicle.design(10_000.0 + i as f64))
        .collect()
}

#[test]
fn a_design_table_tells_every_design_done_in_both_domains() {
    let mut cfg = Config {
        speeds: Speeds::parse("20").unwrap(),
        ..Config::default()
    };
    cfg.road.realisations = 8;
    cfg.road.length = 0.5;
    cfg.integration.dt = Some(5e-3);
    // 70 000 designs × 8 roads: two parts of at most 2^19 trajectories.
    let table = designs(&cfg, 70_000);
    let mut ends = Vec::new();
    let mut summaries = Vec::new();
    let mut ev = DesignEvaluator::open(&cfg, Model::Mr, Backend::Cpu, None).unwrap();
    ev.evaluate_parts(&table, &mut |part| {
        ends.push(part.end());
        summaries.extend(part.summaries);
        Ok(())
    })
    .unwrap();
    assert_eq!(ends, [65_536, 70_000]);
    assert_eq!(summaries, ev.evaluate(&table).unwrap().summaries);
    // More designs than one frequency-domain part (2^14 at one speed): a report after each.
    let table = designs(&cfg, 16_500);
    let mut ends = Vec::new();
    frequency_domain_parts(&cfg, &table, FreqSum::Continuous, &mut |part| {
        ends.push(part.end());
        Ok(())
    })
    .unwrap();
    assert_eq!(ends, [16_384, 16_500]);
}

#[test]
fn a_drive_tells_each_drive_and_ends_at_the_count_it_reports() {
    let mut cfg = Config::default();
    cfg.integration.integrator = Integrator::ExactW;
    cfg.road.length = 100.0;
    cfg.road.warmup = 10.0;
    let profile = SpeedProfile::parse("ramp:15:30:3").unwrap();
    let setup = DriveSetup::new(&cfg, Model::Mr, roads(RoadClass::A, 2, 9), &profile).unwrap();
    let schedule = Schedule {
        model: Model::Mr,
        objective: Objective::Mixed,
        speeds: vec![15.0, 30.0],
        ks: vec![20_000.0, 15_000.0],
        unused_columns: Vec::new(),
    };
    let design = cfg.vehicle.design(16_000.0);
    let mut reports = Vec::new();
    let report = suspgpu::drive::run(
        &setup,
        schedule,
        0.5,
        &design,
        cfg.search.ks_bounds,
        16_000.0,
        Weights::default(),
        &mut |done, total| reports.push((done, total)),
    )
    .unwrap();
    // The schedule's, the best fixed search's and the classic drive.
    let drives = 1 + report.evaluations + 1;
    assert_counts_up(&reports, drives);
    // Planned up front: the schedule, the 9-point scan, the best k_s and the classic.
    assert_eq!(reports[0], (0, 12));
    assert_eq!(reports.len(), 1 + drives);
    assert!(reports.iter().skip(1).zip(1..).all(|(r, i)| r.0 == i));
}

/// No progress text: the bar's words and the terminal's line erasure.
fn assert_no_progress(args: &[&str], stderr: &str) {
    for word in ["[designs", "[drive", "elapsed", "\x1b["] {
        assert!(!stderr.contains(word), "{word:?} in\n{args:?}\n{stderr}");
    }
}

/// stdout of `args`, after checking that stderr, with and without --quiet, holds no progress
/// (not a terminal), that --quiet changes no stdout, and that it hides the lines saying what
/// runs (those starting with one of `told`, each there without it) and no other.
fn same_quiet_or_not(args: &[&str], told: &[&str]) -> String {
    let quiet = [args, &["--quiet"]].concat();
    let (a, b) = (cmd(args).output().unwrap(), cmd(&quiet).output().unwrap());
    assert_eq!(a.status.code(), Some(0), "{}", describe(args, &a));
    assert_eq!(b.status.code(), Some(0), "{}", describe(&quiet, &b));
    assert_no_progress(args, &text(&a.stderr));
    assert_no_progress(&quiet, &text(&b.stderr));
    assert_eq!(a.stdout, b.stdout, "--quiet changed stdout");
    let (loud, hushed) = (text(&a.stderr), text(&b.stderr));
    let what_runs = |l: &&str| told.iter().any(|t| l.starts_with(t));
    for t in told {
        assert!(
            loud.lines().any(|l| l.starts_with(t)),
            "no {t:?} in\n{loud}"
        );
    }
    let rest: Vec<&str> = loud.lines().filter(|l| !what_runs(l)).collect();
    assert_eq!(
        hushed.lines().collect::<Vec<_>>(),
        rest,
        "--quiet kept a line saying what runs, or hid another: {quiet:?}"
    );
    text(&a.stdout)
}

const TABLE: &str = "ks,c\n12000,900\n16000,1200\n30000,1500\n";

#[test]
fn eval_prints_no_progress_off_a_terminal_and_quiet_hides_the_backend_line() {
    let dir = Scratch::new("progress-eval");
    let table = dir.file("designs.csv", TABLE);
    let time = eval_args(&[
        "--model",
        "linear",
        "--method",
        "time",
        "--designs",
        s(&table),
        "--speeds",
        "10,20",
        "--roads",
        "2",
    ]);
    let rows = same_quiet_or_not(&time, &["backend cpu"]);
    assert_eq!(rows.lines().count(), 1 + 3 * 2, "{rows}");
    let freq = [
        "eval",
        "--model",
        "linear",
        "--designs",
        s(&table),
        "--speeds",
        "10,20",
    ];
    assert_eq!(same_quiet_or_not(&freq, &[]).lines().count(), 1 + 3 * 2);
    // One design, as `run -q` hides its backend line.
    let one = eval_args(&["--model", "linear", "--method", "time"]);
    same_quiet_or_not(&one, &["backend cpu"]);
}

const SCHEDULE: &str =
    "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,30000\nlinear,mixed,40,19000\n";

#[test]
fn drive_prints_no_progress_off_a_terminal_and_quiet_hides_what_runs() {
    let dir = Scratch::new("progress-drive");
    let schedule = dir.file("schedule.csv", SCHEDULE);
    let args = [
        "drive",
        "--schedule",
        s(&schedule),
        "--speed-profile",
        "ramp:15:25:2",
        "--roads",
        "2",
        "--integrator",
        "exact-w",
    ];
    let table = same_quiet_or_not(&args, &["drive: ", "best fixed k_s: "]);
    assert!(table.contains("gain of the schedule over the best fixed k_s"));
}

/// `suspgpu ARGS` on a pseudo-terminal (util-linux `script`): what the terminal received.
fn on_a_terminal(args: &[&str]) -> String {
    let line = std::iter::once(BIN)
        .chain(args.iter().copied())
        .map(|a| format!("'{a}'"))
        .collect::<Vec<_>>()
        .join(" ");
    let out = std::process::Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .env("NO_COLOR", "1")
        .env_remove("SUSPGPU_BACKEND")
        .output()
        .expect("util-linux script runs");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    text(&out.stdout)
}

#[test]
fn on_a_terminal_the_bar_is_drawn_unless_quiet() {
    let dir = Scratch::new("progress-tty");
    let table = dir.file("designs.csv", TABLE);
    let args = ["eval", "--model", "linear", "--designs", s(&table)];
    assert!(
        on_a_terminal(&args).contains("[designs 0/3]"),
        "no bar on a terminal"
    );
    let quiet = on_a_terminal(&[&args[..], &["--quiet"]].concat());
    assert_no_progress(&args, &quiet);
}
