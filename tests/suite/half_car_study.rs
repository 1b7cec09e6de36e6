//! The half car's study (`run --vehicle half-car`): its optima against the quarter car's where
//! the half car is two quarter cars, its reported metrics against a direct evaluation of the
//! same design on the same roads, its schedule and figures against results.json and the
//! closed forms. Each tolerance is stated next to its reason.

use crate::common::cli::{ok, Scratch};
use std::sync::Arc;
use suspgpu::batch::{Item, MetricSet, TABLE_MEMORY};
use suspgpu::config::{Config, Models, Speeds};
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::model::half_car::frequency::HalfCarSummary;
use suspgpu::model::half_car::{FRONT, REAR};
use suspgpu::model::space::VehicleDesign;
use suspgpu::model::{HalfCar, Model, VehicleKind};
use suspgpu::sim::Precision;
use suspgpu::study::results::ModelRun;

fn rel(got: f64, want: f64) -> f64 {
    ((got - want) / want).abs()
}

/// The one run of `cfg`'s study.
fn run(cfg: &Config) -> ModelRun {
    let mut runs = crate::common::study(cfg).runs;
    assert_eq!(runs.len(), 1);
    runs.remove(0)
}

/// The default half car with a = b = 1.3 m and I_p = m_b a b (dynamic index 1): two quarter
/// cars of m_b/2 = 375 kg, the default quarter car's mass, on the same (delayed) road.
fn twin_quarter_cars() -> HalfCar {
    let mut car = HalfCar::default();
    car.axles[FRONT].position = 1.3;
    car.axles[REAR].position = -1.3;
    car.pitch_inertia = car.body_mass * 1.3 * 1.3;
    car
}

/// Where the half car is two equal quarter cars (DI = 1, a = b, equal axles), its J(k_f, k_r) is
/// w1 √(½(J1(k_f)² + J1(k_r)²)) + w2 √(½(J2(k_f)² + J2(k_r)²)) ≥ ½(J(k_f) + J(k_r)) ≥ J(k_s*)
/// of the quarter car, with equality at k_f = k_r = k_s*: the half-car study must find the
/// quarter car's optimum at both axles, in the frequency domain, where nothing is random.
#[test]
fn two_equal_quarter_cars_have_the_quarter_cars_optimum_at_both_axles() {
    let mut cfg = Config {
        speeds: Speeds::parse("10,25,40").unwrap(),
        ..Config::default()
    };
    cfg.study.models = Models::Linear;
    let quarter = run(&cfg);
    cfg.vehicle_kind = VehicleKind::HalfCar;
    cfg.half_car = twin_quarter_cars();
    let half = run(&cfg);
    assert_eq!(half.genes.len(), 2, "{:?}", half.genes);
    for (h, q) in half.speeds.iter().zip(&quarter.speeds) {
        let ks = q.optimum.corners()[0].ks;
        let [kf, kr] = [FRONT, REAR].map(|i| h.optimum.corners()[i].ks);
        // The classic design is no search: the same numbers to rounding.
        assert!(
            rel(h.classic.j, q.classic.j) < 1e-12,
            "{} {}",
            h.classic.j,
            q.classic.j
        );
        // The optimisers stop at their resolution (1e-4 of the gene's width): J* agrees to
        // second order in it (measured 2e-11).
        assert!(
            rel(h.opt.j, q.opt.j) < 1e-9,
            "{} m/s: J* {} against {}",
            h.speed,
            h.opt.j,
            q.opt.j
        );
        // J is flat near its optimum, so k* is resolved to far less than J*: within 2 %.
        for k in [kf, kr] {
            assert!(
                rel(k, ks) < 0.02,
                "{} m/s: {kf}, {kr} against {ks}",
                h.speed
            );
        }
        let body = h.opt.body.as_ref().expect("the half car's body terms");
        assert!(body.pitch_rms > 0.0 && body.heave_rms > 0.0);
    }
}

/// A small MR study (4 roads of 30 m, 2 speeds).
fn mr_study() -> Config {
    let mut cfg = Config {
        speeds: Speeds::parse("15,30").unwrap(),
        vehicle_kind: VehicleKind::HalfCar,
        ..Config::default()
    };
    cfg.study.models = Models::Mr;
    cfg.road.realisations = 4;
    cfg.road.length = 30.0;
    cfg.search.ga.population = 8;
    cfg.search.ga.generations = 4;
    cfg.search.bootstrap = 30;
    cfg.search.scan_points = 9;
    cfg
}

