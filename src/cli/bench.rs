//! `suspgpu bench`: trajectory-steps per second on a standard workload.

use super::args::BackendArgs;
use crate::batch::{check_results, check_results_of, Chunked, MetricSet, TABLE_MEMORY};
use crate::bench::{
    cpu_peak_gflops, w1_half_car_scenario, w1_scenario, FLOPS_PER_STEP_EXACT_W, FLOPS_PER_STEP_RK4,
};
use crate::error::Result;
use crate::eval::cpu::{CpuEvaluator, VectorUnits};
use crate::eval::{Evaluator, Phases};
use crate::model::{HalfCarMetrics, Metrics};
use crate::sim::{Integrator, Precision};
use clap::{Args, ValueEnum};
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Workload {
    /// MR, 50 k_s × 7 speeds × 8 roads (× scale), class A, 100 m.
    W1,
    /// W1 on the default half car, the same k_s at both axles (CPU path).
    W1HalfCar,
}

impl Workload {
    fn name(self) -> &'static str {
        match self {
            Workload::W1 => "w1",
            Workload::W1HalfCar => "w1-half-car",
        }
    }

    fn label(self) -> &'static str {
        match self {
            Workload::W1 => "W1",
            Workload::W1HalfCar => "W1 half car",
        }
    }
}

#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub backend: BackendArgs,
    #[arg(long, value_enum, default_value = "w1")]
    pub workload: Workload,
    /// Multiplies the realisations (batch size grows linearly), 1..=10000; roads whose tables
    /// exceed 512 MiB are prepared in chunks within the timed batch.
    #[arg(long, default_value_t = 1)]
    pub scale: usize,
    /// Time integrator (default: the one users get).
    #[arg(long, value_enum, default_value = "exact-w")]
    pub integrator: Integrator,
    /// Step, s (default: the integrator's default).
    #[arg(long, allow_hyphen_values = true)]
    pub dt: Option<f64>,
    #[arg(long, value_enum, default_value = "f32")]
    pub precision: Precision,
    /// Timed repetitions; the best is reported.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Metrics computed: unweighted (a study generation's, J1 raw: no Wk cascade) or all
    /// (a reported evaluation's, a_w included).
    #[arg(long, value_enum, default_value = "unweighted")]
    pub metrics: MetricSet,
    /// Also run the batch on the CPU path (f32): its rate, the ratio and the largest relative
    /// differences of J1 and J2.
    #[arg(long)]
    pub compare_cpu: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Serialize)]
struct BenchReport {
    workload: &'static str,
    backend: crate::eval::Backend,
    adapter: String,
    integrator: &'static str,
    dt: f64,
    precision: Precision,
    trajectories: usize,
    steps: u64,
    /// Chunks the roads are prepared in (1: once, before timing; more: within each batch).
    road_chunks: usize,
    metrics: &'static str,
    /// The timed batch: the whole `evaluate`, road tables ready when `road_chunks` is 1.
    wall_s: f64,
    /// The road set and, with one chunk, its tables, before the clock.
    prepare_s: f64,
    /// Integration: `wall_s` (with one chunk, tables built before the clock, as the C peer
    /// times).
    traj_steps_per_s: f64,
    /// End to end: `prepare_s` + `wall_s`.
    end_to_end_traj_steps_per_s: f64,
    /// GPU path: the kernel alone (GPU timestamps where the adapter has them, else the host's
    /// wait for the GPU).
    kernel_s: Option<f64>,
    kernel_timer: Option<&'static str>,
    kernel_traj_steps_per_s: Option<f64>,
    phases: Option<Phases>,
    gflops: f64,
    /// CPU path: the nominal FMA peak of its vector units (`bench::cpu_peak_gflops`).
    peak_gflops: Option<f64>,
    fraction_of_peak: Option<f64>,
    cpu: Option<CpuComparison>,
}

/// `--compare-cpu`: the CPU path (f32) on the same batch.
#[derive(Debug, Serialize)]
struct CpuComparison {
    device: String,
    wall_s: f64,
    traj_steps_per_s: f64,
    /// End-to-end rate of the benchmarked path over the CPU's.
    speedup: f64,
    max_rel_j1: f64,
    max_rel_j2: f64,
}

