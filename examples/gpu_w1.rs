//! W1 throughput, GPU against the CPU f32 path in the same process, and their agreement.
//!
//! W1: MR model, 50 values of k_s linearly spaced 5 000..40 000 N/m, speeds 10, 15, ..., 40 m/s,
//! 8 realisations (seed 1) of the paper's class A road, 100 m, classic RK4 at dt = 1e-4 s
//! (2 800 trajectories, 137.4 M trajectory-steps); then the same with exact-w at dt = 1e-3 s.
//!
//! Measured on the 2-core development machine (lavapipe: llvmpipe, LLVM 15, 256 bits, workgroup
//! 32 by default on CPU adapters; the CPU path on AVX-512; this VM drifts by up to 30-40 %), best
//! of 3 batches after a first one, trajectory-steps/s (README, "Performance", has the best of
//! several runs):
//!
//! | W1 | GPU (lavapipe, K 10 000) | CPU f32 (2 threads) | max rel diff J1, J2 vs CPU f32 / f64 |
//! |---|---|---|---|
//! | rk4, dt 1e-4 | 1.3e8 | 7.1e8 | 1.5e-7, 1.6e-7 / 6.5e-7, 6.7e-7 |
//! | exact-w, dt 1e-3 | 6.9e7 | 2.9e8 | 1.4e-7, 1.4e-7 / 2.0e-7, 2.1e-7 |
//!
//! Run: `cargo run --release --example gpu_w1 [-- [--adapter NAME] [--wg N] [--k N] [--reps N] [--rk4-only | --exact-w-only] [--gpu-only]]`

use std::time::Instant;
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::eval::gpu::{GpuConfig, StepsPerDispatch};
use suspgpu::eval::select::{open_gpu, Options};
use suspgpu::eval::Evaluator;
use suspgpu::model::Metrics;
use suspgpu::sim::{Integrator, Precision};

fn arg<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
}

fn max_rel(a: &[Metrics], b: &[Metrics], f: fn(&Metrics) -> f64) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| ((f(x) - f(y)) / f(y)).abs())
        .fold(0.0, f64::max)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let filter: Option<String> = arg(&args, "--adapter");
    let reps: usize = arg(&args, "--reps").unwrap_or(3);
    let mut config = GpuConfig::default();
    if let Some(wg) = arg(&args, "--wg") {
        config.workgroup_size = Some(wg);
    }
    if let Some(k) = arg(&args, "--k") {
        config.steps_per_dispatch = StepsPerDispatch::Fixed(k);
    }
    let opts = Options {
        force_no_adapter: false,
        gpu: config.clone(),
    };
    let (mut gpu, name) = open_gpu(filter.as_deref(), &opts).expect("no GPU adapter");
    println!(
        "GPU: {name}; workgroup {}, K {:?}",
        gpu.workgroup(),
        config.steps_per_dispatch
    );
    println!("CPU: {}", CpuEvaluator::new(Precision::F32).device());

    let cases: &[(Integrator, f64)] = if args.iter().any(|a| a == "--rk4-only") {
        &[(Integrator::Rk4, 1e-4)]
    } else if args.iter().any(|a| a == "--exact-w-only") {
        &[(Integrator::ExactW, 1e-3)]
    } else {
        &[(Integrator::Rk4, 1e-4), (Integrator::ExactW, 1e-3)]
    };
    for &(integrator, dt) in cases {
        let t = Instant::now();
        let (prepared, items) = suspgpu::bench::w1(1, integrator, dt).unwrap();
        let steps = prepared.trajectory_steps(&items) as f64;
        println!(
            "\n{} dt {dt:e}: {} trajectories, {:.1} M trajectory-steps (prepared in {:.2} s)",
            integrator.name(),
            items.len() * prepared.realisations(),
            steps / 1e6,
            t.elapsed().as_secs_f64()
        );
        // The first GPU batch uploads the roads and builds the pipeline; time the later ones.
        let t = Instant::now();
        let g = gpu.evaluate(&prepared, &items).unwrap();
        println!(
            "gpu first batch (upload + pipeline): {:.3} s",
            t.elapsed().as_secs_f64()
        );
        let mut best_gpu = f64::INFINITY;
        for _ in 0..reps {
            let t = Instant::now();
            gpu.evaluate(&prepared, &items).unwrap();
            best_gpu = best_gpu.min(t.elapsed().as_secs_f64());
        }
        let stats = gpu.last_run().clone();
        if args.iter().any(|a| a == "--gpu-only") {
            println!(
                "gpu: {best_gpu:.3} s = {:.3e} trajectory-steps/s",
                steps / best_gpu
            );
            continue;
        }
        let mut cpu = CpuEvaluator::new(Precision::F32);
        let mut best_cpu = f64::INFINITY;
        let mut c = Vec::new();
        for _ in 0..reps.max(1) {
            let t = Instant::now();
            c = cpu.evaluate(&prepared, &items).unwrap();
            best_cpu = best_cpu.min(t.elapsed().as_secs_f64());
        }
        let c64 = CpuEvaluator::new(Precision::F64)
            .evaluate(&prepared, &items)
            .unwrap();
        println!(
            "gpu: {best_gpu:.3} s = {:.3e} trajectory-steps/s ({} sub-batches, {} dispatches, {} bytes uploaded, roads uploaded: {})",
            steps / best_gpu,
            stats.sub_batches,
            stats.dispatches,
            stats.bytes_uploaded,
            stats.road_uploaded
        );
        println!(
            "cpu f32: {best_cpu:.3} s = {:.3e} trajectory-steps/s",
            steps / best_cpu
        );
        println!(
            "max rel diff gpu vs cpu f32: J1 {:.2e}, J2 {:.2e}, travel_rms {:.2e}; vs cpu f64: J1 {:.2e}, J2 {:.2e}; failed gpu {} cpu {}",
            max_rel(&g, &c, |m| m.j1),
            max_rel(&g, &c, |m| m.j2),
            max_rel(&g, &c, |m| m.travel_rms),
            max_rel(&g, &c64, |m| m.j1),
            max_rel(&g, &c64, |m| m.j2),
            g.iter().filter(|m| m.failed).count(),
            c.iter().filter(|m| m.failed).count()
        );
    }
}
