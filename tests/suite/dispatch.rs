//! The one stepper dispatch (`sim::dispatch`), walked over every combination of model, damper,
//! control law, integrator and β against γ: each scenario resolves to its own kind, and the f64
//! trace (which runs the kernel's loop one node at a time) gives the f64 batch's J1 and J2 for
//! it, so both run the same stepper.

use crate::common::{roads, scenario};
use std::collections::HashSet;
use suspgpu::batch::{Item, Scenario};
use suspgpu::eval::{cpu::CpuEvaluator, Evaluator};
use suspgpu::model::{Design, Model, RoadClass, Spencer};
use suspgpu::sim::dispatch::StepperKind;
use suspgpu::sim::{Integrator, Precision};

/// A short scenario that resolves to `kind`.
fn scenario_of(kind: StepperKind) -> Scenario {
    let (model, integrator, dt) = match kind {
        StepperKind::LinearRk4 => (Model::Linear, Integrator::Rk4, 1e-4),
        StepperKind::MrRk4 { .. } => (Model::Mr, Integrator::Rk4, 1e-5),
        StepperKind::MrExactW { .. } => (Model::Mr, Integrator::ExactW, 2.5e-4),
    };
    let mut sc = scenario(model, roads(RoadClass::B, 1, 11), &[20.0], integrator, dt);
    sc.length = 4.0;
    if let Some(law) = kind.law() {
        sc.damper = Spencer::default().damper(law);
    }
    if kind.back_tanh() {
        sc.damper.beta = 3.0 * sc.damper.gamma;
    }
    sc
}

/// The trapezoid RMS over the trace's nodes (the scenario has no warm-up) of `value`.
fn rms(values: impl ExactSizeIterator<Item = f64>, steps: u64) -> f64 {
    let last = values.len() - 1;
    let sum: f64 = values
        .enumerate()
        .map(|(i, x)| if i == 0 || i == last { 0.5 } else { 1.0 } * x * x)
        .sum();
    (sum / steps as f64).sqrt()
}

#[test]
fn every_stepper_kind_resolves_and_the_trace_runs_the_batchs_stepper() {
    let kinds = StepperKind::all();
    let distinct: HashSet<StepperKind> = kinds.iter().copied().collect();
    // Linear, and the fixed damper and Spencer's under each of 5 laws with classic RK4 and with
    // exact w (β = γ or β > γ).
    assert_eq!((kinds.len(), distinct.len()), (19, 19));
    let design = Design {
        ks: 18_000.0,
        voltage: 1.2,
        control_gain: 30.0,
        blend: 0.4,
        ..Design::default()
    };
    for kind in kinds {
        let sc = scenario_of(kind);
        assert_eq!(
            StepperKind::of(sc.model, &sc.damper, sc.integrator),
            kind,
            "the scenario built for {kind:?}"
        );
        let nodes = sc.trace(&design, 0, 0, 1e9).unwrap();
        let grid = sc.grid(20.0);
        assert_eq!(nodes.len() as u64, grid.total_steps() + 1, "{kind:?}");
        let tyre = sc.quarter_car().unwrap().tyre_stiffness;
        let road = sc.roads.profile(0).unwrap();
        let j1 = rms(nodes.iter().map(|n| n.sprung_force), grid.steps);
        let j2 = rms(
            nodes
                .iter()
                .map(|n| tyre * (n.state.zu - road.at(20.0 * n.t))),
            grid.steps,
        );
        let prepared = sc.clone().prepare().unwrap();
        let batch = CpuEvaluator::new(Precision::F64)
            .evaluate(&prepared, &[Item { design, speed: 0 }])
            .unwrap()[0];
        assert!(!batch.failed && batch.j1 > 0.0, "{kind:?}: {batch:?}");
        for (name, got, want) in [("J1", j1, batch.j1), ("J2", j2, batch.j2)] {
            assert!(
                (got - want).abs() <= 1e-6 * want,
                "{kind:?}: the trace's {name} {got} against the batch's {want}"
            );
        }
    }
}
