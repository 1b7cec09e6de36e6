//! `suspgpu drive --vehicle half-car`: the half car's drive against independent computations.
//! At dynamic index 1 each axle is the quarter car of its corner mass driven on its own road
//! (the front's at x, the rear's a wheelbase behind); at a constant speed with a flat schedule
//! the drive is the evaluator's run of the half car; the best fixed (k_f, k_r) against a
//! brute-force grid; and the refusals.

use crate::common::cli::{ok, s, usage_error};
use crate::common::roads;
use std::sync::Arc;
use suspgpu::batch::{Item, MetricSet};
use suspgpu::config::Config;
use suspgpu::drive::actuator::StiffnessLaw;
use suspgpu::drive::compare::{best_fixed_axles, car_metrics, fixed_axles, Tally, PLANNED_AXLES};
use suspgpu::drive::course::DriveSetup;
use suspgpu::drive::profile::{Knot, SpeedProfile};
use suspgpu::drive::schedule::Schedule;
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::eval::Evaluator;
use suspgpu::model::half_car::{Axle, HalfCar, HalfCarDesign, FRONT, REAR};
use suspgpu::model::objective::Summary;
use suspgpu::model::road::RoadProfile;
use suspgpu::model::{
    Design, HalfCarMetrics, Metrics, Model, Objective, RoadClass, RoadSet, VehicleKind, Weights,
};
use suspgpu::sim::{Integrator, Precision};

/// |a/b − 1|, 0 where both are equal (0 included).
fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a / b - 1.0).abs()
    }
}

/// The largest relative difference over every metric of two trajectories (the lift-off
/// fraction absolute), NaN where either is NaN.
fn worst(a: &Metrics, b: &Metrics) -> f64 {
    assert!(!a.failed && !b.failed && a.j1 > 0.0, "{a:?}\n{b:?}");
    [
        rel(a.j1, b.j1),
        rel(a.j2, b.j2),
        rel(a.j1_wk, b.j1_wk),
        rel(a.a_w, b.a_w),
        rel(a.travel_rms, b.travel_rms),
        rel(a.travel_peak, b.travel_peak),
        (a.lift_off_fraction - b.lift_off_fraction).abs(),
    ]
    .into_iter()
    .fold(0.0, |m, v| if v.is_nan() || v > m { v } else { m })
}

/// The largest relative difference over every metric of two half cars' trajectories: the
/// car's, each axle's, heave, pitch and the seat's a_w.
fn worst_half_car(a: &HalfCarMetrics, b: &HalfCarMetrics) -> f64 {
    [
        worst(&a.car, &b.car),
        worst(&a.axles[FRONT], &b.axles[FRONT]),
        worst(&a.axles[REAR], &b.axles[REAR]),
        rel(a.heave_rms, b.heave_rms),
        rel(a.pitch_rms, b.pitch_rms),
    ]
    .into_iter()
    .fold(0.0, |m, v| if v.is_nan() || v > m { v } else { m })
}

/// The half car `car` in the default configuration with `integrator`, a short road and a
/// warm-up.
fn config(car: HalfCar, integrator: Integrator, length: f64) -> Config {
    let mut cfg = Config {
        vehicle_kind: VehicleKind::HalfCar,
        half_car: car,
        ..Config::default()
    };
    cfg.integration.integrator = integrator;
    cfg.road.length = length;
    cfg.road.warmup = 10.0;
    cfg
}

/// The quarter car of the half car's corner `corner` (sprung mass m_f or m_r, that axle's
/// wheel and tyre) in the same configuration.
fn corner_config(cfg: &Config, corner: usize) -> Config {
    let mut q = cfg.clone();
    q.vehicle_kind = VehicleKind::QuarterCar;
    q.vehicle = cfg.half_car.corners(&HalfCarDesign::default())[corner].clone();
    q.half_car = HalfCar::default();
    q
}

