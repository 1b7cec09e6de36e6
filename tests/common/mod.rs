//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod cli;

use std::sync::Arc;
use suspgpu::batch::{Item, Prepared, Scenario};
use suspgpu::model::road::{Harmonics, PsdConvention};
use suspgpu::model::{BoucWen, Design, Model, QuarterCar, RoadClass, RoadPsd, RoadSet};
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
        car: QuarterCar::default(),
        damper: BoucWen::default(),
        speeds: speeds.to_vec(),
        roads,
        length: 100.0,
        warmup: 0.0,
        integrator,
        dt_max: dt,
    }
}

pub fn prepare(s: Scenario) -> Prepared {
    s.prepare().unwrap()
}

/// Every stiffness at every speed index.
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

/// Largest relative difference of a field over paired metrics.
pub fn max_rel(
    a: &[suspgpu::model::Metrics],
    b: &[suspgpu::model::Metrics],
    f: fn(&suspgpu::model::Metrics) -> f64,
) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| ((f(x) - f(y)) / f(y)).abs())
        .fold(0.0, f64::max)
}

pub fn j1(m: &suspgpu::model::Metrics) -> f64 {
    m.j1
}
pub fn j2(m: &suspgpu::model::Metrics) -> f64 {
    m.j2
}
pub fn travel(m: &suspgpu::model::Metrics) -> f64 {
    m.travel_rms
}
