//! `suspgpu drive`: the drive against the constant-speed evaluator, the exact distance of a
//! ramp, the actuator's limits, the best fixed k_s against a brute-force scan, and bad input.

use crate::common::cli::{ok, s, usage_error};
use crate::common::{assert_none_failed, j1, j2, max_rel, roads, travel};
use suspgpu::batch::Item;
use suspgpu::config::Config;
use suspgpu::drive::actuator::{Actuator, StiffnessLaw};
use suspgpu::drive::compare::{best_fixed, fixed, Tally, PLANNED};
use suspgpu::drive::course::DriveSetup;
use suspgpu::drive::profile::{Knot, SpeedProfile};
use suspgpu::drive::schedule::Schedule;
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::eval::Evaluator;
use suspgpu::model::objective::Summary;
use suspgpu::model::{Metrics, Model, Objective, RoadClass, Weights};
use suspgpu::sim::{Integrator, Precision};

/// The default configuration with `integrator`, a short road and a warm-up.
fn config(integrator: Integrator, length: f64) -> Config {
    let mut cfg = Config::default();
    cfg.integration.integrator = integrator;
    cfg.road.length = length;
    cfg.road.warmup = 10.0;
    cfg
}

fn schedule(speeds: &[f64], ks: &[f64]) -> Schedule {
    Schedule {
        model: Model::Mr,
        objective: Objective::Mixed,
        speeds: speeds.to_vec(),
        ks: ks.to_vec(),
        unused_columns: Vec::new(),
    }
}

/// A constant speed v for the time the evaluator takes over `length` m.
fn constant(v: f64, length: f64) -> SpeedProfile {
    SpeedProfile::Table {
        path: "constant.csv".into(),
        knots: vec![Knot { t: 0.0, v }, Knot { t: length / v, v }],
    }
}

fn scheduled<'a>(setup: &DriveSetup, s: &'a Schedule, tau: f64) -> StiffnessLaw<'a> {
    suspgpu::drive::scheduled_law(setup, s, tau).unwrap()
}

/// Every metric of two sets of trajectories agrees to `tol` relative.
fn assert_close(what: &str, a: &[Metrics], b: &[Metrics], tol: f64) {
    assert_none_failed(what, a);
    assert_none_failed(what, b);
    let peak = |m: &Metrics| m.travel_peak;
    let lift = |m: &Metrics| m.lift_off_fraction;
    for (name, f) in [
        ("J1", j1 as fn(&Metrics) -> f64),
        ("J2", j2),
        ("travel", travel),
        ("peak", peak),
        ("lift", lift),
    ] {
        let d = max_rel(a, b, f);
        assert!(d <= tol, "{what}: {name} differs by {d:e} (relative)");
    }
}

/// At a constant speed the drive is the evaluator's run: the same grid (dt = T / ceil(T /
/// dt_max), the warm-up in whole steps), the same roads, the same kernel; only the road's
/// abscissae are computed differently (x_w + v t against k v dt / 2) and the evaluator's vector
/// units fuse multiply-adds, which moves J by rounding (2.4e-16 relative measured here).
#[test]
fn constant_speed_gives_the_evaluators_results() {
    let (v, length) = (20.0, 40.0);
    let cases = [
        (Model::Linear, Integrator::Rk4),
        (Model::Mr, Integrator::ExactW),
        (Model::Mr, Integrator::Rk4),
    ];
    for (model, integrator) in cases {
        let cfg = config(integrator, length);
        let roads = roads(RoadClass::C, 3, 7);
        // A schedule that varies with speed: at 20 m/s it asks for a quarter of the way from
        // 30 000 to 14 000 N/m.
        let s = schedule(&[16.0, 32.0], &[30_000.0, 14_000.0]);
        let ks = 30_000.0 + (v - 16.0) / 16.0 * (14_000.0 - 30_000.0);
        let setup = DriveSetup::new(&cfg, model, roads.clone(), &constant(v, length)).unwrap();
        let design = cfg.vehicle.design(ks);
        let drive = setup.drive(scheduled(&setup, &s, 0.5), &design);

        let mut scenario = cfg.scenario(model, roads).unwrap();
        scenario.speeds = vec![v];
        let prepared = scenario.prepare().unwrap();
        assert_eq!(prepared.grids[0], setup.course.grid);
        let eval = CpuEvaluator::new(Precision::F64)
            .evaluate(&prepared, &[Item { design, speed: 0 }])
            .unwrap();
        assert_close(&format!("{model:?} {integrator:?}"), &drive, &eval, 1e-12);
    }
}