/// The car with I_p = m_b a b (dynamic index 1) and its axles at `a` ahead of and `b` behind G.
fn decoupled(a: f64, b: f64) -> HalfCar {
    let car = HalfCar::default();
    let axle = |position| Axle {
        position,
        ..car.axles[FRONT]
    };
    HalfCar {
        pitch_inertia: car.body_mass * a * b,
        axles: [axle(a), axle(-b)],
        ..car
    }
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

fn scheduled<'a>(setup: &DriveSetup, s: &'a Schedule) -> StiffnessLaw<'a> {
    suspgpu::drive::scheduled_law(setup, s, 0.5).unwrap()
}

/// Front and rear designs that differ (k_s is the schedule's at each step).
fn uneven(cfg: &Config) -> HalfCarDesign {
    HalfCarDesign {
        axles: [
            Design {
                damper_scale: 0.8,
                ..cfg.vehicle.design(21_000.0)
            },
            Design {
                damper_scale: 1.3,
                damping: 1_700.0,
                ..cfg.vehicle.design(15_000.0)
            },
        ],
    }
}

/// The cases both equivalences run: the linear model and the MR model under both integrators.
const CASES: [(Model, Integrator); 3] = [
    (Model::Linear, Integrator::Rk4),
    (Model::Mr, Integrator::ExactW),
    (Model::Mr, Integrator::Rk4),
];

/// DI = 1 and a = b, a constant speed and a flat schedule per axle: the front axle is the
/// quarter car of mass m_f driven on the same road (read at x, as the half car's front), and
/// the rear the evaluator's quarter car of mass m_r on the samples the half car's rear reads
/// (the road at x − L, one period on). Every metric within 1e-12, CPU f64.
#[test]
fn unit_dynamic_index_axles_are_quarter_car_drives() {
    let (v, length) = (20.0, 40.0);
    let mut seen = 0.0f64;
    for (model, integrator) in CASES {
        let cfg = config(decoupled(1.3, 1.3), integrator, length);
        let roads = roads(RoadClass::C, 3, 7);
        let design = uneven(&cfg);
        let flat = design.axles.map(|d| schedule(&[10.0, 40.0], &[d.ks, d.ks]));
        let profile = constant(v, length);
        let setup = DriveSetup::new(&cfg, model, roads.clone(), &profile).unwrap();
        let drive = setup.drive_half_car(
            [
                scheduled(&setup, &flat[FRONT]),
                scheduled(&setup, &flat[REAR]),
            ],
            &design,
        );

        let front_cfg = corner_config(&cfg, FRONT);
        let front = DriveSetup::new(&front_cfg, model, roads.clone(), &profile).unwrap();
        let front = front.drive(scheduled(&front, &flat[FRONT]), &design.axles[FRONT]);

        let mut scenario = cfg.scenario(model, roads).unwrap();
        scenario.speeds = vec![v];
        let prepared = scenario.prepare().unwrap();
        assert_eq!(prepared.grids[0], setup.course.grid);
        let rear = CpuEvaluator::new(Precision::F64)
            .evaluate(
                &prepared.corner_as_quarter_car(REAR).unwrap(),
                &[Item {
                    design: design.axles[REAR],
                    speed: 0,
                }],
            )
            .unwrap();
        for road in 0..3 {
            for (corner, want) in [(FRONT, &front[road]), (REAR, &rear[road])] {
                let e = worst(&drive[road].axles[corner], want);
                seen = seen.max(e);
                assert!(
                    e <= 1e-12,
                    "{model:?} {integrator:?}, corner {corner}, road {road}: {e:e}"
                );
            }
        }
    }
    eprintln!("half-car drive at DI = 1 against quarter cars: worst relative {seen:.1e}");
}

