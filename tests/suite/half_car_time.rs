//! The half car in the time domain (MODEL.md §9) against independent computations: at dynamic
//! index 1 each corner is a quarter car of its corner mass on its own road (the front's at x,
//! the rear's at x − L; `Prepared::corner_as_quarter_car`), and over whole road periods in steady state the linear half car's mean
//! squares are the frequency domain's sum over the harmonics.

use crate::common::roads;
use std::sync::Arc;
use suspgpu::batch::{Item, MetricSet, Scenario};
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::eval::Evaluator;
use suspgpu::model::frequency::FreqSum;
use suspgpu::model::half_car::frequency::frequency_domain_summary;
use suspgpu::model::half_car::{HalfCar, HalfCarDesign, FRONT, REAR};
use suspgpu::model::road::Harmonics;
use suspgpu::model::{
    BoucWen, ControlLaw, Design, HalfCarMetrics, Metrics, Model, RoadClass, RoadSet, Spencer,
    Vehicle, Weights,
};
use suspgpu::sim::{Integrator, Precision};

/// Front and rear designs that differ in every gene a model reads.
fn uneven() -> HalfCarDesign {
    let front = Design {
        ks: 14_000.0,
        damping: 1_300.0,
        damper_scale: 0.8,
        voltage: 0.6,
        control_gain: 40.0,
        blend: 0.6,
    };
    HalfCarDesign {
        axles: [
            front,
            Design {
                ks: 21_000.0,
                damping: 1_700.0,
                damper_scale: 1.3,
                voltage: 1.1,
                control_gain: 70.0,
                blend: 0.3,
            },
        ],
    }
}

/// The default car with I_p = m_b a b: dynamic index 1.
fn decoupled() -> HalfCar {
    let car = HalfCar::default();
    HalfCar {
        pitch_inertia: car.body_mass * car.a() * car.b(),
        ..car
    }
}

fn half_car_scenario(
    car: HalfCar,
    model: Model,
    damper: BoucWen,
    roads: Arc<RoadSet>,
    speeds: &[f64],
    integrator: Integrator,
    dt: f64,
) -> Scenario {
    Scenario {
        model,
        vehicle: Vehicle::HalfCar(car),
        damper,
        speeds: speeds.to_vec(),
        roads,
        length: 60.0,
        warmup: 0.0,
        integrator,
        dt_max: dt,
        road_scale: Vec::new(),
    }
}

/// Every design at every speed.
fn items(designs: &[HalfCarDesign], speeds: usize) -> Vec<Item<HalfCarDesign>> {
    (0..speeds)
        .flat_map(|speed| designs.iter().map(move |&design| Item { design, speed }))
        .collect()
}

/// |a/b − 1|, 0 where both are 0.
fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a / b - 1.0).abs()
    }
}

/// The largest relative difference over every metric of two corners' results.
fn worst(a: &Metrics, b: &Metrics) -> f64 {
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
    .fold(0.0, f64::max)
}

