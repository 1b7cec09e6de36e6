//! The CPU reference evaluator: the kernel of `sim` over blocks of one pack of trajectories at
//! one speed, on the widest vector units the CPU has (chosen at run time), in parallel (rayon)
//! over blocks. It is the reference that validates the GPU and the fallback wherever no adapter
//! exists.

use super::Evaluator;
use crate::batch::{CornerDesigns, Item, MetricSet, Prepared};
use crate::error::{Error, Result};
use crate::model::{
    BoucWen, Design, HalfCar, HalfCarDesign, HalfCarMetrics, Metrics, QuarterCar, Vehicle,
};
use crate::sim::block::{Grid, Measure};
use crate::sim::dispatch::{StepperKind, WithStepper};
use crate::sim::kernel::{Alone, Lane, RigidBody, Shared, Stepper};
#[cfg(not(target_arch = "x86_64"))]
use crate::sim::simd::Lanes;
use crate::sim::simd::Pack;
use crate::sim::{Precision, Real};
use rayon::prelude::*;

/// Runs batches on the CPU in the chosen precision, on the widest vector units it has.
#[derive(Clone, Copy, Debug)]
pub struct CpuEvaluator {
    precision: Precision,
    units: VectorUnits,
}

impl CpuEvaluator {
    pub fn new(precision: Precision) -> Self {
        CpuEvaluator {
            precision,
            units: VectorUnits::detect(),
        }
    }

    /// On chosen vector units (to compare them); an error if this CPU lacks them.
    pub fn with_units(precision: Precision, units: VectorUnits) -> Result<Self> {
        if !units.available() {
            return Err(Error::invalid(
                "vector units",
                units.name(),
                &format!("this CPU has at most {}", VectorUnits::detect().name()),
            ));
        }
        Ok(CpuEvaluator { precision, units })
    }
}

/// The vector units the CPU path runs on, widest first, detected at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VectorUnits {
    /// 512-bit registers (x86-64 AVX-512F and DQ, with AVX2 and FMA).
    Avx512,
    /// 256-bit registers (x86-64 AVX2 + FMA).
    Avx2,
    /// No vector units: one trajectory a block on x86-64, plain arrays elsewhere (NEON on
    /// aarch64).
    Portable,
}

impl VectorUnits {
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::arch::is_x86_feature_detected!("fma");
            let avx2 = std::arch::is_x86_feature_detected!("avx2");
            let avx512 = std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512dq");
            // An AVX-512 CPU runs the blocks without an AVX-512 copy on AVX2.
            if fma && avx2 && avx512 {
                return VectorUnits::Avx512;
            }
            if fma && avx2 {
                return VectorUnits::Avx2;
            }
        }
        VectorUnits::Portable
    }

    /// Every kind, widest first.
    pub const ALL: [VectorUnits; 3] = [
        VectorUnits::Avx512,
        VectorUnits::Avx2,
        VectorUnits::Portable,
    ];

    /// Whether this CPU has them.
    pub fn available(self) -> bool {
        let widest = VectorUnits::detect();
        let rank = |u: VectorUnits| VectorUnits::ALL.iter().position(|&a| a == u);
        rank(self) >= rank(widest)
    }

    pub fn name(self) -> &'static str {
        match self {
            VectorUnits::Avx512 => "AVX-512",
            VectorUnits::Avx2 => "AVX2",
            VectorUnits::Portable => "portable",
        }
    }
}

impl Evaluator for CpuEvaluator {
    fn backend(&self) -> super::Backend {
        super::Backend::Cpu
    }

    fn device(&self) -> String {
        format!(
            "CPU, {} threads, {}",
            rayon::current_num_threads(),
            self.units.name()
        )
    }

    fn evaluate_set(
        &mut self,
        prepared: &Prepared,
        items: &[Item],
        set: MetricSet,
    ) -> Result<Vec<Metrics>> {
        let car = prepared.scenario.quarter_car()?;
        self.batch(prepared, items, set, QuarterChassis(car))
    }

    fn evaluate_half_car(
        &mut self,
        prepared: &Prepared,
        items: &[Item<HalfCarDesign>],
        set: MetricSet,
    ) -> Result<Vec<HalfCarMetrics>> {
        let Vehicle::HalfCar(car) = &prepared.scenario.vehicle else {
            return Err(prepared.check_items(items).unwrap_err());
        };
        self.batch(prepared, items, set, HalfChassis(car))
    }
}

