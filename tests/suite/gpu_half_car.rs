//! The half car on the GPU (`shaders/vehicle.wgsl` written out for two corners on one rigid
//! body) against the CPU reference in f32: the linear model, the paper's fixed MR damper and
//! Spencer's damper under every control law, on both integrators, every reported term held to
//! tests/suite/gpu.rs's tolerances; and `suspgpu bench --workload w1-half-car` on the GPU.
//!
//! Tests that need an adapter and find none print "SKIPPED: no GPU adapter" and pass, unless
//! `SUSPGPU_REQUIRE_GPU=1`, where they fail (as in tests/suite/gpu.rs, whose device they share).

use crate::common::{max_or_nan, roads};
use crate::gpu::{gpu, Serial};
use std::process::Command;
use std::sync::Arc;
use suspgpu::batch::{Item, MetricSet, Prepared, Scenario};
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::eval::gpu::{Fault, GpuConfig, GpuEvaluator, StepsPerDispatch};
use suspgpu::eval::select::Fallback;
use suspgpu::eval::{Backend, Evaluator};
use suspgpu::model::half_car::{HalfCar, HalfCarDesign, FRONT, REAR};
use suspgpu::model::{
    BoucWen, ControlLaw, Design, HalfCarMetrics, Model, RoadClass, RoadSet, Spencer, Vehicle,
    Weights,
};
use suspgpu::sim::{Integrator, Precision};

/// The default half car (DI 0.87: the corners are coupled) with its seat ahead of G, so that
/// the seat is neither the heave nor a corner.
fn car() -> HalfCar {
    HalfCar {
        seat_offset: 0.4,
        ..HalfCar::default()
    }
}

fn half_car_scenario(
    model: Model,
    damper: BoucWen,
    roads: Arc<RoadSet>,
    integrator: Integrator,
    dt: f64,
    length: f64,
) -> Scenario {
    Scenario {
        model,
        vehicle: Vehicle::HalfCar(car()),
        damper,
        speeds: vec![10.0, 30.0],
        roads,
        length,
        warmup: 2.0,
        integrator,
        dt_max: dt,
        road_scale: Vec::new(),
    }
}

/// `n` designs whose front and rear differ in every gene a model reads: the front's k_s rising
/// over 4 000..60 000 N/m, the rear's falling, at both speeds.
fn items(n: usize) -> Vec<Item<HalfCarDesign>> {
    let at = |i: usize| i as f64 / (n - 1) as f64;
    let design = |i: usize| {
        let front = Design {
            ks: 4_000.0 + 56_000.0 * at(i),
            damping: 1_300.0,
            damper_scale: 0.8,
            voltage: 0.9,
            control_gain: 30.0,
            blend: 0.6,
        };
        let rear = Design {
            ks: 60_000.0 - 50_000.0 * at(i),
            damping: 1_700.0,
            damper_scale: 1.2,
            voltage: 1.4,
            control_gain: 50.0,
            blend: 0.3,
        };
        HalfCarDesign {
            axles: [front, rear],
        }
    };
    (0..2)
        .flat_map(|speed| {
            (0..n).map(move |i| Item {
                design: design(i),
                speed,
            })
        })
        .collect()
}

/// Largest relative difference of a term over paired results (0 where equal, NaN if any is).
fn max_rel(a: &[HalfCarMetrics], b: &[HalfCarMetrics], f: impl Fn(&HalfCarMetrics) -> f64) -> f64 {
    max_or_nan(a.iter().zip(b).map(|(x, y)| {
        let (x, y) = (f(x), f(y));
        if x == y {
            0.0
        } else {
            ((x - y) / y).abs()
        }
    }))
}

/// A named term of a half car's results.
type Term = (String, Box<dyn Fn(&HalfCarMetrics) -> f64>);

/// The terms held to 1e-5 relative, as tests/suite/gpu.rs holds the quarter car's J1, J2 and
/// a_w: the car's J, J1, J2, J1 under Wk, the seat's a_w, heave and pitch, and each axle's J1,
/// J2, J1 under Wk and a_w.
fn tight_terms() -> Vec<Term> {
    let weights = Weights::default();
    let mut terms: Vec<Term> = vec![
        ("J".into(), Box::new(move |m| weights.of(&m.car))),
        ("J1".into(), Box::new(|m| m.car.j1)),
        ("J2".into(), Box::new(|m| m.car.j2)),
        ("J1 Wk".into(), Box::new(|m| m.car.j1_wk)),
        ("seat a_w".into(), Box::new(|m| m.car.a_w)),
        ("heave".into(), Box::new(|m| m.heave_rms)),
        ("pitch".into(), Box::new(|m| m.pitch_rms)),
    ];
    for (axle, name) in [(FRONT, "front"), (REAR, "rear")] {
        terms.push((format!("{name} J1"), Box::new(move |m| m.axles[axle].j1)));
        terms.push((format!("{name} J2"), Box::new(move |m| m.axles[axle].j2)));
        terms.push((
            format!("{name} J1 Wk"),
            Box::new(move |m| m.axles[axle].j1_wk),
        ));
        terms.push((format!("{name} a_w"), Box::new(move |m| m.axles[axle].a_w)));
    }
    terms
}