/// On the GPU one untimed batch first (shader compilation and buffer set-up happen once per
/// evaluator; the CPU path has nothing to warm), then `repeat` timed ones: the results (of
/// the first: every run gives the same), the best wall time and that run's phases.
fn time<M>(
    e: &mut dyn Evaluator,
    batch: &impl Fn(&mut dyn Evaluator) -> Result<Vec<M>>,
    repeat: usize,
) -> Result<(Vec<M>, f64, Option<Phases>)> {
    if e.backend() == crate::eval::Backend::Gpu {
        batch(e)?;
    }
    let (mut out, mut wall_s, mut phases) = (Vec::new(), f64::INFINITY, None);
    for run in 0..repeat.max(1) {
        let t = Instant::now();
        let metrics = batch(e)?;
        let s = t.elapsed().as_secs_f64();
        if s < wall_s {
            (wall_s, phases) = (s, e.phases());
        }
        if run == 0 {
            out = metrics;
        }
    }
    Ok((out, wall_s, phases))
}

/// Largest relative difference of a field (NaN if any is NaN, so a broken path never passes).
fn max_rel<M>(a: &[M], b: &[M], f: fn(&M) -> f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            if f(x) == f(y) {
                0.0
            } else {
                ((f(x) - f(y)) / f(y)).abs()
            }
        })
        .fold(0.0, |m, v| if v.is_nan() || v > m { v } else { m })
}

pub fn run(a: BenchArgs) -> Result<()> {
    let dt = a.dt.unwrap_or_else(|| a.integrator.default_dt(None));
    let start = Instant::now();
    // Held at once: the results, a later repeat's, and the CPU's for --compare-cpu.
    let copies = 1 + usize::from(a.repeat > 1) + usize::from(a.compare_cpu);
    let what = "W1 with --repeat/--compare-cpu";
    match a.workload {
        Workload::W1 => {
            let (scenario, items) = w1_scenario(a.scale, a.integrator, dt)?;
            check_results(items.len(), scenario.roads.len(), copies, what)?;
            let prepared = scenario.chunked(TABLE_MEMORY)?;
            let batch = |e: &mut dyn Evaluator| prepared.evaluate_set(e, &items, a.metrics);
            let steps = prepared.trajectory_steps(&items);
            report(&a, dt, start, &prepared, steps, &batch, |m: &Metrics| *m)
        }
        Workload::W1HalfCar => {
            let (scenario, items) = w1_half_car_scenario(a.scale, a.integrator, dt)?;
            check_results_of::<HalfCarMetrics>(items.len(), scenario.roads.len(), copies, what)?;
            let prepared = scenario.chunked(TABLE_MEMORY)?;
            let batch = |e: &mut dyn Evaluator| prepared.evaluate_half_car(e, &items, a.metrics);
            let steps = prepared.trajectory_steps(&items);
            report(
                &a,
                dt,
                start,
                &prepared,
                steps,
                &batch,
                |m: &HalfCarMetrics| m.car,
            )
        }
    }
}