impl CpuEvaluator {
    /// A batch of `chassis`'s items on its stepper.
    fn batch<C: Chassis<N>, const N: usize>(
        &self,
        prepared: &Prepared,
        items: &[Item<C::Design>],
        set: MetricSet,
        chassis: C,
    ) -> Result<Vec<<C::Body<f64> as Measure<f64, N>>::Metrics>>
    where
        C::Body<f32>: Measure<f32, N, Metrics = <C::Body<f64> as Measure<f64, N>>::Metrics>,
    {
        prepared.check_items(items)?;
        let sc = &prepared.scenario;
        let kind = StepperKind::of(sc.model, &sc.damper, sc.integrator);
        let metrics = kind.with(Batch {
            units: self.units,
            precision: self.precision,
            prepared,
            items,
            set,
            chassis,
        });
        crate::signal::check()?;
        Ok(metrics)
    }
}

/// What the CPU needs of a vehicle: its designs, and its body and corners' shared parameters in
/// each precision.
pub trait Chassis<const N: usize>: Copy + Send + Sync {
    type Design: CornerDesigns<N>;
    type Body<T: Real>: Measure<T, N> + Wide;
    fn body<T: Real>(&self) -> Self::Body<T>;
    fn shared<T: Real>(&self, damper: &BoucWen) -> [Shared<T>; N];
}

/// Which vector-unit copies of a body's blocks are compiled (README, "Build cost"): every one
/// of the quarter car's; of the half car's only the hot path's, AVX2 in f32 of the default
/// integrator (exact-w) with β = γ, the paper's damper and Spencer's, each copy being twice a
/// quarter car's. The half car's others (classic RK4, f64) run the fallback.
pub trait Wide {
    const EVERY_COPY: bool;
}

impl Wide for Alone {
    const EVERY_COPY: bool = true;
}

impl<T> Wide for RigidBody<T> {
    const EVERY_COPY: bool = false;
}

/// The quarter car: one corner, its own body.
#[derive(Clone, Copy)]
struct QuarterChassis<'a>(&'a QuarterCar);

impl Chassis<1> for QuarterChassis<'_> {
    type Design = Design;
    type Body<T: Real> = Alone;
    fn body<T: Real>(&self) -> Alone {
        Alone
    }
    fn shared<T: Real>(&self, damper: &BoucWen) -> [Shared<T>; 1] {
        [Shared::new(self.0, damper)]
    }
}

/// The half car: two corners on one rigid body.
#[derive(Clone, Copy)]
struct HalfChassis<'a>(&'a HalfCar);

impl Chassis<2> for HalfChassis<'_> {
    type Design = HalfCarDesign;
    type Body<T: Real> = RigidBody<T>;
    fn body<T: Real>(&self) -> RigidBody<T> {
        RigidBody::new(self.0)
    }
    fn shared<T: Real>(&self, damper: &BoucWen) -> [Shared<T>; 2] {
        Shared::half_car(self.0, damper)
    }
}

/// One batch on the CPU, generic over its stepper.
struct Batch<'a, C: Chassis<N>, const N: usize> {
    units: VectorUnits,
    precision: Precision,
    prepared: &'a Prepared,
    items: &'a [Item<C::Design>],
    set: MetricSet,
    chassis: C,
}

impl<C: Chassis<N>, const N: usize> WithStepper for Batch<'_, C, N>
where
    C::Body<f32>: Measure<f32, N, Metrics = <C::Body<f64> as Measure<f64, N>>::Metrics>,
{
    type Output = Vec<<C::Body<f64> as Measure<f64, N>>::Metrics>;

    /// Picks the block for the precision and the vector units: two registers' worth of lanes
    /// on x86-64 (see `sim::simd`; four on AVX-512 for steppers with long dependency chains,
    /// with two for remainders), the fallback ([`VectorUnits::Portable`]) without them.
    fn run<S: Stepper>(self, stepper: S) -> Self::Output {
        let (p, items, set, u) = (self.prepared, self.items, self.set, self.units);
        let damper = &p.scenario.damper;
        match self.precision {
            Precision::F32 => {
                let car = (self.chassis.body::<f32>(), self.chassis.shared(damper));
                run(p, items, stepper, car, set, f32_block(u))
            }
            Precision::F64 => {
                let car = (self.chassis.body::<f64>(), self.chassis.shared(damper));
                run(p, items, stepper, car, set, f64_block(u))
            }
        }
    }
}