/// Per trajectory, the GPU (f32) against the CPU in f32 on `its` of `p`: no trajectory fails
/// on either path, every term of [`tight_terms`] within 1e-5 relative, each axle's travel
/// within 1e-4 (x = z_b - z_u cancels in f32), its lift-off fraction within 1e-3 (a node on
/// the threshold may flip). Returns the largest relative difference of the tight terms.
fn against_cpu(what: &str, g: &mut GpuEvaluator, p: &Prepared, its: &[Item<HalfCarDesign>]) -> f64 {
    let got = g.evaluate_half_car(p, its, MetricSet::All).unwrap();
    let cpu = CpuEvaluator::new(Precision::F32)
        .evaluate_half_car(p, its, MetricSet::All)
        .unwrap();
    assert_eq!(got.len(), its.len() * p.realisations(), "{what}");
    assert_eq!(g.last_run().trajectories, got.len(), "{what}");
    for (i, (a, b)) in got.iter().zip(&cpu).enumerate() {
        assert!(
            !a.car.failed && !b.car.failed,
            "{what}: trajectory {i} failed"
        );
        assert!(
            a.car.a_w > 0.0 && a.pitch_rms > 0.0,
            "{what}: trajectory {i}"
        );
        assert_eq!(a.car.steps, b.car.steps, "{what}: steps of trajectory {i}");
    }
    let mut worst = 0.0f64;
    let mut line = String::new();
    for (name, f) in tight_terms() {
        let e = max_rel(&got, &cpu, f);
        assert!(e <= 1e-5, "{what}: {name} GPU vs CPU f32 {e:e}");
        worst = max_or_nan([worst, e]);
        line += &format!(" {name} {e:.1e}");
    }
    for axle in [FRONT, REAR] {
        let travel = max_rel(&got, &cpu, |m| m.axles[axle].travel_rms);
        let peak = max_rel(&got, &cpu, |m| m.axles[axle].travel_peak);
        let lift = max_or_nan(got.iter().zip(&cpu).map(|(a, b)| {
            (a.axles[axle].lift_off_fraction - b.axles[axle].lift_off_fraction).abs()
        }));
        assert!(
            travel <= 1e-4 && peak <= 1e-4 && lift <= 1e-3,
            "{what}, axle {axle}: travel {travel:e} peak {peak:e} lift-off {lift:e}"
        );
    }
    eprintln!("{what}: half car gpu vs cpu f32, worst {worst:.2e}:{line}");
    worst
}

/// The linear model and the paper's fixed MR damper on both integrators (the linear model has
/// only RK4), on class C: 8 designs x 2 speeds x 2 roads, 20 m after a 2 m warm-up.
#[test]
fn half_car_gpu_matches_cpu_linear_and_fixed_mr() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let cases = [
        (Model::Linear, Integrator::Rk4, 1e-4),
        (Model::Mr, Integrator::Rk4, 5e-5),
        (
            Model::Mr,
            Integrator::ExactW,
            Integrator::ExactW.default_dt(None),
        ),
    ];
    let mut worst = 0.0f64;
    for (model, integrator, dt) in cases {
        let sc = half_car_scenario(
            model,
            BoucWen::default(),
            roads(RoadClass::C, 2, 41),
            integrator,
            dt,
            20.0,
        );
        let what = format!("{model:?} {} dt {dt:e}", integrator.name());
        worst = max_or_nan([
            worst,
            against_cpu(&what, &mut g, &sc.prepare().unwrap(), &items(8)),
        ]);
    }
    eprintln!("half car, linear and fixed MR: worst {worst:.2e}");
}