/// A measured profile: heights of a harmonic road at 1/256 m from x = `from` m for `length` m
/// (both multiples of 1/256 m, so that every abscissa and the grid the profile is put on are
/// exact), flat (0) over its first `flat` m and faded in over 2 m after, written as it starts
/// at 0.
fn measured(road: &RoadProfile, from: f64, length: f64, flat: f64) -> RoadProfile {
    let n = (length * 256.0) as usize;
    let points: Vec<(f64, f64)> = (0..=n)
        .map(|i| {
            let x = i as f64 / 256.0;
            let z = road.at(from + x + 200.0);
            let f = ((from + x - flat) / 2.0).clamp(0.0, 1.0);
            (x, z * f * f * (3.0 - 2.0 * f))
        })
        .collect();
    RoadProfile::from_measured(&points).unwrap()
}

/// DI = 1 (a ≠ b: m_f ≠ m_r) on a measured profile, along a ramp, each axle following a
/// schedule of its own through its actuator: the rear axle starts at the profile's start and the
/// front a wheelbase L on, so the rear is the quarter car of mass m_r driving the profile and
/// the front the quarter car of mass m_f driving the same profile with its first L cut off.
/// Every metric within 1e-12, CPU f64 (L = 2.625 m, a multiple of the profile's 1/256 m, so
/// that the cut profile is the same grid points; a cell fraction rounds differently).
#[test]
fn unit_dynamic_index_on_a_measured_profile_along_a_ramp() {
    let car = decoupled(1.25, 1.375);
    let l = car.wheelbase();
    let harmonic = roads(RoadClass::B, 1, 3).profile(0).unwrap().into_owned();
    let whole = measured(&harmonic, 0.0, 160.0, 5.0);
    let cut = measured(&harmonic, l, 160.0 - l, 5.0);
    let profile = SpeedProfile::parse("ramp:12:28:5").unwrap();
    let fronts = schedule(&[10.0, 30.0], &[30_000.0, 14_000.0]);
    let rears = schedule(&[10.0, 20.0, 30.0], &[12_000.0, 26_000.0, 18_000.0]);
    let mut seen = 0.0f64;
    for (model, integrator) in CASES {
        let cfg = config(car.clone(), integrator, 100.0);
        let design = uneven(&cfg);
        let set = |p: &RoadProfile| Arc::new(RoadSet::measured(p.clone()));
        let setup = DriveSetup::new(&cfg, model, set(&whole), &profile).unwrap();
        let drive = setup.drive_half_car(
            [scheduled(&setup, &fronts), scheduled(&setup, &rears)],
            &design,
        );
        let quarter = |corner: usize, road: &RoadProfile, s: &Schedule| {
            let q = corner_config(&cfg, corner);
            let setup = DriveSetup::new(&q, model, set(road), &profile).unwrap();
            setup.drive(scheduled(&setup, s), &design.axles[corner])[0]
        };
        let front = quarter(FRONT, &cut, &fronts);
        let rear = quarter(REAR, &whole, &rears);
        for (corner, want) in [(FRONT, &front), (REAR, &rear)] {
            let e = worst(&drive[0].axles[corner], want);
            seen = seen.max(e);
            assert!(
                e <= 1e-12,
                "{model:?} {integrator:?}, corner {corner}: {e:e}"
            );
        }
    }
    eprintln!("half-car drive on a measured profile at DI = 1: worst relative {seen:.1e}");
}

