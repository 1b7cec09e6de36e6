//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod cli;

use std::sync::Arc;
use suspgpu::batch::{Item, Prepared, Scenario};
use suspgpu::model::road::{Harmonics, PsdConvention};
use suspgpu::model::{
    BoucWen, Design, Metrics, Model, QuarterCar, RoadClass, RoadPsd, RoadSet, Vehicle,
};
use suspgpu::sim::Integrator;

/// Paper-PSD random roads of `class`.
pub fn roads(class: RoadClass, count: usize, seed: u64) -> Arc<RoadSet> {
    let psd = RoadPsd::new(PsdConvention::Paper, class);
    Arc::new(RoadSet::random(&psd, &Harmonics::default(), count, seed).unwrap())
}

/// A 100 m scenario with the paper's car and damper.
pub fn scenario(
    model: Model,
    roads: Arc<RoadSet>,
    speeds: &[f64],
    integrator: Integrator,
    dt: f64,
) -> Scenario {
    Scenario {
        model,
        vehicle: Vehicle::QuarterCar(QuarterCar::default()),
        damper: BoucWen::default(),
        speeds: speeds.to_vec(),
        roads,
        length: 100.0,
        warmup: 0.0,
        integrator,
        dt_max: dt,
        road_scale: Vec::new(),
    }
}

pub fn prepare(s: Scenario) -> Prepared {
    s.prepare().unwrap()
}

/// Every stiffness at every speed index.
/// `items` as a study's objectives take them.
pub fn study_items(items: &[Item]) -> Vec<Item<suspgpu::model::space::VehicleDesign>> {
    (items.iter())
        .map(|it| Item {
            design: suspgpu::model::space::VehicleDesign::QuarterCar(it.design),
            speed: it.speed,
        })
        .collect()
}

pub fn items(ks: &[f64], speeds: usize) -> Vec<Item> {
    (0..speeds)
        .flat_map(|speed| {
            ks.iter().map(move |&k| Item {
                design: Design::default().with_ks(k),
                speed,
            })
        })
        .collect()
}

/// `n` values linearly spaced over [lo, hi] (stiffnesses, N/m).
pub fn spaced(n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The largest of some differences (>= 0; 0 for none), NaN if any is NaN: `f64::max` drops NaN,
/// so a path that went NaN would pass every tolerance.
pub fn max_or_nan(values: impl IntoIterator<Item = f64>) -> f64 {
    values
        .into_iter()
        .fold(0.0, |m, v| if v.is_nan() || v > m { v } else { m })
}

/// Largest relative difference of a field over paired metrics (0 where they are equal, so a
/// field that is 0 in both compares; NaN if any is NaN).
pub fn max_rel(a: &[Metrics], b: &[Metrics], f: fn(&Metrics) -> f64) -> f64 {
    assert_eq!(a.len(), b.len());
    max_or_nan(a.iter().zip(b).map(|(x, y)| {
        let (x, y) = (f(x), f(y));
        if x == y {
            0.0
        } else {
            ((x - y) / y).abs()
        }
    }))
}

/// Largest absolute difference of a field over paired metrics (NaN if any is NaN).
pub fn max_abs(a: &[Metrics], b: &[Metrics], f: fn(&Metrics) -> f64) -> f64 {
    assert_eq!(a.len(), b.len());
    max_or_nan(a.iter().zip(b).map(|(x, y)| (f(x) - f(y)).abs()))
}

/// No trajectory of `metrics` failed: a comparison of results means nothing otherwise.
pub fn assert_none_failed(what: &str, metrics: &[Metrics]) {
    let failed: Vec<usize> = (0..metrics.len()).filter(|&i| metrics[i].failed).collect();
    assert!(failed.is_empty(), "{what}: trajectories {failed:?} failed");
}

pub fn j1(m: &Metrics) -> f64 {
    m.j1
}
pub fn j2(m: &Metrics) -> f64 {
    m.j2
}
pub fn travel(m: &Metrics) -> f64 {
    m.travel_rms
}

#[test]
fn max_rel_and_max_abs_propagate_nan() {
    let at = |j1: f64| Metrics {
        j1,
        ..Metrics::default()
    };
    let a = [at(1.0), at(f64::NAN), at(2.0)];
    let b = [at(1.0), at(1.0), at(1.0)];
    assert!(max_rel(&a, &b, j1).is_nan());
    assert!(max_rel(&b, &a, j1).is_nan());
    assert!(max_abs(&a, &b, j1).is_nan());
    // Without the NaN: the largest difference, and equal zeros compare.
    assert_eq!(max_rel(&a[2..], &b[2..], j1), 1.0);
    assert_eq!(max_abs(&a[2..], &b[2..], j1), 1.0);
    assert_eq!(max_rel(&[at(0.0)], &[at(0.0)], j1), 0.0);
    assert!(max_or_nan([3.0, f64::NAN, 5.0]).is_nan());
}

/// The study of `cfg` as the CLI runs it (`study::plan`, then `study::run`), on the CPU in f32,
/// unobserved, from scratch.
pub fn study(cfg: &suspgpu::config::Config) -> suspgpu::study::Outcome {
    let plan = suspgpu::study::plan(cfg).unwrap();
    let mut cpu = suspgpu::eval::cpu::CpuEvaluator::new(suspgpu::sim::Precision::F32);
    let journal = suspgpu::study::journal::Journal::default();
    suspgpu::study::run(
        &plan,
        &mut cpu,
        &mut suspgpu::study::executor::Unobserved,
        &journal,
    )
    .unwrap()
}
