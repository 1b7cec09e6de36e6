//! The GPU evaluator (wgpu): `shaders/vehicle.wgsl` integrates every trajectory of a batch at
//! once, one invocation per trajectory (the quarter car's, or the half car's two corners and
//! body), in f32, and the host turns the shader's sums into [`Metrics`] or [`HalfCarMetrics`]
//! with the same code as the CPU reference.
//!
//! [`GpuEvaluator::new`] takes a device (choosing one is `eval::select`'s business, or
//! [`request_device`] for a given adapter) and keeps what it builds for every later batch. One
//! file per job:
//! - `config`: the knobs ([`GpuConfig`]) and their bounds;
//! - `device`: opening a device, the adapter's facts and limits, the device's health;
//! - `pipelines`: the shader, written out and compiled once per vehicle, and its pipelines by
//!   vehicle, stepper and metric set;
//! - `buffers`: buffers that only grow, and the road-table and batch-layout caches;
//! - `plan`: road tables packed into pages, trajectories cut into sub-batches;
//! - `dispatch`: the chunked dispatch loop, K steps per dispatch, submissions that a signal
//!   stops between, the timers;
//! - `readback`: mapping, the step-counter check, the reduction to the vehicle's metrics;
//! - [`layout`]: the structs shared with the shader.

mod buffers;
mod config;
mod device;
mod dispatch;
pub mod layout;
mod pipelines;
mod plan;
mod readback;

pub use config::{
    Fault, GpuConfig, StepsPerDispatch, CPU_ADAPTER_STEPS, CPU_ADAPTER_SUB_BATCH, DISPATCH_BUDGET,
    MAX_STEPS_PER_DISPATCH,
};
pub use device::{describe, request_device};
pub use pipelines::{compile, source, SHADER};

use super::{Evaluator, Phases};
use crate::batch::{CornerDesigns, Item, MetricSet, Prepared};
use crate::error::{Error, Result};
use crate::model::{HalfCarDesign, HalfCarMetrics, Metrics, Vehicle};
use crate::sim::dispatch::StepperKind;
use crate::sim::kernel::{Alone, RigidBody, Shared};
use buffers::Buffers;
use device::{check_workgroup, workgroup_size, Gpu, Scopes};
use layout::BodyLayout;
use pipelines::Pipelines;
use std::time::Instant;

/// What the last batch did (for tests and benchmarks).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunStats {
    pub trajectories: usize,
    pub sub_batches: usize,
    pub dispatches: usize,
    /// K of the last sub-batch's dispatches after any probe.
    pub steps_per_dispatch: u32,
    pub road_pages: usize,
    /// Whether the road tables were uploaded for this batch (false: reused from the cache).
    pub road_uploaded: bool,
    /// Whether the plan and the trajectories were reused from the previous batch.
    pub layout_cached: bool,
    /// Bytes written to the GPU for this batch.
    pub bytes_uploaded: u64,
    /// Trajectories with a non-zero Kahan compensation word: a driver that folded the
    /// compensation away ((s + y) - s to y) would leave none.
    pub compensated: usize,
    pub phases: Phases,
}

/// Runs batches on one wgpu device. Built once, reused for every batch.
pub struct GpuEvaluator {
    gpu: Gpu,
    config: GpuConfig,
    /// The workgroup size in use: the configured one, or the adapter's default.
    workgroup: u32,
    pipelines: Pipelines,
    buffers: Buffers,
    /// Seconds per trajectory-step of the last dispatches (for [`StepsPerDispatch::Budget`]).
    pace: Option<f64>,
    stats: RunStats,
}

impl GpuEvaluator {
    /// Opens a device on `adapter` ([`request_device`]) and builds the evaluator on it.
    pub fn from_adapter(adapter: &wgpu::Adapter, config: GpuConfig) -> Result<Self> {
        let (device, queue) = request_device(adapter)?;
        Self::new(device, queue, adapter.get_info(), config)
    }

    /// Builds the evaluator on a device: compiles the shader (the real WGSL error text comes
    /// back in the error), creates the layouts and installs the device-loss and
    /// uncaptured-error handlers (which replace any the device had).
    pub fn new(
        device: wgpu::Device,
        queue: wgpu::Queue,
        info: wgpu::AdapterInfo,
        config: GpuConfig,
    ) -> Result<Self> {
        config.validate()?;
        let workgroup = workgroup_size(&config, &info);
        check_workgroup(&device.limits(), workgroup)?;
        let gpu = Gpu::new(device, queue, info);
        let scopes = Scopes::push(&gpu.device);
        let pipelines = Pipelines::new(&gpu.device)?;
        let buffers = Buffers::new(&gpu.device);
        if let Some(e) = scopes.pop() {
            return Err(Error::Gpu(format!("setting up the GPU evaluator: {e}")));
        }
        Ok(GpuEvaluator {
            gpu,
            config,
            workgroup,
            pipelines,
            buffers,
            pace: None,
            stats: RunStats::default(),
        })
    }

    pub fn config(&self) -> &GpuConfig {
        &self.config
    }

    /// Invocations per workgroup in use.
    pub fn workgroup(&self) -> u32 {
        self.workgroup
    }