/// At DI = 1 every corner's terms are those of the quarter car of its corner mass m_f or m_r
/// on its road (the rear's read at x − L), for the linear model, the paper's MR damper under
/// both integrators and Spencer's damper under a switching law: within 1e-12, CPU f64.
#[test]
fn half_car_with_unit_dynamic_index_is_two_quarter_cars_in_the_time_domain() {
    let roads = roads(RoadClass::C, 2, 31);
    let spencer = Spencer::default();
    let cases = [
        (
            "linear",
            Model::Linear,
            BoucWen::default(),
            Integrator::Rk4,
            1e-3,
        ),
        (
            "MR exact-w",
            Model::Mr,
            BoucWen::default(),
            Integrator::ExactW,
            1e-3,
        ),
        (
            "MR rk4",
            Model::Mr,
            BoucWen::default(),
            Integrator::Rk4,
            2.5e-5,
        ),
        (
            "skyhook",
            Model::Mr,
            spencer.damper(ControlLaw::Skyhook),
            Integrator::ExactW,
            2.5e-4,
        ),
    ];
    let mut worst_seen = 0.0f64;
    for (name, model, damper, integrator, dt) in cases {
        let sc = half_car_scenario(
            decoupled(),
            model,
            damper,
            roads.clone(),
            &[12.0, 30.0],
            integrator,
            dt,
        );
        let prepared = sc.prepare().unwrap();
        let items = items(&[uneven()], 2);
        let got = CpuEvaluator::new(Precision::F64)
            .evaluate_half_car(&prepared, &items, MetricSet::All)
            .unwrap();
        let corners = [FRONT, REAR].map(|c| prepared.corner_as_quarter_car(c).unwrap());
        for (i, item) in items.iter().enumerate() {
            for road in 0..2 {
                let m: &HalfCarMetrics = &got[i * 2 + road];
                assert!(!m.car.failed && m.car.j1 > 0.0, "{name}: failed");
                for corner in [FRONT, REAR] {
                    let quarter = Item {
                        design: item.design.axles[corner],
                        speed: item.speed,
                    };
                    let want = CpuEvaluator::new(Precision::F64)
                        .evaluate(&corners[corner], &[quarter])
                        .unwrap()[road];
                    let e = worst(&m.axles[corner], &want);
                    worst_seen = worst_seen.max(e);
                    assert!(
                        e < 1e-12,
                        "{name}, corner {corner}, speed {}, road {road}: {e:e}\n{:?}\n{want:?}",
                        item.speed,
                        m.axles[corner]
                    );
                }
            }
        }
    }
    eprintln!("DI = 1, time domain: worst relative difference {worst_seen:.1e}");
}

/// The rear reads the front's road a wheelbase behind: on a harmonic road its samples are the
/// road at x − L (read one period on, the same sum), here against the profile read point by
/// point.
#[test]
fn the_rear_axle_reads_the_road_a_wheelbase_behind() {
    let roads = roads(RoadClass::B, 1, 5);
    let car = HalfCar::default();
    let sc = half_car_scenario(
        car.clone(),
        Model::Linear,
        BoucWen::default(),
        roads.clone(),
        &[20.0],
        Integrator::Rk4,
        1e-3,
    );
    let prepared = sc.prepare().unwrap();
    let profile = roads.profile(0).unwrap();
    let period = 1.0 / Harmonics::default().d_omega;
    let dx = 20.0 * prepared.grids[0].dt / 2.0;
    let (front, rear) = (
        &prepared.corner_samples(FRONT)[0][0],
        &prepared.corner_samples(REAR)[0][0],
    );
    for k in (0..front.len()).step_by(97) {
        let x = k as f64 * dx;
        assert!((front[k] - profile.at(x)).abs() < 1e-12);
        let behind = profile.at(x - car.wheelbase() + period);
        assert!((rear[k] - behind).abs() < 1e-12, "{} vs {behind}", rear[k]);
    }
}

