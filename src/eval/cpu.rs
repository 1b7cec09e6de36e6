//! The CPU reference evaluator: the kernel of `sim` over lane blocks, in parallel (rayon) over
//! (speed, road, block) tasks. It is the reference that validates the GPU and the fallback
//! wherever no adapter exists.

use super::Evaluator;
use crate::batch::{Item, Prepared};
use crate::error::Result;
use crate::model::{Metrics, Model};
use crate::sim::block::integrate_block;
use crate::sim::kernel::{Lane, LinearRk4, MrExactW, MrRk4, Shared, Stepper};
use crate::sim::{Integrator, Precision, Real};
use rayon::prelude::*;

/// Trajectories per lane block: one AVX-512 register of f32 (two of AVX2), 8 f64.
const LANES_F32: usize = 16;
const LANES_F64: usize = 8;

/// Runs batches on the CPU in the chosen precision.
#[derive(Clone, Copy, Debug)]
pub struct CpuEvaluator {
    pub precision: Precision,
}

impl CpuEvaluator {
    pub fn new(precision: Precision) -> Self {
        CpuEvaluator { precision }
    }
}

impl Evaluator for CpuEvaluator {
    fn backend(&self) -> &'static str {
        "cpu"
    }

    fn device(&self) -> String {
        format!("CPU, {} threads", rayon::current_num_threads())
    }

    fn evaluate(&mut self, prepared: &Prepared, items: &[Item]) -> Result<Vec<Metrics>> {
        prepared.check_items(items)?;
        let sc = &prepared.scenario;
        Ok(match (self.precision, sc.model, sc.integrator) {
            (Precision::F32, Model::Linear, _) => {
                run::<f32, _, LANES_F32>(LinearRk4, prepared, items)
            }
            (Precision::F32, Model::Mr, Integrator::Rk4) => {
                run::<f32, _, LANES_F32>(MrRk4, prepared, items)
            }
            (Precision::F32, Model::Mr, Integrator::ExactW) => {
                run::<f32, _, LANES_F32>(MrExactW, prepared, items)
            }
            (Precision::F64, Model::Linear, _) => {
                run::<f64, _, LANES_F64>(LinearRk4, prepared, items)
            }
            (Precision::F64, Model::Mr, Integrator::Rk4) => {
                run::<f64, _, LANES_F64>(MrRk4, prepared, items)
            }
            (Precision::F64, Model::Mr, Integrator::ExactW) => {
                run::<f64, _, LANES_F64>(MrExactW, prepared, items)
            }
        })
    }
}

/// One block of work: up to `L` items at one speed, on one road.
struct Task {
    speed: usize,
    road: usize,
    items: Vec<usize>,
}

/// Groups the items by speed into lane blocks, for every road; longest runs first so the
/// threads finish together.
fn tasks(prepared: &Prepared, items: &[Item], lanes: usize) -> Vec<Task> {
    let mut out = Vec::new();
    for speed in 0..prepared.grids.len() {
        let at_speed: Vec<usize> = (0..items.len())
            .filter(|&i| items[i].speed == speed)
            .collect();
        for chunk in at_speed.chunks(lanes) {
            for road in 0..prepared.realisations() {
                out.push(Task {
                    speed,
                    road,
                    items: chunk.to_vec(),
                });
            }
        }
    }
    out.sort_by_key(|t| std::cmp::Reverse(prepared.grids[t.speed].total_steps()));
    out
}

fn run<T: Real, S: Stepper<T>, const L: usize>(
    stepper: S,
    prepared: &Prepared,
    items: &[Item],
) -> Vec<Metrics> {
    let sc = &prepared.scenario;
    let shared = Shared::<T>::new(&sc.car, &sc.damper);
    let roads = prepared.realisations();
    let results: Vec<(Task, [Metrics; L])> = tasks(prepared, items, L)
        .into_par_iter()
        .map(|task| {
            // A partial block repeats its last item; the copies are discarded.
            let lanes: [Lane<T>; L] = std::array::from_fn(|l| {
                let i = task.items[l.min(task.items.len() - 1)];
                Lane::new(sc.model, &sc.damper, &items[i].design)
            });
            let grid = &prepared.grids[task.speed];
            let m = integrate_block(
                stepper,
                &shared,
                &lanes,
                &prepared.samples[task.speed][task.road],
                grid,
            );
            (task, m)
        })
        .collect();
    let mut out = vec![Metrics::default(); items.len() * roads];
    for (task, m) in results {
        for (l, &i) in task.items.iter().enumerate() {
            out[i * roads + task.road] = m[l];
        }
    }
    out
}