/// Spencer's damper under every control law (the shader's `LAW` pipelines for two corners),
/// each axle's controller on its own corner, on both integrators at their default steps for
/// the law (as tests/suite/gpu.rs's `gpu_matches_cpu_every_control_law`): 6 designs x 2 speeds
/// x 2 roads of class C, RK4 over 8 m, exact-w over 30 m.
#[test]
fn half_car_gpu_matches_cpu_every_control_law() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let cases = [Integrator::ExactW, Integrator::Rk4]
        .into_iter()
        .flat_map(|i| ControlLaw::ALL.map(|l| (l, i)));
    for (law, integrator) in cases {
        let length = match integrator {
            Integrator::Rk4 => 8.0,
            Integrator::ExactW => 30.0,
        };
        let sc = half_car_scenario(
            Model::Mr,
            Spencer::default().damper(law),
            roads(RoadClass::C, 2, 43),
            integrator,
            integrator.default_dt(Some(law)),
            length,
        );
        let what = format!("{} {}", law.name(), integrator.name());
        against_cpu(&what, &mut g, &sc.prepare().unwrap(), &items(6));
    }
}

/// One evaluator runs the quarter car and the half car in turn: each batch is laid out for
/// its own vehicle, and the quarter car's results are those of an evaluator that never saw
/// the half car, bit for bit.
#[test]
fn quarter_and_half_car_batches_take_turns_on_one_evaluator() {
    let Some(mut g) = gpu(GpuConfig::default()) else {
        return;
    };
    let road = roads(RoadClass::B, 2, 47);
    let quarter = crate::common::prepare(crate::common::scenario(
        Model::Mr,
        road.clone(),
        &[10.0, 30.0],
        Integrator::ExactW,
        1e-3,
    ));
    let quarter_items = crate::common::items(&[9_000.0, 30_000.0], 2);
    let half = half_car_scenario(
        Model::Mr,
        BoucWen::default(),
        road,
        Integrator::ExactW,
        1e-3,
        20.0,
    )
    .prepare()
    .unwrap();
    let alone = g.evaluate(&quarter, &quarter_items).unwrap();
    let half_first = g
        .evaluate_half_car(&half, &items(3), MetricSet::All)
        .unwrap();
    assert!(!g.last_run().layout_cached);
    let again = g.evaluate(&quarter, &quarter_items).unwrap();
    assert!(
        !g.last_run().layout_cached,
        "a layout of the half car served the quarter car"
    );
    let half_again = g
        .evaluate_half_car(&half, &items(3), MetricSet::All)
        .unwrap();
    assert_eq!(alone, again);
    assert_eq!(half_first, half_again);
    // A batch of the other vehicle's designs is refused, naming the corners.
    let e = g.evaluate(&half, &quarter_items).unwrap_err().to_string();
    assert!(e.contains("corner"), "{e}");
}

/// A GPU failure (here a dispatch left out, which the corners' step counters catch) moves a
/// half car batch, and the rest of the run, to the CPU (`--backend auto`'s [`Fallback`]), and
/// the batch gives the CPU's results.
#[test]
fn a_gpu_failure_reruns_a_half_car_batch_on_the_cpu() {
    let Some(Serial { _turn, gpu: g }) = gpu(GpuConfig {
        steps_per_dispatch: StepsPerDispatch::Fixed(1_000),
        fault: Some(Fault::SkipLastDispatch),
        ..GpuConfig::default()
    }) else {
        return;
    };
    let sc = half_car_scenario(
        Model::Mr,
        BoucWen::default(),
        roads(RoadClass::C, 2, 45),
        Integrator::ExactW,
        1e-3,
        20.0,
    );
    let (p, its) = (sc.prepare().unwrap(), items(3));
    let mut fb = Fallback::new(Box::new(g), CpuEvaluator::new(Precision::F32));
    assert_eq!(fb.backend(), Backend::Gpu);
    let got = fb.evaluate_half_car(&p, &its, MetricSet::All).unwrap();
    let cpu = CpuEvaluator::new(Precision::F32)
        .evaluate_half_car(&p, &its, MetricSet::All)
        .unwrap();
    assert_eq!(got, cpu);
    assert_eq!(fb.backend(), Backend::Cpu);
    assert!(fb.failure().is_some_and(|m| m.contains("expected")));
}

/// `suspgpu bench --workload w1-half-car --backend gpu` runs and reports a rate (not timed
/// here: README, "Performance", has the numbers).
#[test]
fn w1_half_car_bench_runs_on_the_gpu() {
    // The lock of the GPU tests, and the skip where there is no adapter.
    let Some(_turn) = gpu(GpuConfig::default()) else {
        return;
    };
    let out = Command::new(env!("CARGO_BIN_EXE_suspgpu"))
        .args(["bench", "--workload", "w1-half-car", "--backend", "gpu"])
        .args(["--dt", "1e-2", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "bench failed: {stderr}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["backend"], "gpu", "{v}");
    assert!(v["traj_steps_per_s"].as_f64().unwrap() > 0.0, "{v}");
    assert_eq!(v["trajectories"].as_f64().unwrap(), 2800.0, "{v}");
}