/// Times `batch` of `steps` trajectory-steps on `prepared` (the clock started at `start`) and
/// reports it; `car` gives each result's car-level metrics for `--compare-cpu`.
fn report<M>(
    a: &BenchArgs,
    dt: f64,
    start: Instant,
    prepared: &Chunked,
    steps: u64,
    batch: &impl Fn(&mut dyn Evaluator) -> Result<Vec<M>>,
    car: fn(&M) -> Metrics,
) -> Result<()> {
    let prepare_s = start.elapsed().as_secs_f64();
    let (mut evaluator, line) = a.backend.open(a.precision)?;
    eprintln!("{line}");
    let (results, wall_s, phases) = time(evaluator.as_mut(), batch, a.repeat)?;
    let results: Vec<Metrics> = results.iter().map(car).collect();
    let rate = steps as f64 / wall_s;
    let kernel = phases.map(|p| match p.gpu_kernel_s {
        Some(s) => (s, "gpu timestamps"),
        None => (p.kernel_s, "host wait"),
    });
    let cpu = if a.compare_cpu {
        let mut c = CpuEvaluator::new(Precision::F32);
        let (reference, cpu_s, _) = time(&mut c, batch, a.repeat)?;
        let reference: Vec<Metrics> = reference.iter().map(car).collect();
        Some(CpuComparison {
            device: c.device(),
            wall_s: cpu_s,
            traj_steps_per_s: steps as f64 / cpu_s,
            speedup: cpu_s / wall_s,
            max_rel_j1: max_rel(&results, &reference, |m| m.j1),
            max_rel_j2: max_rel(&results, &reference, |m| m.j2),
        })
    } else {
        None
    };
    let flops = match a.integrator {
        Integrator::Rk4 => FLOPS_PER_STEP_RK4,
        Integrator::ExactW => FLOPS_PER_STEP_EXACT_W,
    };
    // A half car's step is each corner's.
    let gflops = rate * flops * prepared.scenario().corners() as f64 / 1e9;
    let peak = (evaluator.backend() == crate::eval::Backend::Cpu)
        .then(|| {
            cpu_peak_gflops(
                VectorUnits::detect(),
                a.precision,
                rayon::current_num_threads(),
            )
        })
        .flatten();
    let r = BenchReport {
        workload: a.workload.name(),
        backend: evaluator.backend(),
        adapter: evaluator.device(),
        integrator: a.integrator.name(),
        dt,
        precision: a.precision,
        trajectories: results.len(),
        steps,
        road_chunks: prepared.chunks(),
        metrics: a.metrics.name(),
        wall_s,
        prepare_s,
        traj_steps_per_s: rate,
        end_to_end_traj_steps_per_s: steps as f64 / (prepare_s + wall_s),
        kernel_s: kernel.map(|k| k.0),
        kernel_timer: kernel.map(|k| k.1),
        kernel_traj_steps_per_s: kernel.map(|k| steps as f64 / k.0),
        phases,
        gflops,
        peak_gflops: peak,
        fraction_of_peak: peak.map(|p| gflops / p),
        cpu,
    };
    if a.json {
        super::emit(&(serde_json::to_string_pretty(&r).expect("report serialises") + "\n"))?;
    } else {
        let of_peak = match (r.fraction_of_peak, r.peak_gflops) {
            (Some(f), Some(p)) => format!(" ({:.0} % of a nominal FMA peak of {p:.0})", 100.0 * f),
            _ => String::new(),
        };
        let (preparation, integration) = match r.road_chunks {
            1 => (
                format!("road tables built before the clock in {prepare_s:.3} s"),
                "integration, tables ready (as the C peer times)",
            ),
            n => (
                format!("road set {prepare_s:.3} s before the clock, tables built within it in {n} chunks"),
                "batch, tables built within it",
            ),
        };
        let mut text = format!(
            "{} x{} on {} ({}): {} trajectories, {:.4e} trajectory-steps, {} dt {:.1e} {:?}, {} metrics\n  batch wall time {:.3} s ({preparation})\n  {:.3e} trajectory-steps/s {integration}, {:.1} GFLOP/s{of_peak}\n  {:.3e} trajectory-steps/s end to end (road set and tables included)\n",
            a.workload.label(), a.scale, r.backend, r.adapter, r.trajectories, steps as f64, r.integrator, dt, a.precision, r.metrics, wall_s, rate, r.gflops, r.end_to_end_traj_steps_per_s
        );
        if let (Some((k, timer)), Some(p)) = (kernel, phases) {
            text += &format!(
                "  {:.3e} trajectory-steps/s kernel only ({k:.3} s by {timer}); host: plan {:.3} s, upload {:.3} s, wait {:.3} s, readback {:.3} s, metrics {:.3} s\n",
                steps as f64 / k, p.plan_s, p.upload_s, p.kernel_s, p.readback_s, p.metrics_s
            );
        }
        if let Some(c) = &r.cpu {
            text += &format!(
                "  CPU f32 ({}): {:.3e} trajectory-steps/s, {:.2}x; max rel diff J1 {:.1e}, J2 {:.1e}\n",
                c.device, c.traj_steps_per_s, c.speedup, c.max_rel_j1, c.max_rel_j2
            );
        }
        super::emit(&text)?;
    }
    Ok(())
}