/// The course reads the road at x(t) = x_w + v0 t + a t² / 2 on a ramp.
#[test]
fn ramp_positions_are_the_closed_form() {
    let cfg = config(Integrator::ExactW, 100.0);
    let profile = SpeedProfile::parse("ramp:10:40:6").unwrap();
    let setup = DriveSetup::new(&cfg, Model::Mr, roads(RoadClass::A, 1, 1), &profile).unwrap();
    let c = &setup.course;
    let a = 30.0 / 6.0;
    let x_w = 10.0 * c.grid.warm_steps as f64 * c.grid.dt;
    assert!(x_w >= cfg.road.warmup);
    for j in 0..=2 * c.grid.total_steps() {
        let t = c.time(j);
        let exact = if t < 0.0 {
            x_w + 10.0 * t
        } else {
            x_w + 10.0 * t + 0.5 * a * t * t
        };
        let d = (c.position(j) - exact).abs();
        assert!(d <= 1e-12 * exact.max(1.0), "half node {j}: {d:e} m");
    }
    let end = x_w + 10.0 * 6.0 + 0.5 * a * 36.0;
    assert!((c.reach() - end).abs() <= 1e-12 * end);
}

/// A schedule flat at k drives exactly the fixed-k car, whatever the speed and the actuator.
#[test]
fn flat_schedule_is_the_fixed_drive_bit_for_bit() {
    let cfg = config(Integrator::ExactW, 100.0);
    let profile = SpeedProfile::parse("ramp:12:30:4").unwrap();
    let setup = DriveSetup::new(&cfg, Model::Mr, roads(RoadClass::B, 2, 3), &profile).unwrap();
    let k = 21_000.0;
    let s = schedule(&[10.0, 20.0, 40.0], &[k, k, k]);
    let design = cfg.vehicle.design(k);
    let flat = setup.drive(scheduled(&setup, &s, 0.5), &design);
    assert_none_failed("flat", &flat);
    assert_eq!(flat, setup.drive(StiffnessLaw::Fixed(k), &design));
}

/// A lag of 1 ns is no lag: the drive with τ → 0 is the unlagged schedule's.
#[test]
fn vanishing_lag_is_the_unlagged_schedule() {
    let cfg = config(Integrator::ExactW, 100.0);
    let profile = SpeedProfile::parse("ramp:10:40:5").unwrap();
    let setup = DriveSetup::new(&cfg, Model::Mr, roads(RoadClass::A, 2, 5), &profile).unwrap();
    let s = schedule(&[10.0, 40.0], &[32_000.0, 8_000.0]);
    let design = cfg.vehicle.design(16_000.0);
    let none = setup.drive(scheduled(&setup, &s, 0.0), &design);
    let tiny = setup.drive(scheduled(&setup, &s, 1e-9), &design);
    // The lag is the ramp rate × τ: 4 800 N/m/s × 1 ns, about 3e-10 of k_s.
    assert_close("tau 1e-9 vs 0", &tiny, &none, 1e-8);
    // And a real lag does change the drive.
    let lagged = setup.drive(scheduled(&setup, &s, 0.5), &design);
    assert!(max_rel(&lagged, &none, j1) > 1e-6);
}