/// The default half car (DI = 0.87, the body coupling the axles) at a constant speed with a flat
/// schedule per axle is the evaluator's run of it (`eval --vehicle half-car` on the CPU in f64):
/// the same grid, roads and kernel; the drive folds every node into the compensated sums, the
/// evaluator every 32, and computes the road's abscissae as x_w + v t, not k v dt / 2. Every
/// metric within 1e-12, on harmonic roads and on a measured profile.
#[test]
fn constant_speed_flat_schedule_is_the_evaluators_half_car() {
    let (v, length) = (25.0, 50.0);
    let harmonic = roads(RoadClass::C, 3, 11);
    let profile = measured(&harmonic.profile(0).unwrap(), 0.0, 120.0, 0.0);
    let road_sets = [
        ("harmonic", harmonic.clone()),
        ("measured", Arc::new(RoadSet::measured(profile))),
    ];
    let mut seen = 0.0f64;
    for (model, integrator) in CASES {
        for (name, roads) in &road_sets {
            let cfg = config(HalfCar::default(), integrator, length);
            let design = uneven(&cfg);
            let flat = design.axles.map(|d| schedule(&[10.0, 40.0], &[d.ks, d.ks]));
            let setup = DriveSetup::new(&cfg, model, roads.clone(), &constant(v, length)).unwrap();
            let drive = setup.drive_half_car(
                [
                    scheduled(&setup, &flat[FRONT]),
                    scheduled(&setup, &flat[REAR]),
                ],
                &design,
            );
            let mut scenario = cfg.scenario(model, roads.clone()).unwrap();
            scenario.speeds = vec![v];
            let prepared = scenario.prepare().unwrap();
            assert_eq!(prepared.grids[0], setup.course.grid);
            let eval = CpuEvaluator::new(Precision::F64)
                .evaluate_half_car(&prepared, &[Item { design, speed: 0 }], MetricSet::All)
                .unwrap();
            assert_eq!(eval.len(), drive.len());
            for (road, (d, e)) in drive.iter().zip(&eval).enumerate() {
                let w = worst_half_car(d, e);
                seen = seen.max(w);
                assert!(
                    w <= 1e-12,
                    "{model:?} {integrator:?} {name}, road {road}: {w:e}\n{d:?}\n{e:?}"
                );
            }
        }
    }
    eprintln!("half-car drive against the evaluator: worst relative {seen:.1e}");
}

/// Flat schedules at (k_f, k_r) drive exactly the fixed car, whatever the speed and the lag.
#[test]
fn flat_schedules_are_the_fixed_drive_bit_for_bit() {
    let cfg = config(HalfCar::default(), Integrator::ExactW, 100.0);
    let profile = SpeedProfile::parse("ramp:12:30:4").unwrap();
    let setup = DriveSetup::new(&cfg, Model::Mr, roads(RoadClass::B, 2, 3), &profile).unwrap();
    let design = uneven(&cfg);
    let ks = design.axles.map(|d| d.ks);
    let flat = ks.map(|k| schedule(&[10.0, 20.0, 40.0], &[k, k, k]));
    let drive = setup.drive_half_car(
        [
            scheduled(&setup, &flat[FRONT]),
            scheduled(&setup, &flat[REAR]),
        ],
        &design,
    );
    assert!(drive.iter().all(|m| !m.car.failed));
    assert_eq!(drive, fixed_axles(&setup, &design, ks).metrics);
}

/// The best fixed (k_f, k_r) is no worse than any point of a finer brute-force grid over the
/// bounds, nor than the points 0.5 % and 2 % from it along each axis and diagonal.
#[test]
fn best_fixed_axles_beat_a_brute_force_grid() {
    let cfg = config(HalfCar::default(), Integrator::ExactW, 100.0);
    let profile = SpeedProfile::parse("ramp:15:30:3").unwrap();
    let setup = DriveSetup::new(&cfg, Model::Mr, roads(RoadClass::A, 2, 9), &profile).unwrap();
    let design = uneven(&cfg);
    let w = Weights::default();
    let mut untold = |_: usize, _: usize| {};
    let tally = &mut Tally::new(PLANNED_AXLES, &mut untold);
    let bounds = cfg.search.ks_bounds;
    let (best, drives) = best_fixed_axles(&setup, &design, bounds, &w, tally).unwrap();
    let j =
        |ks: [f64; 2]| Summary::of(&car_metrics(&fixed_axles(&setup, &design, ks).metrics), &w).j;
    let j_best = Summary::of(&car_metrics(&best.metrics), &w).j;
    assert!(j_best.is_finite());
    let [lo, hi] = bounds;
    let at = |i: usize| lo * (hi / lo).powf(i as f64 / 8.0);
    for i in 0..=8 {
        for k in 0..=8 {
            let ks = [at(i), at(k)];
            assert!(
                j_best <= j(ks) + 1e-9 * j_best,
                "J({ks:?}) below the best {best:?}"
            );
        }
    }
    let mut nearest = f64::INFINITY;
    for f in [0.98, 0.995, 1.005, 1.02] {
        for dir in [[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]] {
            let ks = [0, 1].map(|i| (best.ks[i] * f64::powf(f, dir[i])).clamp(lo, hi));
            let jk = j(ks);
            nearest = nearest.min((jk - j_best) / j_best);
            assert!(
                j_best <= jk + 1e-9 * j_best,
                "J({ks:?}) below the best {:?}",
                best.ks
            );
        }
    }
    eprintln!(
        "best fixed (k_f, k_r) = {:?} N/m after {drives} drives; nearest perturbation {nearest:.1e} above",
        best.ks
    );
}