    /// Changes the configuration; a new workgroup size rebuilds the pipelines, new binding
    /// limits re-upload the roads at the next batch.
    pub fn set_config(&mut self, config: GpuConfig) -> Result<()> {
        config.validate()?;
        let workgroup = workgroup_size(&config, &self.gpu.info);
        check_workgroup(&self.gpu.device.limits(), workgroup)?;
        if workgroup != self.workgroup {
            self.pipelines.clear();
        }
        self.config = config;
        self.workgroup = workgroup;
        Ok(())
    }

    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.gpu.info
    }

    pub fn device_handle(&self) -> &wgpu::Device {
        &self.gpu.device
    }

    /// What the last batch did.
    pub fn last_run(&self) -> &RunStats {
        &self.stats
    }

    /// A batch of `chassis`'s items, checked, run, and any GPU error caught; after a GPU error
    /// or a signal the buffers start afresh.
    fn batch<B: BodyLayout<N>, D: CornerDesigns<N>, const N: usize>(
        &mut self,
        prepared: &Prepared,
        items: &[Item<D>],
        set: MetricSet,
        chassis: Chassis<B, N>,
    ) -> Result<Vec<B::Metrics>> {
        prepared.check_items(items)?;
        plan::check_sizes(prepared)?;
        if items.is_empty() {
            self.stats = RunStats::default();
            return Ok(Vec::new());
        }
        self.gpu.check_health()?;
        let scopes = Scopes::push(&self.gpu.device);
        let result = self.run(prepared, items, set, &chassis);
        let caught = scopes.pop();
        let health = self.gpu.check_health();
        let result = match (caught, health) {
            (Some(e), _) => Err(Error::Gpu(e)),
            (None, Err(e)) => Err(e),
            (None, Ok(())) => result,
        };
        if matches!(result, Err(Error::Gpu(_) | Error::Interrupted { .. })) {
            // Whatever state the buffers are in (a read-back mapped or pending), start afresh
            // next time.
            self.buffers.clear();
        }
        // The submissions look for a signal between them; one during the read-back stops the
        // work after it.
        crate::signal::check()?;
        result
    }

    /// One batch: roads and layout (both cached), the vehicle, then the integration.
    fn run<B: BodyLayout<N>, D: CornerDesigns<N>, const N: usize>(
        &mut self,
        prepared: &Prepared,
        items: &[Item<D>],
        set: MetricSet,
        chassis: &Chassis<B, N>,
    ) -> Result<Vec<B::Metrics>> {
        let sc = &prepared.scenario;
        self.stats = RunStats::default();
        // The same stepper as the CPU evaluator's.
        let kind = StepperKind::of(sc.model, &sc.damper, sc.integrator);
        let vehicle = sc.vehicle.kind();
        let pipeline = (self.pipelines).get(&self.gpu.device, vehicle, kind, set, self.workgroup);
        let t = Instant::now();
        let limit = self.gpu.binding_bytes(self.config.max_binding_bytes);
        self.stats.road_uploaded =
            self.buffers
                .ensure_roads(&self.gpu, prepared, limit, &mut self.stats)?;
        let body = chassis.body.bytes();
        (self.buffers).write_vehicle(&self.gpu, &chassis.shared, body, &mut self.stats);
        self.stats.phases.upload_s = t.elapsed().as_secs_f64();
        let max = self.sub_batch_limit(vehicle, items.len() * prepared.realisations());
        let interleave = self.gpu.cpu_adapter().then_some(self.workgroup as usize);
        self.stats.layout_cached = self.buffers.ensure_layout(
            &self.gpu,
            prepared,
            items,
            max,
            interleave,
            &mut self.stats,
        );
        let batch = self
            .buffers
            .batch
            .take()
            .expect("the layout was just ensured");
        let job = Job {
            prepared,
            items: items.len(),
            set,
            chassis,
        };
        let result = self.integrate(&job, &batch.subs, pipeline);
        self.buffers.batch = Some(batch);
        self.stats.road_pages = self.buffers.roads.as_ref().map_or(0, |c| c.pages.len());
        result
    }
}

/// What a batch needs of its vehicle: the body that joins its corners (and measures them, as
/// on the CPU) and each corner's shared parameters, in the kernel's f32.
pub(super) struct Chassis<B, const N: usize> {
    pub body: B,
    pub shared: [Shared<f32>; N],
}

/// A batch as the dispatch loop and the read-back see it: its Prepared, its count of items, the
/// metrics it computes and its vehicle.
pub(super) struct Job<'a, B, const N: usize> {
    pub prepared: &'a Prepared,
    pub items: usize,
    pub set: MetricSet,
    pub chassis: &'a Chassis<B, N>,
}

impl Evaluator for GpuEvaluator {
    fn backend(&self) -> crate::eval::Backend {
        crate::eval::Backend::Gpu
    }

    fn device(&self) -> String {
        describe(&self.gpu.info)
    }

    fn evaluate_set(
        &mut self,
        prepared: &Prepared,
        items: &[Item],
        set: MetricSet,
    ) -> Result<Vec<Metrics>> {
        let sc = &prepared.scenario;
        let Vehicle::QuarterCar(car) = &sc.vehicle else {
            return Err(prepared.check_items(items).unwrap_err());
        };
        let shared = [Shared::new(car, &sc.damper)];
        self.batch(
            prepared,
            items,
            set,
            Chassis {
                body: Alone,
                shared,
            },
        )
    }

    fn evaluate_half_car(
        &mut self,
        prepared: &Prepared,
        items: &[Item<HalfCarDesign>],
        set: MetricSet,
    ) -> Result<Vec<HalfCarMetrics>> {
        let sc = &prepared.scenario;
        let Vehicle::HalfCar(car) = &sc.vehicle else {
            return Err(prepared.check_items(items).unwrap_err());
        };
        let chassis = Chassis {
            body: RigidBody::new(car),
            shared: Shared::half_car(car, &sc.damper),
        };
        self.batch(prepared, items, set, chassis)
    }

    fn phases(&self) -> Option<Phases> {
        Some(self.stats.phases)
    }
}
