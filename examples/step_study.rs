//! The step study behind the default integrator and step (README, "Accuracy"): J1 and J2 of the
//! MR quarter car against a converged f64 reference (classic RK4 at a tiny step), over road
//! classes A-C, speeds 10-40 m/s and k_s 4 000-60 000 N/m, in f32 and f64.
//!
//! Run: `cargo run --release --example step_study [-- quick]`

use std::sync::Arc;
use suspgpu::batch::{Item, Scenario};
use suspgpu::eval::{cpu::CpuEvaluator, Evaluator};
use suspgpu::model::road::{Harmonics, PsdConvention};
use suspgpu::model::{BoucWen, Design, Model, QuarterCar, RoadClass, RoadPsd, RoadSet};
use suspgpu::sim::{Integrator, Precision};

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let speeds = vec![10.0, 25.0, 40.0];
    let ks = [4_000.0, 16_000.0, 60_000.0];
    let roads_n = if quick { 2 } else { 4 };
    let items: Vec<Item> = (0..speeds.len())
        .flat_map(|s| {
            ks.iter().map(move |&k| Item {
                design: Design::default().with_ks(k),
                speed: s,
            })
        })
        .collect();
    println!("| class | integrator | dt (s) | precision | max rel err J1 | max rel err J2 |");
    println!("|---|---|---|---|---|---|");
    for class in [RoadClass::A, RoadClass::B, RoadClass::C] {
        let psd = RoadPsd::new(PsdConvention::Paper, class);
        let roads = Arc::new(RoadSet::random(&psd, &Harmonics::default(), roads_n, 7).unwrap());
        let scenario = |integrator, dt| {
            Scenario {
                model: Model::Mr,
                car: QuarterCar::default(),
                damper: BoucWen::default(),
                speeds: speeds.clone(),
                roads: roads.clone(),
                length: 100.0,
                warmup: 0.0,
                integrator,
                dt_max: dt,
                road_scale: Vec::new(),
            }
            .prepare()
            .unwrap()
        };
        let reference = CpuEvaluator::new(Precision::F64)
            .evaluate(&scenario(Integrator::Rk4, 2.5e-6), &items)
            .unwrap();
        let cases: &[(Integrator, f64)] = &[
            (Integrator::Rk4, 1e-4),
            (Integrator::Rk4, 5e-5),
            (Integrator::Rk4, 2.5e-5),
            (Integrator::ExactW, 2e-3),
            (Integrator::ExactW, 1e-3),
            (Integrator::ExactW, 5e-4),
            (Integrator::ExactW, 2.5e-4),
        ];
        for &(integ, dt) in cases {
            let prepared = scenario(integ, dt);
            for precision in [Precision::F64, Precision::F32] {
                let got = CpuEvaluator::new(precision)
                    .evaluate(&prepared, &items)
                    .unwrap();
                let err = |f: fn(&suspgpu::model::Metrics) -> f64| {
                    got.iter()
                        .zip(&reference)
                        .map(|(g, r)| {
                            if g.failed {
                                f64::INFINITY
                            } else {
                                ((f(g) - f(r)) / f(r)).abs()
                            }
                        })
                        .fold(0.0, f64::max)
                };
                println!(
                    "| {class:?} | {} | {dt:.1e} | {precision:?} | {:.2e} | {:.2e} |",
                    integ.name(),
                    err(|m| m.j1),
                    err(|m| m.j2)
                );
            }
        }
    }
}