fn write(dir: &std::path::Path, name: &str, text: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A half car's schedule as `run --vehicle half-car` writes it (intervals empty at a speed).
const SCHEDULE: &str = "model,objective,speed_m_s,kf_n_per_m,kr_n_per_m,cf_ns_per_m,cr_ns_per_m,\
kf_ci_low_n_per_m,kf_ci_high_n_per_m,kr_ci_low_n_per_m,kr_ci_high_n_per_m,\
ride_frequency_front_hz,ride_frequency_rear_hz\n\
linear,mixed,10,30000,24000,1400,1500,25000,35000,20000,28000,1.2,1.1\n\
linear,mixed,40,19000,23000,1400,1500,,,,,1.0,1.1\n";

/// End to end: the table, drive.csv whose summary gain is the gain of its own road rows and
/// whose per-axle and body columns are there, the trace of both axles, and the note that the
/// damping columns are not followed.
#[test]
fn cli_half_car_drive_writes_consistent_files() {
    let dir = tempfile::tempdir().unwrap();
    let sched = write(dir.path(), "schedule.csv", SCHEDULE);
    let out = dir.path().join("out");
    let args = [
        "drive",
        "--vehicle",
        "half-car",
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
    let output = crate::common::cli::run(&args);
    assert!(
        output.status.success(),
        "{}",
        crate::common::cli::describe(&args, &output)
    );
    let stdout = crate::common::cli::text(&output.stdout);
    let stderr = crate::common::cli::text(&output.stderr);
    assert!(
        stdout.contains("gain of the schedule over the best fixed (kf, kr)"),
        "{stdout}"
    );
    assert!(stdout.contains("half car's drive"), "{stdout}");
    assert!(
        stderr.contains("cf_ns_per_m, cr_ns_per_m are not followed")
            && stderr.contains("k_f and k_r only"),
        "{stderr}"
    );
    let text = std::fs::read_to_string(out.join("drive.csv")).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let rows: Vec<csv::StringRecord> = reader.records().map(|r| r.unwrap()).collect();
    let headers = reader.headers().unwrap().clone();
    for column in [
        "kf_n_per_m",
        "kr_n_per_m",
        "J1_front_n",
        "J2_rear_n",
        "travel_rms_front_m",
        "travel_peak_rear_m",
        "lift_off_fraction_front",
        "heave_rms_m_s2",
        "pitch_rms_rad_s2",
        "a_w_seat_m_s2",
    ] {
        assert!(headers.iter().any(|h| h == column), "{column}: {headers:?}");
    }
    let col = |name: &str| headers.iter().position(|h| h == name).unwrap();
    let num = |r: &csv::StringRecord, name: &str| r[col(name)].parse::<f64>().unwrap();
    let roads_of = |design: &str| -> Vec<&csv::StringRecord> {
        rows.iter()
            .filter(|r| &r[col("design")] == design && !r[col("realisation")].is_empty())
            .collect()
    };
    let mean = |design: &str, name: &str| {
        let v: Vec<f64> = roads_of(design).iter().map(|r| num(r, name)).collect();
        assert_eq!(v.len(), 3);
        v.iter().sum::<f64>() / 3.0
    };
    let summary = |design: &str| {
        rows.iter()
            .find(|r| &r[col("design")] == design && r[col("realisation")].is_empty())
            .unwrap()
    };
    let best = summary("best-fixed");
    let gain =
        (mean("best-fixed", "J_n") - mean("scheduled", "J_n")) / mean("best-fixed", "J_n") * 100.0;
    assert!((num(best, "gain_pct") - gain).abs() <= 1e-9 * gain.abs().max(1e-6));
    // The car's J1 is the RMS over the axles' terms, and the summary's are the roads' means.
    for r in roads_of("classic") {
        let j1 = ((num(r, "J1_front_n").powi(2) + num(r, "J1_rear_n").powi(2)) / 2.0).sqrt();
        assert!(rel(num(r, "J1_n"), j1) < 1e-12);
        assert_eq!(num(r, "kf_n_per_m"), 16_000.0);
    }
    for name in ["heave_rms_m_s2", "a_w_seat_m_s2", "travel_rms_rear_m"] {
        assert!(
            rel(num(summary("scheduled"), name), mean("scheduled", name)) < 1e-12,
            "{name}"
        );
    }
    let trace = std::fs::read_to_string(out.join("drive_trace.csv")).unwrap();
    assert!(trace.starts_with(
        "t_s,v_m_s,kf_scheduled_n_per_m,kf_actual_n_per_m,kr_scheduled_n_per_m,kr_actual_n_per_m\n"
    ));
    // k(0) = k_sched(v(0)) at each axle: 5/30 of the way from the 10 m/s row to the 40 m/s one.
    let first: Vec<f64> = (trace.lines().nth(1).unwrap().split(','))
        .map(|v| v.parse().unwrap())
        .collect();
    let kf0 = 30_000.0 + 5.0 / 30.0 * (19_000.0 - 30_000.0);
    let kr0 = 24_000.0 + 5.0 / 30.0 * (23_000.0 - 24_000.0);
    for (k, want) in [
        (first[2], kf0),
        (first[3], kf0),
        (first[4], kr0),
        (first[5], kr0),
    ] {
        assert!((k - want).abs() < 1e-9, "{first:?}");
    }
}

fn drive_error(extra: &[&str], schedule: &std::path::Path, needles: &[&str]) {
    let mut args = vec![
        "drive",
        "--schedule",
        s(schedule),
        "--speed-profile",
        "ramp:10:40:6",
    ];
    args.extend_from_slice(extra);
    usage_error(&args, needles);
}

/// A quarter car's schedule to the half car and a half car's to the quarter car are refused,
/// naming the columns and the flag; so are a half car's schedule without one axle's column,
/// the rows of a control law, a bad stiffness and a measured profile without the wheelbase.
#[test]
fn half_car_drive_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let half = write(dir.path(), "half.csv", SCHEDULE);
    let quarter = write(
        dir.path(),
        "quarter.csv",
        "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,30000\n",
    );
    let hc = ["--vehicle", "half-car"];
    drive_error(
        &hc,
        &quarter,
        &[
            "quarter.csv",
            "ks_n_per_m",
            "kf_n_per_m and kr_n_per_m",
            "without --vehicle half-car",
        ],
    );
    drive_error(
        &[],
        &half,
        &[
            "half.csv",
            "kf_n_per_m, kr_n_per_m",
            "ks_n_per_m",
            "--vehicle half-car",
        ],
    );
    let one_axle = write(
        dir.path(),
        "front_only.csv",
        "model,objective,speed_m_s,kf_n_per_m\nlinear,mixed,10,30000\n",
    );
    drive_error(&hc, &one_axle, &["front_only.csv", "no column kr_n_per_m"]);
    let controlled = write(
        dir.path(),
        "controlled.csv",
        "model,objective,control,speed_m_s,kf_n_per_m,kr_n_per_m\nmr,mixed,skyhook,10,30000,20000\n",
    );
    drive_error(
        &["--vehicle", "half-car", "--model", "mr"],
        &controlled,
        &["control law skyhook", "fixed damper"],
    );
    let bad = write(
        dir.path(),
        "bad.csv",
        "model,objective,speed_m_s,kf_n_per_m,kr_n_per_m\nlinear,mixed,10,30000,-1\n",
    );
    drive_error(&hc, &bad, &["bad.csv:2", "k_r -1 N/m", "> 0"]);
    // 60 m of measured road: the 10 → 40 m/s ramp in 6 s drives 150 m.
    let road: String = std::iter::once("x_m,z_m\n".to_string())
        .chain((0..=1920).map(|i| format!("{},{}\n", i as f64 / 32.0, 0.0)))
        .collect();
    let road = write(dir.path(), "road.csv", &road);
    drive_error(
        &["--vehicle", "half-car", "--road-profile", s(&road)],
        &half,
        &["road length", "front a wheelbase on"],
    );
    // The quarter car's stiffness flag is not the half car's either: nothing else changes.
    let out = ok(&[
        "drive",
        "--vehicle",
        "half-car",
        "--schedule",
        s(&half),
        "--speed-profile",
        "ramp:15:20:1",
        "--roads",
        "1",
        "-q",
    ]);
    assert!(out.contains("best fixed"), "{out}");
}

/// A half car's schedule gives one schedule per axle over the same speeds (sorted), each
/// interpolated on its own; a gene column with a value in the rows read is named as not
/// followed, one without (or an interval, a ride frequency) is not.
#[test]
fn half_car_schedule_reads_each_axle() {
    let dir = tempfile::tempdir().unwrap();
    let path = write(
        dir.path(),
        "schedule.csv",
        "model,objective,control,speed_m_s,kf_n_per_m,kr_n_per_m,damper_scale_front,\
damper_scale_rear,kf_ci_low_n_per_m,kf_ci_high_n_per_m,kr_ci_low_n_per_m,kr_ci_high_n_per_m,\
ride_frequency_front_hz,ride_frequency_rear_hz\n\
linear,mixed,,40,19000,23000,,,,,,,1.0,1.1\n\
linear,mixed,,10,30000,24000,,,25000,35000,20000,28000,1.2,1.1\n\
mr,mixed,,10,32000,26000,1.1,0.9,,,,,1.2,1.2\n\
mr,mixed,,30,22000,28000,1.0,1.2,,,,,1.1,1.3\n",
    );
    let [front, rear] = Schedule::read_axles(&path, None).unwrap();
    assert_eq!(
        (front.model, front.objective),
        (Model::Linear, Objective::Mixed)
    );
    assert_eq!(front.speeds, vec![10.0, 40.0]);
    assert_eq!(rear.speeds, front.speeds);
    assert_eq!(
        (front.ks.clone(), rear.ks.clone()),
        (vec![30_000.0, 19_000.0], vec![24_000.0, 23_000.0])
    );
    assert!(
        front.unused_columns.is_empty(),
        "{:?}",
        front.unused_columns
    );
    assert_eq!(front.ks_at(20.0), 30_000.0 + (19_000.0 - 30_000.0) / 3.0);
    assert_eq!(rear.ks_at(50.0), 23_000.0);
    let [front, rear] = Schedule::read_axles(&path, Some(Model::Mr)).unwrap();
    assert_eq!(
        (front.ks.clone(), rear.ks.clone()),
        (vec![32_000.0, 22_000.0], vec![26_000.0, 28_000.0])
    );
    assert_eq!(
        front.unused_columns,
        vec!["damper_scale_front", "damper_scale_rear"]
    );
    // The quarter car's reader refuses it, naming the columns and the flag.
    let e = Schedule::read(&path, None).unwrap_err().to_string();
    assert!(
        e.contains("kf_n_per_m, kr_n_per_m") && e.contains("--vehicle half-car"),
        "{e}"
    );
}
