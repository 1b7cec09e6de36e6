//! `suspgpu bench`: trajectory-steps per second on a standard workload.

use super::args::BackendArgs;
use crate::bench::{cpu_peak_gflops, w1, FLOPS_PER_STEP_EXACT_W, FLOPS_PER_STEP_RK4};
use crate::error::Result;
use crate::eval::cpu::VectorUnits;
use crate::sim::{Integrator, Precision};
use clap::{Args, ValueEnum};
use serde::Serialize;
use std::time::Instant;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Workload {
    /// MR, 50 k_s × 7 speeds × 8 roads (× scale), class A, 100 m.
    W1,
}

#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub backend: BackendArgs,
    #[arg(long, value_enum, default_value = "w1")]
    pub workload: Workload,
    /// Multiplies the realisations (batch size grows linearly).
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
    wall_s: f64,
    prepare_s: f64,
    traj_steps_per_s: f64,
    gflops: f64,
    /// CPU path: the nominal FMA peak of its vector units (`bench::cpu_peak_gflops`).
    peak_gflops: Option<f64>,
    fraction_of_peak: Option<f64>,
}

pub fn run(a: BenchArgs) -> Result<()> {
    let dt = a.dt.unwrap_or_else(|| a.integrator.default_dt());
    let start = Instant::now();
    let (prepared, items) = w1(a.scale, a.integrator, dt)?;
    let prepare_s = start.elapsed().as_secs_f64();
    let (mut evaluator, line) = a.backend.open(a.precision)?;
    eprintln!("{line}");
    // One untimed run: shader compilation and buffer set-up happen once per context.
    evaluator.evaluate(&prepared, &items)?;
    let mut wall_s = f64::INFINITY;
    for _ in 0..a.repeat.max(1) {
        let t = Instant::now();
        evaluator.evaluate(&prepared, &items)?;
        wall_s = wall_s.min(t.elapsed().as_secs_f64());
    }
    let steps = prepared.trajectory_steps(&items);
    let rate = steps as f64 / wall_s;
    let flops = match a.integrator {
        Integrator::Rk4 => FLOPS_PER_STEP_RK4,
        Integrator::ExactW => FLOPS_PER_STEP_EXACT_W,
    };
    let gflops = rate * flops / 1e9;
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
        workload: "w1",
        backend: evaluator.backend(),
        adapter: evaluator.device(),
        integrator: a.integrator.name(),
        dt,
        precision: a.precision,
        trajectories: items.len() * prepared.realisations(),
        steps,
        wall_s,
        prepare_s,
        traj_steps_per_s: rate,
        gflops,
        peak_gflops: peak,
        fraction_of_peak: peak.map(|p| gflops / p),
    };
    if a.json {
        super::emit(&(serde_json::to_string_pretty(&r).expect("report serialises") + "\n"))?;
    } else {
        let of_peak = match (r.fraction_of_peak, r.peak_gflops) {
            (Some(f), Some(p)) => format!(" ({:.0} % of a nominal FMA peak of {p:.0})", 100.0 * f),
            _ => String::new(),
        };
        super::emit(&format!(
            "W1 x{} on {} ({}): {} trajectories, {:.4e} trajectory-steps, {} dt {:.1e} {:?}\n  batch wall time {:.3} s (road preparation {:.3} s)\n  {:.3e} trajectory-steps/s, {:.1} GFLOP/s{of_peak}\n",
            a.scale, r.backend, r.adapter, r.trajectories, steps as f64, r.integrator, dt, a.precision, wall_s, prepare_s, rate, r.gflops
        ))?;
    }
    Ok(())
}