/// Over one whole road period in steady state (after three periods from rest) the linear half
/// car's mean squares are the frequency domain's sum over the same harmonics (Parseval; the
/// trapezoid rule is spectrally accurate over a period), delay included: J1, J2, heave and
/// pitch, and each axle's terms, at two speeds, on the default car (DI 0.87: the corners are
/// coupled). What is left is RK4's error at 5e-4 s and the road's interpolation.
#[test]
fn a_long_road_in_the_time_domain_matches_the_frequency_domain() {
    let roads = roads(RoadClass::B, 1, 9);
    let period = 1.0 / Harmonics::default().d_omega;
    let car = HalfCar::default();
    let design = uneven();
    let psd =
        suspgpu::model::RoadPsd::new(suspgpu::model::road::PsdConvention::Paper, RoadClass::B);
    let speeds = [15.0, 30.0];
    let mut sc = half_car_scenario(
        car.clone(),
        Model::Linear,
        BoucWen::default(),
        roads,
        &speeds,
        Integrator::Rk4,
        5e-4,
    );
    sc.length = period;
    sc.warmup = 3.0 * period;
    let got = CpuEvaluator::new(Precision::F64)
        .evaluate_half_car(&sc.prepare().unwrap(), &items(&[design], 2), MetricSet::All)
        .unwrap();
    let mut worst_seen = 0.0f64;
    for (slot, &v) in speeds.iter().enumerate() {
        let f = frequency_domain_summary(
            &car,
            &design,
            &psd,
            &Harmonics::default(),
            v,
            FreqSum::Discrete,
            &Weights::default(),
        )
        .unwrap();
        let m = &got[slot];
        let mut pairs = vec![
            ("J1", m.car.j1, f.summary.j1),
            ("J2", m.car.j2, f.summary.j2),
            ("heave", m.heave_rms, f.heave_rms),
            ("pitch", m.pitch_rms, f.pitch_rms),
        ];
        for (i, a) in f.axles.iter().enumerate() {
            pairs.push(("axle J1", m.axles[i].j1, a.body_force_rms));
            pairs.push(("axle J2", m.axles[i].j2, a.tyre_load_rms));
            pairs.push(("axle travel", m.axles[i].travel_rms, a.travel_rms));
        }
        for (name, time, freq) in pairs {
            let e = rel(time, freq);
            worst_seen = worst_seen.max(e);
            assert!(
                e < 1e-5,
                "{v} m/s {name}: time {time} vs frequency {freq} ({e:e})"
            );
        }
    }
    eprintln!("long road vs frequency domain: worst relative difference {worst_seen:.1e}");
}

/// The step study of the MR half car (MODEL.md §12's, reduced): at the default steps, exact-w
/// at 1e-3 s for the paper's damper and 2.5e-4 s for Spencer's under the passive law, J1 and J2
/// within 1e-4 of a converged f64 solution (classic RK4 at 5e-6 s), on classes A and C, at 10
/// and 40 m/s, soft and stiff axles, in f32 and f64.
#[test]
fn the_mr_half_car_at_the_default_steps_is_within_1e4_of_a_converged_solution() {
    let soft_stiff = |front: f64, rear: f64| HalfCarDesign {
        axles: [
            Design::default().with_ks(front),
            Design::default().with_ks(rear),
        ],
    };
    let designs = [soft_stiff(4_000.0, 60_000.0), soft_stiff(60_000.0, 8_000.0)];
    let dampers = [
        (BoucWen::default(), None),
        (
            Spencer::default().damper(ControlLaw::Passive),
            Some(ControlLaw::Passive),
        ),
    ];
    let mut worst_seen = 0.0f64;
    for (damper, law) in dampers {
        for class in [RoadClass::A, RoadClass::C] {
            let run = |integrator: Integrator, dt: f64, precision| {
                let mut sc = half_car_scenario(
                    HalfCar::default(),
                    Model::Mr,
                    damper.clone(),
                    roads(class, 2, 21),
                    &[10.0, 40.0],
                    integrator,
                    dt,
                );
                sc.length = 100.0;
                CpuEvaluator::new(precision)
                    .evaluate_half_car(&sc.prepare().unwrap(), &items(&designs, 2), MetricSet::All)
                    .unwrap()
            };
            let reference = run(Integrator::Rk4, 5e-6, Precision::F64);
            let default = Integrator::ExactW.default_dt(law);
            for precision in [Precision::F32, Precision::F64] {
                let got = run(Integrator::ExactW, default, precision);
                for (g, r) in got.iter().zip(&reference) {
                    assert!(!g.car.failed && !r.car.failed);
                    let e = rel(g.car.j1, r.car.j1).max(rel(g.car.j2, r.car.j2));
                    worst_seen = worst_seen.max(e);
                    assert!(
                        e < 1e-4,
                        "{law:?} class {class:?} {precision:?}: {e:e}\n{:?}\n{:?}",
                        g.car,
                        r.car
                    );
                }
            }
        }
    }
    eprintln!("MR half car, default steps: worst relative error in J1, J2 {worst_seen:.1e}");
}
