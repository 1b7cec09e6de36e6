//! The step study behind the default integrator and step (README, "Accuracy"): J1, J2 and J
//! (the paper's weights 0.15, 0.85) of the
//! MR quarter car against a converged f64 reference, over road classes A-C, speeds 10-40 m/s and
//! k_s 4 000-60 000 N/m, in f32 and f64.
//!
//! - the paper's fixed damper (default): the reference is classic RK4 at 2.5e-6 s;
//! - `control`: Spencer's damper under each control law (MODEL.md §12), its controller sampling
//!   every 1e-3 s (the default control period, fixed while the step changes; steps that do not
//!   divide it are left out). The reference halves the RK4 step from 1e-5 s until J1 and J2
//!   change by less than 1e-5 (relative; at most down to 3e-7 s). `law=NAME` runs one law.
//!
//! Run: `cargo run --release --example step_study [-- quick] [-- control [law=NAME]]`

use std::sync::Arc;
use suspgpu::batch::{Item, Prepared, Scenario};
use suspgpu::eval::{cpu::CpuEvaluator, Evaluator};
use suspgpu::model::road::{Harmonics, PsdConvention};
use suspgpu::model::{
    BoucWen, ControlLaw, Design, Metrics, Model, QuarterCar, RoadClass, RoadPsd, RoadSet, Spencer,
    Weights,
};
use suspgpu::sim::{Integrator, Precision};

/// J with the paper's weights.
fn j(m: &Metrics) -> f64 {
    Weights::default().of(m)
}

/// Largest relative error of `f` of `got` against `reference` (a failed trajectory: infinite).
fn max_err(got: &[Metrics], reference: &[Metrics], f: fn(&Metrics) -> f64) -> f64 {
    got.iter()
        .zip(reference)
        .map(|(g, r)| {
            if g.failed {
                f64::INFINITY
            } else {
                ((f(g) - f(r)) / f(r)).abs()
            }
        })
        .fold(0.0, f64::max)
}

fn f64_run(p: &Prepared, items: &[Item]) -> Vec<Metrics> {
    CpuEvaluator::new(Precision::F64)
        .evaluate(p, items)
        .unwrap()
}

/// RK4 in f64 from 1e-5 s, halving until J1 and J2 move by less than 1e-5 (or the step is below
/// 4e-7 s): the finest run, its step and its last change.
fn converged(
    scenario: &dyn Fn(Integrator, f64) -> Prepared,
    items: &[Item],
) -> (Vec<Metrics>, f64, f64) {
    let mut dt = 1e-5;
    let mut previous = f64_run(&scenario(Integrator::Rk4, dt), items);
    loop {
        dt /= 2.0;
        let next = f64_run(&scenario(Integrator::Rk4, dt), items);
        let change = max_err(&previous, &next, |m| m.j1).max(max_err(&previous, &next, |m| m.j2));
        previous = next;
        if change < 1e-5 || dt < 4e-7 {
            return (previous, dt, change);
        }
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "quick");
    let control = std::env::args().any(|a| a == "control");
    let only = std::env::args().find_map(|a| a.strip_prefix("law=").map(str::to_string));
    let speeds = vec![10.0, 25.0, 40.0];
    let ks = [4_000.0, 16_000.0, 60_000.0];
    let roads_n = if quick { 2 } else { 4 };
    // The designs: every k_s with mid-range gains (a third of v_max, G = 50 V s/m, σ = 0.5).
    let items: Vec<Item> = (0..speeds.len())
        .flat_map(|s| {
            ks.iter().map(move |&k| Item {
                design: Design {
                    voltage: 0.75,
                    ..Design::default().with_ks(k)
                },
                speed: s,
            })
        })
        .collect();
    let dampers: Vec<(String, BoucWen)> = if control {
        ControlLaw::ALL
            .iter()
            .filter(|l| only.as_deref().is_none_or(|o| o == l.name()))
            .map(|&l| (l.name().to_string(), Spencer::default().damper(l)))
            .collect()
    } else {
        vec![("fixed".to_string(), BoucWen::default())]
    };
    println!(
        "| damper | class | integrator | dt (s) | precision | max rel err J1 | max rel err J2 | max rel err J |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (name, damper) in &dampers {
        for class in [RoadClass::A, RoadClass::B, RoadClass::C] {
            let psd = RoadPsd::new(PsdConvention::Paper, class);
            let roads = Arc::new(RoadSet::random(&psd, &Harmonics::default(), roads_n, 7).unwrap());
            let scenario = |integrator, dt| {
                Scenario {
                    model: Model::Mr,
                    vehicle: suspgpu::model::Vehicle::QuarterCar(QuarterCar::default()),
                    damper: damper.clone(),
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
            let reference = if control {
                let (r, dt, change) = converged(&scenario, &items);
                eprintln!(
                    "{name} class {class:?}: reference RK4 f64 at {dt:.2e} s (last halving moved J by {change:.1e})"
                );
                r
            } else {
                f64_run(&scenario(Integrator::Rk4, 2.5e-6), &items)
            };
            let cases: &[(Integrator, f64)] = &[
                (Integrator::Rk4, 1e-4),
                (Integrator::Rk4, 5e-5),
                (Integrator::Rk4, 2.5e-5),
                (Integrator::ExactW, 2e-3),
                (Integrator::ExactW, 1e-3),
                (Integrator::ExactW, 5e-4),
                (Integrator::ExactW, 2.5e-4),
            ];
            let divides_period =
                |dt: f64| damper.semiactive.is_none_or(|c| c.period_steps(dt).is_ok());
            for &(integ, dt) in cases.iter().filter(|c| divides_period(c.1)) {
                let prepared = scenario(integ, dt);
                for precision in [Precision::F64, Precision::F32] {
                    let got = CpuEvaluator::new(precision)
                        .evaluate(&prepared, &items)
                        .unwrap();
                    println!(
                        "| {name} | {class:?} | {} | {dt:.1e} | {precision:?} | {:.2e} | {:.2e} | {:.2e} |",
                        integ.name(),
                        max_err(&got, &reference, |m| m.j1),
                        max_err(&got, &reference, |m| m.j2),
                        max_err(&got, &reference, j)
                    );
                }
            }
        }
    }
}