/// The actuator as the drive advances it: the closed-form step response at the half-step grid.
#[test]
fn actuator_follows_its_step_response() {
    let (tau, h) = (0.5, 5e-4);
    let a = Actuator::new(tau, h).unwrap();
    let mut k = 8_000.0;
    for n in 1..=4000 {
        k = a.advance(k, 24_000.0, 24_000.0);
        let exact = 24_000.0 - 16_000.0 * (-(n as f64) * h / tau).exp();
        assert!((k - exact).abs() <= 1e-9 * 24_000.0, "step {n}");
    }
}

/// The best fixed k_s is no worse than any k_s of a finer brute-force scan around it.
#[test]
fn best_fixed_beats_a_brute_force_scan() {
    let cfg = config(Integrator::ExactW, 100.0);
    let profile = SpeedProfile::parse("ramp:15:30:3").unwrap();
    let setup = DriveSetup::new(&cfg, Model::Mr, roads(RoadClass::A, 2, 9), &profile).unwrap();
    let design = cfg.vehicle.design(16_000.0);
    let w = Weights::default();
    let mut untold = |_: usize, _: usize| {};
    let tally = &mut Tally::new(PLANNED, &mut untold);
    let (best, _) = best_fixed(&setup, &design, cfg.search.ks_bounds, &w, tally).unwrap();
    let j = |ks: f64| Summary::of(&fixed(&setup, &design, ks).metrics, &w).j;
    let j_best = Summary::of(&best.metrics, &w).j;
    assert!(j_best.is_finite());
    let [lo, hi] = cfg.search.ks_bounds;
    for i in 0..=24 {
        let ks = lo * (hi / lo).powf(i as f64 / 24.0);
        assert!(j_best <= j(ks) + 1e-9 * j_best, "J({ks}) below the best");
    }
    for f in [0.98, 0.995, 1.005, 1.02] {
        let ks = (best.ks * f).clamp(lo, hi);
        assert!(j_best <= j(ks) + 1e-9 * j_best, "J({ks}) below the best");
    }
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

const SCHEDULE: &str =
    "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,30000\nlinear,mixed,40,19000\n";

/// End to end: the table, and drive.csv whose summary gain is the gain of its own road rows.
#[test]
fn cli_drive_writes_consistent_files() {
    let dir = tempfile::tempdir().unwrap();
    let sched = write(dir.path(), "schedule.csv", SCHEDULE);
    let out = dir.path().join("out");
    let args = [
        "drive",
        "--schedule",
        s(&sched),
        "--speed-profile",
        "ramp:15:25:2",
        "--roads",
        "3",
        "--integrator",
        "exact-w",
        "--out",
        s(&out),
    ];
    let stdout = ok(&args);
    assert!(stdout.contains("gain of the schedule over the best fixed k_s"));
    let text = std::fs::read_to_string(out.join("drive.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let headers = reader.headers().unwrap().clone();
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let num = |r: &csv::StringRecord, name: &str| r[col(name)].parse::<f64>().unwrap();
    let mean_j = |design: &str| {
        let js: Vec<f64> = rows
            .iter()
            .filter(|r| &r[col("design")] == design && !r[col("realisation")].is_empty())
            .map(|r| num(r, "J_n"))
            .collect();
        assert_eq!(js.len(), 3);
        js.iter().sum::<f64>() / 3.0
    };
    let summary = rows
        .iter()
        .find(|r| &r[col("design")] == "best-fixed" && r[col("realisation")].is_empty())
        .unwrap();
    let gain = (mean_j("best-fixed") - mean_j("scheduled")) / mean_j("best-fixed") * 100.0;
    assert!((num(summary, "gain_pct") - gain).abs() <= 1e-9 * gain.abs().max(1e-6));
    let (lo, hi) = (
        num(summary, "gain_ci_low_pct"),
        num(summary, "gain_ci_high_pct"),
    );
    assert!(lo < gain && gain < hi);
    let trace = std::fs::read_to_string(out.join("drive_trace.csv")).unwrap();
    assert!(trace.starts_with("t_s,v_m_s,ks_scheduled_n_per_m,ks_actual_n_per_m\n"));
    // k(0) = k_sched(v(0)): 30 000 + 5/30 × (19 000 - 30 000).
    let first: Vec<f64> = trace
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let k0 = 30_000.0 + 5.0 / 30.0 * (19_000.0 - 30_000.0);
    assert!(
        (first[2] - k0).abs() < 1e-9 && (first[3] - k0).abs() < 1e-9,
        "{first:?}"
    );
}

fn drive_error(extra: &[&str], profile: &str, schedule: &std::path::Path, needles: &[&str]) {
    let mut args = vec![
        "drive",
        "--schedule",
        s(schedule),
        "--speed-profile",
        profile,
    ];
    args.extend_from_slice(extra);
    usage_error(&args, needles);
}

#[test]
fn bad_inputs_exit_2_with_one_clear_line() {
    let dir = tempfile::tempdir().unwrap();
    let sched = write(dir.path(), "schedule.csv", SCHEDULE);
    let back = write(dir.path(), "back.csv", "t_s,v_m_s\n0,10\n5,20\n5,25\n");
    let stop = write(dir.path(), "stop.csv", "t_s,v_m_s\n0,10\n5,0\n");
    let words = write(dir.path(), "words.csv", "t_s,v_m_s\n0,10\n5,fast\n");
    let one = write(dir.path(), "one.csv", "t_s,v_m_s\n0,10\n");
    drive_error(&[], s(&back), &sched, &["back.csv:4", "increase strictly"]);
    drive_error(&[], s(&stop), &sched, &["stop.csv:3", "> 0 m/s"]);
    drive_error(&[], s(&words), &sched, &["words.csv:3", "t_s,v_m_s"]);
    drive_error(&[], s(&one), &sched, &["one.csv", "at least two knots"]);
    drive_error(&[], "ramp:10:40", &sched, &["ramp:10:40", "ramp:V0:V1:T"]);
    drive_error(
        &[],
        "ramp:10:-40:60",
        &sched,
        &["ramp:10:-40:60", "> 0 m/s"],
    );
    let missing = dir.path().join("nowhere.csv");
    drive_error(&[], s(&missing), &sched, &["nowhere.csv"]);
    drive_error(&[], "ramp:10:40:6", &missing, &["nowhere.csv"]);
    drive_error(
        &["--model", "mr"],
        "ramp:10:40:6",
        &sched,
        &["model = mr", "linear only"],
    );
    drive_error(
        &["--actuator-tau", "-1"],
        "ramp:10:40:6",
        &sched,
        &["actuator tau", ">= 0 s"],
    );
    let bad = write(
        dir.path(),
        "bad.csv",
        "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,-5\n",
    );
    drive_error(&[], "ramp:10:40:6", &bad, &["bad.csv:2", "> 0"]);
    // The drive runs the paper's fixed damper: a control law, asked for or in the schedule's
    // rows of the model driven, is refused rather than driven with the wrong damper.
    let fixed = write(
        dir.path(),
        "fixed.csv",
        "model,objective,speed_m_s,ks_n_per_m\nmr,mixed,10,30000\nmr,mixed,40,20000\n",
    );
    drive_error(
        &["--model", "mr", "--control", "skyhook"],
        "ramp:10:40:6",
        &fixed,
        &["control = skyhook", "fixed MR damper"],
    );
    let controlled = write(
        dir.path(),
        "controlled.csv",
        "model,objective,control,speed_m_s,ks_n_per_m\nmr,mixed,hybrid,10,30000\n",
    );
    drive_error(
        &["--model", "mr"],
        "ramp:10:40:6",
        &controlled,
        &["control law hybrid", "fixed damper"],
    );
}
