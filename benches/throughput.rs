//! Throughput of the evaluators on W1 (trajectory-steps per second). `SUSPGPU_BENCH_SCALE`
//! multiplies the realisations (default 1); the GPU case runs when an adapter exists.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use suspgpu::bench::w1;
use suspgpu::eval::cpu::CpuEvaluator;
use suspgpu::eval::select::{open, Backend};
use suspgpu::eval::Evaluator;
use suspgpu::sim::{Integrator, Precision};

fn scale() -> usize {
    std::env::var("SUSPGPU_BENCH_SCALE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1)
}

fn w1_throughput(c: &mut Criterion) {
    let mut group = c.benchmark_group("w1");
    group.sample_size(10);
    for (integrator, dt) in [(Integrator::Rk4, 1e-4), (Integrator::ExactW, 1e-3)] {
        let (prepared, items) = w1(scale(), integrator, dt).expect("W1 builds");
        group.throughput(Throughput::Elements(prepared.trajectory_steps(&items)));
        let mut evaluators: Vec<(String, Box<dyn Evaluator>)> = vec![
            (
                "cpu-f32".into(),
                Box::new(CpuEvaluator::new(Precision::F32)),
            ),
            (
                "cpu-f64".into(),
                Box::new(CpuEvaluator::new(Precision::F64)),
            ),
        ];
        if let Ok((gpu, _)) = open(Backend::Gpu, None, Precision::F32) {
            evaluators.push(("gpu".into(), gpu));
        }
        for (name, mut e) in evaluators {
            group.bench_function(format!("{}-{name}", integrator.name()), |b| {
                b.iter(|| e.evaluate(&prepared, &items).expect("W1 runs"))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, w1_throughput);
criterion_main!(benches);