/// A block of one pack type: `integrate_block` compiled for the vector units it needs.
type BlockFn<S, B, T, const N: usize> = fn(
    S,
    &B,
    &[Shared<T>; N],
    &[[Lane<T>; N]],
    &[[&[f64]; N]],
    &Grid,
    MetricSet,
) -> Vec<<B as Measure<T, N>>::Metrics>;

/// The blocks a batch runs on: `wide` of its lane count, and where that is four registers'
/// worth a `narrow` one of two for a speed's last few trajectories, so that a remainder of 16
/// does not fill a block of 64 with copies (W1 exact-w: 400 trajectories a speed, 6 blocks of
/// 64 and 16 left: +7 % measured).
struct Blocks<S, B: Measure<T, N>, T: Real, const N: usize> {
    wide: (usize, BlockFn<S, B, T, N>),
    narrow: Option<(usize, BlockFn<S, B, T, N>)>,
}

/// Which blocks get a vector-unit copy: a copy of the kernel per stepper and pack type is what
/// the build costs (README, "Build cost"), so only the hot ones have one ([`Wide`]): AVX-512 for
/// the quarter car's f32 (the default), not the rare steppers (`Stepper::RARE`), which run their
/// AVX2 copy on an AVX-512 CPU.
macro_rules! block_for_units {
    ($name:ident, $t:ty, $hot:expr, $avx512:ty, $avx2:ty, $avx2_module:ident, $portable:ty, $plain:ident, $plain_half_car:ident) => {
        fn $name<S: Stepper, B: Measure<$t, N> + Wide, const N: usize>(
            units: VectorUnits,
        ) -> Blocks<S, B, $t, N> {
            let one = |wide| Blocks { wide, narrow: None };
            // Each condition is a constant of the instance before the run-time one, so that the
            // copies an instance never runs are not compiled. The library's own unit tests run
            // the fallback blocks: the vector-unit copies are compiled once, into the library
            // that the binary, the integration tests (tests/suite/vector_units.rs compares every
            // unit) and the Python extension link.
            #[cfg(all(target_arch = "x86_64", not(test)))]
            {
                if $hot && B::EVERY_COPY && !S::RARE && units == VectorUnits::Avx512 {
                    let two: (usize, BlockFn<S, B, $t, N>) = (
                        <Two<$avx512>>::LANES,
                        |st, body, sh, lanes, roads, grid, set| {
                            // SAFETY: `detect` found AVX-512F, AVX-512DQ, AVX2 and FMA.
                            unsafe {
                                x86::avx512::block::<Two<$avx512>, S, B, N>(
                                    st, body, sh, lanes, roads, grid, set,
                                )
                            }
                        },
                    );
                    // 32 registers: room for four interleaved sets where the chains are long.
                    if S::LONG_CHAINS {
                        return Blocks {
                            wide: (
                                <Two<Two<$avx512>>>::LANES,
                                |st, body, sh, lanes, roads, grid, set| {
                                    // SAFETY: as above.
                                    unsafe {
                                        x86::avx512::block::<Two<Two<$avx512>>, S, B, N>(
                                            st, body, sh, lanes, roads, grid, set,
                                        )
                                    }
                                },
                            ),
                            narrow: Some(two),
                        };
                    }
                    return one(two);
                }
                if !B::EVERY_COPY
                    && $hot
                    && S::EXACT_W
                    && !S::RARE
                    && units != VectorUnits::Portable
                {
                    return one((
                        <Two<$avx2>>::LANES,
                        |st, body, sh, lanes, roads, grid, set| {
                            // SAFETY: `detect` found AVX2 and FMA on this CPU.
                            unsafe {
                                x86::avx2_half_car::block::<Two<$avx2>, S, B, N>(
                                    st, body, sh, lanes, roads, grid, set,
                                )
                            }
                        },
                    ));
                }
                if B::EVERY_COPY && units != VectorUnits::Portable {
                    return one((
                        <Two<$avx2>>::LANES,
                        |st, body, sh, lanes, roads, grid, set| {
                            // SAFETY: `detect` found AVX2 and FMA on this CPU.
                            unsafe {
                                x86::$avx2_module::block::<Two<$avx2>, S, B, N>(
                                    st, body, sh, lanes, roads, grid, set,
                                )
                            }
                        },
                    ));
                }
            }
            let _ = units;
            match B::EVERY_COPY {
                true => one((
                    <$portable>::LANES,
                    |st, body, sh, lanes, roads, grid, set| {
                        plain::$plain::block::<$portable, S, B, N>(
                            st, body, sh, lanes, roads, grid, set,
                        )
                    },
                )),
                false => one((
                    <$portable>::LANES,
                    |st, body, sh, lanes, roads, grid, set| {
                        plain::$plain_half_car::block::<$portable, S, B, N>(
                            st, body, sh, lanes, roads, grid, set,
                        )
                    },
                )),
            }
        }
    };
}

