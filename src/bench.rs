//! Throughput workloads: the batches `suspgpu bench` and `cargo bench` time.

use crate::batch::{check_results, check_results_of, Item, Prepared, Scenario};
use crate::error::{Error, Result};
use crate::eval::cpu::VectorUnits;
use crate::model::road::{Harmonics, PsdConvention};
use crate::model::{
    BoucWen, Design, HalfCar, HalfCarDesign, HalfCarMetrics, Model, QuarterCar, RoadClass, RoadPsd,
    RoadSet, Vehicle,
};
use crate::sim::{Integrator, Precision};
use std::sync::Arc;

/// Floating-point operations of one MR right-hand-side evaluation (PERF_NOTES: 28) and of one
/// classic RK4 step (4 evaluations + stage combinations: about 194). The exact-w step adds five
/// w updates of about 30 operations each (a tanh counted as 15) and drops the four ẇ rates.
pub const FLOPS_PER_STEP_RK4: f64 = 194.0;
pub const FLOPS_PER_STEP_EXACT_W: f64 = 194.0 - 4.0 * 8.0 + 5.0 * 30.0;

/// Largest `scale`: the per-road metrics of 350 items × 8 × scale roads (72 B each) stay
/// within [`crate::batch::RESULT_MEMORY`]; the road tables are prepared in chunks.
pub const MAX_SCALE: usize = 10_000;

/// W1 prepared whole (its tables must fit [`Scenario::prepare`]'s limit): see [`w1_scenario`].
pub fn w1(scale: usize, integrator: Integrator, dt: f64) -> Result<(Prepared, Vec<Item>)> {
    let (scenario, items) = w1_scenario(scale, integrator, dt)?;
    Ok((scenario.prepare()?, items))
}

/// W1, the benchmark workload: MR model, 50 values of k_s linearly spaced 5 000 to 40 000 N/m,
/// speeds 10, 15, ..., 40 m/s, 8 × `scale` realisations (seed 1) of the paper's class A road,
/// 100 m. With classic RK4 at dt = 1e-4 s and scale 1: 2 800 trajectories, 137.4 M steps.
pub fn w1_scenario(scale: usize, integrator: Integrator, dt: f64) -> Result<(Scenario, Vec<Item>)> {
    if scale == 0 || scale > MAX_SCALE {
        return Err(Error::invalid(
            "scale",
            scale,
            &format!(
                "must be between 1 and {MAX_SCALE} (the per-road metrics of 350 items × 8 × scale roads within the limit)"
            ),
        ));
    }
    let psd = RoadPsd::new(PsdConvention::Paper, RoadClass::A);
    let roads = Arc::new(RoadSet::random(&psd, &Harmonics::default(), 8 * scale, 1)?);
    let speeds: Vec<f64> = (0..7).map(|i| 10.0 + 5.0 * i as f64).collect();
    let scenario = Scenario {
        model: Model::Mr,
        vehicle: Vehicle::QuarterCar(QuarterCar::default()),
        damper: BoucWen::default(),
        speeds,
        roads,
        length: 100.0,
        warmup: 0.0,
        integrator,
        dt_max: dt,
        road_scale: Vec::new(),
    };
    let items: Vec<Item> = (0..7)
        .flat_map(|speed| {
            (0..50).map(move |k| Item {
                design: Design::default().with_ks(5_000.0 + 35_000.0 * k as f64 / 49.0),
                speed,
            })
        })
        .collect();
    check_results(items.len(), 8 * scale, 1, "W1")?;
    Ok((scenario, items))
}

/// W1's half-car analogue: W1's 50 stiffnesses (the same at both axles), speeds, roads and
/// length on MODEL.md §9's default half car, the paper's MR damper at each axle: 2 800 half
/// cars, each twice a quarter car's states.
pub fn w1_half_car_scenario(
    scale: usize,
    integrator: Integrator,
    dt: f64,
) -> Result<(Scenario, Vec<Item<HalfCarDesign>>)> {
    let (scenario, items) = w1_scenario(scale, integrator, dt)?;
    let items: Vec<_> = items
        .into_iter()
        .map(|it| Item {
            design: HalfCarDesign {
                axles: [it.design; 2],
            },
            speed: it.speed,
        })
        .collect();
    check_results_of::<HalfCarMetrics>(items.len(), scenario.roads.len(), 1, "W1 half car")?;
    let scenario = Scenario {
        vehicle: Vehicle::HalfCar(HalfCar::default()),
        ..scenario
    };
    Ok((scenario, items))
}

/// Nominal peak of the CPU path, GFLOP/s: threads × lanes per vector register × 2 (an FMA is
/// two operations) × 2 FMA units per core × the clock `/proc/cpuinfo` reports. None where the
/// clock or the vector width is unknown. Nominal only: turbo, AVX-512 clock reduction and the
/// share of operations that can fuse (about half in this kernel, so about 72 % of this is the
/// real bound: PERF_NOTES) are not in it.
pub fn cpu_peak_gflops(units: VectorUnits, precision: Precision, threads: usize) -> Option<f64> {
    let bits = match units {
        VectorUnits::Avx512 => 512.0,
        VectorUnits::Avx2 => 256.0,
        VectorUnits::Portable => return None,
    };
    let lanes = bits
        / match precision {
            Precision::F32 => 32.0,
            Precision::F64 => 64.0,
        };
    let ghz = cpu_ghz()?;
    Some(threads as f64 * lanes * 2.0 * 2.0 * ghz)
}

/// The first "cpu MHz" of /proc/cpuinfo, in GHz.
fn cpu_ghz() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("cpu MHz"))?;
    let mhz: f64 = line.split(':').nth(1)?.trim().parse().ok()?;
    (mhz > 0.0).then_some(mhz / 1000.0)
}