/// The MR half car's study reports for its optimum and its classic design what a direct
/// evaluation of those designs on the same roads gives (the same f32 kernel: to rounding), with
/// both axles' intervals from the grid bootstrap and the ride frequencies of the closed form.
#[test]
fn the_mr_half_car_study_reports_its_designs_as_evaluated() {
    let cfg = mr_study();
    let r = run(&cfg);
    let roads = Arc::new(cfg.road.build().unwrap());
    let prepared = cfg
        .scenario(Model::Mr, roads)
        .unwrap()
        .chunked(TABLE_MEMORY)
        .unwrap();
    let mut cpu = CpuEvaluator::new(Precision::F32);
    let car = &cfg.half_car;
    let [mf, mr] = car.corner_masses();
    for (speed, s) in r.speeds.iter().enumerate() {
        for (design, summary) in [
            (s.optimum, &s.opt),
            (cfg.vehicle_design(s.ks_classic), &s.classic),
        ] {
            let VehicleDesign::HalfCar(design) = design else {
                panic!("a half car's design: {design:?}");
            };
            let metrics = prepared
                .evaluate_half_car(&mut cpu, &[Item { design, speed }], MetricSet::All)
                .unwrap();
            let want: suspgpu::model::objective::Summary =
                HalfCarSummary::of(&metrics, &cfg.weights).into();
            assert_eq!(summary, &want, "{} m/s", s.speed);
        }
        let ci = s.axle_ks_ci.expect("4 roads give intervals");
        assert!(ci.iter().all(|c| c[0] <= c[1] && c[0] > 0.0), "{ci:?}");
        assert!(s.ks_ci.is_none());
        let ride =
            |k: f64, kt: f64, m: f64| (k * kt / (k + kt) / m).sqrt() / (2.0 * std::f64::consts::PI);
        let [kf, kr] = [FRONT, REAR].map(|i| s.optimum.corners()[i].ks);
        let want = [
            ride(kf, car.axles[FRONT].tyre_stiffness, mf),
            ride(kr, car.axles[REAR].tyre_stiffness, mr),
        ];
        let got = s.ride_frequencies_hz.unwrap();
        for (g, w) in got.iter().zip(want) {
            assert!(rel(*g, w) < 1e-12, "{got:?} against {want:?}");
        }
    }
}

/// `run --vehicle half-car` writes the schedule per axle (kf, kr, their intervals, the ride
/// frequencies) as results.json holds it, results.csv with the body's terms, and the figures.
#[test]
fn the_half_car_study_writes_its_schedule_per_axle() {
    let dir = Scratch::new("half-car-study");
    let out = dir.path("out");
    ok(&[
        "run",
        "--vehicle",
        "half-car",
        "--model",
        "mr",
        "--speeds",
        "15,30",
        "--roads",
        "3",
        "--length",
        "30",
        "--population",
        "8",
        "--generations",
        "3",
        "--bootstrap",
        "20",
        "--backend",
        "cpu",
        "-q",
        "-o",
        crate::common::cli::s(&out),
    ]);
    let read = suspgpu::cli::plot::read_results(&out.join("results.json")).unwrap();
    let run = &read.runs[0];
    let schedule = std::fs::read_to_string(out.join("schedule.csv")).unwrap();
    let mut lines = schedule.lines();
    assert_eq!(
        lines.next().unwrap(),
        "model,objective,speed_m_s,kf_n_per_m,kr_n_per_m,kf_ci_low_n_per_m,kf_ci_high_n_per_m,kr_ci_low_n_per_m,kr_ci_high_n_per_m,ride_frequency_front_hz,ride_frequency_rear_hz"
    );
    for (line, s) in lines.zip(&run.speeds) {
        let cells: Vec<f64> = line
            .split(',')
            .skip(2)
            .map(|c| c.parse().unwrap())
            .collect();
        let ci = s.axle_ks_ci.unwrap();
        let f = s.ride_frequencies_hz.unwrap();
        let d = s.optimum.corners();
        let want = [
            s.speed, d[0].ks, d[1].ks, ci[0][0], ci[0][1], ci[1][0], ci[1][1], f[0], f[1],
        ];
        assert_eq!(cells, want, "{line}");
    }
    let results = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let header = results.lines().next().unwrap();
    for column in [
        "kf_n_per_m",
        "kr_n_per_m",
        "heave_rms_m_s2",
        "pitch_rms_rad_s2",
        "kf_ci_low_n_per_m",
    ] {
        assert!(
            header.split(',').any(|c| c == column),
            "{column} in {header}"
        );
    }
    assert!(
        !header
            .split(',')
            .any(|c| c == "ks_n_per_m" || c == "ks_ci_low_n_per_m"),
        "{header}"
    );
    for file in [
        "ks_opt.svg",
        "ride_frequency_ratio.svg",
        "wheelbase_filter.svg",
    ] {
        assert!(out.join(file).exists(), "{file}");
    }
    // The figures' data: f_r*/f_f* per speed beside Olley's band, and the wheelbase filter's
    // closed form at the lowest, middle and highest speed.
    let olley = suspgpu::output::figures::olley_figure(&read).unwrap();
    let panel = &olley.panels[0];
    let ratios: Vec<(f64, f64)> = (run.speeds.iter())
        .map(|s| {
            (
                s.speed,
                s.ride_frequencies_hz.unwrap()[1] / s.ride_frequencies_hz.unwrap()[0],
            )
        })
        .collect();
    assert_eq!(panel.series[0].points, ratios);
    assert_eq!(
        panel.bands[0].points[0].1..panel.bands[0].points[0].2,
        1.1..1.3
    );
    let car = &read.config.half_car;
    let filter = suspgpu::output::figures::wheelbase_filter_figure(car, &[30.0, 15.0]).unwrap();
    let l = car.wheelbase();
    for (panel, gain) in filter.panels.iter().zip([f64::cos, f64::sin]) {
        assert_eq!(panel.series.len(), 2, "15 and 30 m/s");
        for (series, v) in panel.series.iter().zip([15.0, 30.0]) {
            for &(f, g) in &series.points {
                let want = gain(std::f64::consts::PI * f * l / v).abs();
                assert!(
                    (g - want).abs() < 1e-15,
                    "{f} Hz at {v} m/s: {g} against {want}"
                );
            }
        }
    }
}