#[cfg(all(target_arch = "x86_64", not(test)))]
use crate::sim::simd::{F32x16, F32x8, F64x4, F64x8, Two};
#[cfg(not(target_arch = "x86_64"))]
type F32x16 = Lanes<f32, 8>;
#[cfg(not(target_arch = "x86_64"))]
type F32x8 = Lanes<f32, 8>;
#[cfg(not(target_arch = "x86_64"))]
type F64x8 = Lanes<f64, 4>;
#[cfg(not(target_arch = "x86_64"))]
type F64x4 = Lanes<f64, 4>;

/// The fallback without vector units: on x86-64 (a CPU without AVX2 and FMA, rare since 2013)
/// one trajectory a block, which keeps its copies of the kernel small (plain arrays of 8 cost
/// a kernel edit's rebuild 50 s); elsewhere (aarch64's NEON, say) plain arrays, which LLVM
/// vectorises.
#[cfg(target_arch = "x86_64")]
type Plain32 = f32;
#[cfg(target_arch = "x86_64")]
type Plain64 = f64;
#[cfg(not(target_arch = "x86_64"))]
type Plain32 = Lanes<f32, 8>;
#[cfg(not(target_arch = "x86_64"))]
type Plain64 = Lanes<f64, 4>;

block_for_units!(
    f32_block,
    f32,
    true,
    F32x16,
    F32x8,
    avx2_f32,
    Plain32,
    quarter_car_f32,
    half_car_f32
);
block_for_units!(
    f64_block,
    f64,
    false,
    F64x8,
    F64x4,
    avx2_f64,
    Plain64,
    quarter_car_f64,
    half_car_f64
);

/// The fallback's blocks, one module per vehicle and precision, so that their copies land in
/// codegen units of their own (see `x86`).
mod plain {
    macro_rules! plain_block {
        ($unit:ident) => {
            pub mod $unit {
                use crate::batch::MetricSet;
                use crate::sim::block::{integrate_block, Grid, Measure};
                use crate::sim::kernel::{Lane, Shared, Stepper};
                use crate::sim::simd::Pack;

                pub fn block<P: Pack, S: Stepper, B: Measure<P::Scalar, N>, const N: usize>(
                    stepper: S,
                    body: &B,
                    sh: &[Shared<P::Scalar>; N],
                    lanes: &[[Lane<P::Scalar>; N]],
                    roads: &[[&[f64]; N]],
                    grid: &Grid,
                    set: MetricSet,
                ) -> Vec<B::Metrics> {
                    integrate_block::<P, S, B, N>(stepper, body, sh, lanes, roads, grid, set)
                }
            }
        };
    }
    plain_block!(quarter_car_f32);
    plain_block!(quarter_car_f64);
    plain_block!(half_car_f32);
    plain_block!(half_car_f64);
}

/// The blocks compiled for a vector unit. Each unit and precision (and the half car's hot path)
/// has a module of its own because rustc puts a generic function's copies in the codegen unit of
/// the module defining it: with one module, all 21 vector-unit copies were one unit, which LLVM
/// compiled on one core for half of a kernel edit's rebuild (README, "Build cost").
#[cfg(all(target_arch = "x86_64", not(test)))]
mod x86 {
    macro_rules! target_block {
        ($unit:ident, $features:literal) => {
            pub mod $unit {
                use crate::batch::MetricSet;
                use crate::sim::block::{integrate_block, Grid, Measure};
                use crate::sim::kernel::{Lane, Shared, Stepper};
                use crate::sim::simd::Pack;

                /// # Safety
                #[doc = concat!("The CPU must have ", $features, ".")]
                #[target_feature(enable = $features)]
                pub unsafe fn block<
                    P: Pack,
                    S: Stepper,
                    B: Measure<P::Scalar, N>,
                    const N: usize,
                >(
                    stepper: S,
                    body: &B,
                    sh: &[Shared<P::Scalar>; N],
                    lanes: &[[Lane<P::Scalar>; N]],
                    roads: &[[&[f64]; N]],
                    grid: &Grid,
                    set: MetricSet,
                ) -> Vec<B::Metrics> {
                    integrate_block::<P, S, B, N>(stepper, body, sh, lanes, roads, grid, set)
                }
            }
        };
    }
    target_block!(avx512, "avx512f,avx512dq,avx2,fma");
    target_block!(avx2_f32, "avx2,fma");
    target_block!(avx2_f64, "avx2,fma");
    target_block!(avx2_half_car, "avx2,fma");
}

