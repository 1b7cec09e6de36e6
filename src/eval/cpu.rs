//! The CPU reference evaluator: the kernel of `sim` over lane blocks, in parallel (rayon) over
//! (speed, road, block) tasks. It is the reference that validates the GPU and the fallback
//! wherever no adapter exists.

use super::Evaluator;
use crate::batch::{Item, Prepared};
use crate::error::Result;
use crate::model::{Metrics, Model};
use crate::sim::block::{integrate_block, Grid};
use crate::sim::kernel::{Lane, LinearRk4, MrExactW, MrRk4, Shared, Stepper};
use crate::sim::{Integrator, Precision, Real};
use rayon::prelude::*;

/// Trajectories per lane block: one AVX2 register (two SSE2) of f32, 4 f64. Measured on W1:
/// wider blocks spill registers and run 2-4x slower; narrower ones leave units idle.
const LANES_F32: usize = 8;
const LANES_F64: usize = 4;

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
        let back_tanh = sc.damper.beta > sc.damper.gamma;
        let p = self.precision;
        Ok(match (sc.model, sc.integrator, back_tanh) {
            (Model::Linear, _, _) => by_precision(p, LinearRk4, prepared, items),
            (Model::Mr, Integrator::Rk4, _) => by_precision(p, MrRk4, prepared, items),
            (Model::Mr, Integrator::ExactW, true) => {
                by_precision(p, MrExactW::<true>, prepared, items)
            }
            (Model::Mr, Integrator::ExactW, false) => {
                by_precision(p, MrExactW::<false>, prepared, items)
            }
        })
    }
}

fn by_precision<S: Stepper<f32> + Stepper<f64>>(
    precision: Precision,
    stepper: S,
    prepared: &Prepared,
    items: &[Item],
) -> Vec<Metrics> {
    match precision {
        Precision::F32 => run::<f32, _, LANES_F32>(stepper, prepared, items),
        Precision::F64 => run::<f64, _, LANES_F64>(stepper, prepared, items),
    }
}

/// One block of work: up to `L` (item, road) trajectories at one speed.
struct Task {
    speed: usize,
    trajectories: Vec<(usize, usize)>,
}

/// Groups the trajectories by speed (one grid per block) into lane blocks, road-major so that
/// lanes mostly share a road; longest runs first so the threads finish together.
fn tasks(prepared: &Prepared, items: &[Item], lanes: usize) -> Vec<Task> {
    let mut out = Vec::new();
    for speed in 0..prepared.grids.len() {
        let at_speed: Vec<(usize, usize)> = (0..prepared.realisations())
            .flat_map(|road| {
                (0..items.len())
                    .filter(move |&i| items[i].speed == speed)
                    .map(move |i| (i, road))
            })
            .collect();
        for chunk in at_speed.chunks(lanes) {
            out.push(Task {
                speed,
                trajectories: chunk.to_vec(),
            });
        }
    }
    out.sort_by_key(|t| std::cmp::Reverse(prepared.grids[t.speed].total_steps()));
    out
}

/// One lane block, on the widest vector units this CPU has: the same code compiled for AVX2
/// when the processor has it (detected at run time), else for the x86-64 baseline (SSE2).
fn block<T: Real, S: Stepper<T>, const L: usize>(
    stepper: S,
    sh: &Shared<T>,
    lanes: &[Lane<T>; L],
    roads: &[&[f64]; L],
    grid: &Grid,
) -> [Metrics; L] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports AVX2, checked just above.
        return unsafe { block_avx2(stepper, sh, lanes, roads, grid) };
    }
    integrate_block(stepper, sh, lanes, roads, grid)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn block_avx2<T: Real, S: Stepper<T>, const L: usize>(
    stepper: S,
    sh: &Shared<T>,
    lanes: &[Lane<T>; L],
    roads: &[&[f64]; L],
    grid: &Grid,
) -> [Metrics; L] {
    integrate_block(stepper, sh, lanes, roads, grid)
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
            // A partial block repeats its last trajectory; the copies are discarded.
            let pick = |l: usize| task.trajectories[l.min(task.trajectories.len() - 1)];
            let lanes: [Lane<T>; L] =
                std::array::from_fn(|l| Lane::new(sc.model, &sc.damper, &items[pick(l).0].design));
            let samples = &prepared.samples()[task.speed];
            let lane_roads: [&[f64]; L] = std::array::from_fn(|l| samples[pick(l).1].as_slice());
            let grid = &prepared.grids[task.speed];
            let m = block(stepper, &shared, &lanes, &lane_roads, grid);
            (task, m)
        })
        .collect();
    let mut out = vec![Metrics::default(); items.len() * roads];
    for (task, m) in results {
        for (l, &(i, road)) in task.trajectories.iter().enumerate() {
            out[i * roads + road] = m[l];
        }
    }
    out
}