/// One block of work: up to one pack of (item, road) trajectories at one speed, on the wide
/// block or the narrow one.
struct Task {
    speed: usize,
    narrow: bool,
    trajectories: Vec<(usize, usize)>,
}

/// Groups the trajectories by speed (one grid per block) into blocks of `lanes`: first full
/// blocks that share one road (one road read per step), then the remainders of all roads
/// together, road-major, the last of them in blocks of `narrow` lanes where it fits in one;
/// longest runs first so the threads finish together.
fn tasks<D>(
    prepared: &Prepared,
    items: &[Item<D>],
    lanes: usize,
    narrow: Option<usize>,
) -> Vec<Task> {
    let mut out = Vec::new();
    for speed in 0..prepared.grids.len() {
        let at_speed: Vec<usize> = (0..items.len())
            .filter(|&i| items[i].speed == speed)
            .collect();
        let full = at_speed.len() / lanes * lanes;
        let roads = 0..prepared.realisations();
        for road in roads.clone() {
            for chunk in at_speed[..full].chunks(lanes) {
                out.push(Task {
                    speed,
                    narrow: false,
                    trajectories: chunk.iter().map(|&i| (i, road)).collect(),
                });
            }
        }
        let rest: Vec<(usize, usize)> = roads
            .flat_map(|road| at_speed[full..].iter().map(move |&i| (i, road)))
            .collect();
        for chunk in rest.chunks(lanes) {
            let narrow = narrow.is_some_and(|n| chunk.len() <= n);
            out.push(Task {
                speed,
                narrow,
                trajectories: chunk.to_vec(),
            });
        }
    }
    out.sort_by_key(|t| std::cmp::Reverse(prepared.grids[t.speed].total_steps()));
    out
}

fn run<S: Stepper, B: Measure<T, N>, T: Real, D: CornerDesigns<N>, const N: usize>(
    prepared: &Prepared,
    items: &[Item<D>],
    stepper: S,
    (body, shared): (B, [Shared<T>; N]),
    set: MetricSet,
    blocks: Blocks<S, B, T, N>,
) -> Vec<B::Metrics> {
    let sc = &prepared.scenario;
    let roads = prepared.realisations();
    let narrow_lanes = blocks.narrow.map(|(n, _)| n);
    let results: Vec<(Task, Vec<B::Metrics>)> = tasks(prepared, items, blocks.wide.0, narrow_lanes)
        .into_par_iter()
        .map(|task| {
            // Asked to stop: the blocks left are skipped, and the batch is not returned.
            if crate::signal::raised() {
                return (task, Vec::new());
            }
            let (lanes, block) = match (task.narrow, blocks.narrow) {
                (true, Some(narrow)) => narrow,
                _ => blocks.wide,
            };
            // A partial block repeats its last trajectory; the copies are discarded.
            let pick = |l: usize| task.trajectories[l.min(task.trajectories.len() - 1)];
            let designs: Vec<[Lane<T>; N]> = (0..lanes)
                .map(|l| {
                    let corners = items[pick(l).0].design.corners();
                    std::array::from_fn(|c| Lane::new(sc.model, &sc.damper, &corners[c]))
                })
                .collect();
            let lane_roads: Vec<[&[f64]; N]> = (0..lanes)
                .map(|l| {
                    std::array::from_fn(|c| {
                        prepared.corner_samples(c)[task.speed][pick(l).1].as_slice()
                    })
                })
                .collect();
            let grid = &prepared.grids[task.speed];
            let m = block(stepper, &body, &shared, &designs, &lane_roads, grid, set);
            (task, m)
        })
        .collect();
    if crate::signal::raised() {
        return Vec::new();
    }
    let mut out = vec![B::Metrics::default(); items.len() * roads];
    for (task, m) in results {
        for (l, &(i, road)) in task.trajectories.iter().enumerate() {
            out[i * roads + road] = m[l];
        }
    }
    out
}
