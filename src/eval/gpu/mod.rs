//! The GPU evaluator (wgpu): `shaders/quarter_car.wgsl` integrates every trajectory of a batch
//! at once, one invocation per trajectory, in f32, and the host turns the shader's sums into
//! [`Metrics`] with the same code as the CPU reference.
//!
//! - The code takes a device: [`GpuEvaluator::new`] gets a `wgpu::Device` and `wgpu::Queue`
//!   (choosing one is `eval::select`'s business, or [`request_device`] for a given adapter).
//!   Module, pipelines, buffers and the road tables live in the evaluator and are reused by
//!   every batch; buffers only grow.
//! - Chunked integration: each dispatch advances every trajectory by at most K steps (K below
//!   llvmpipe's silent loop cut at 65 535), many dispatches per submit. On a hardware adapter K
//!   comes from a time budget per dispatch (drivers reset a device whose dispatch runs for
//!   seconds) and the measured time of the previous dispatches; on lavapipe it is fixed. A
//!   per-trajectory step counter is checked on the host: a short count is an [`Error::Gpu`].
//! - Each sub-batch is its own submission with its own buffers: the host reads back and reduces
//!   one (metrics in parallel) while the GPU integrates the next. A large batch on a hardware
//!   adapter is split in two for that overlap.
//! - The batch layout (the plan and the uploaded trajectories) is kept while the Prepared, the
//!   items and the limits are unchanged: a repeated batch uploads nothing.
//! - Host phase timers, and GPU timestamps where the adapter has `TIMESTAMP_QUERY`, time every
//!   batch ([`Phases`]).
//! - The road tables (f32) are uploaded once per [`Prepared`] and cached, keyed by the
//!   Prepared's unique id (its tables never change after `prepare`) and the page limit they were
//!   packed for (`plan::RoadKey`): the GA's repeated batches upload only the per-item parameters.
//! - A batch larger than one binding or one dispatch is split into sub-batches; road tables are
//!   packed into pages of at most one binding each, and a sub-batch reads one page.
//! - Validation errors, out-of-memory and device loss become [`Error::Gpu`], never numbers.

pub mod layout;
mod plan;

use super::{Evaluator, Phases};
use crate::batch::{Item, MetricSet, Prepared};
use crate::error::{Error, Result};
use crate::model::{ControlLaw, Metrics};
use crate::sim::dispatch::StepperKind;
use crate::sim::kernel;
use plan::{RoadKey, RoadLayout, SubBatch};
use rayon::prelude::*;
use std::collections::HashMap;
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// The shader source (WGSL).
pub const SHADER: &str = include_str!("../../../shaders/quarter_car.wgsl");

/// Most steps one dispatch may do: below llvmpipe's cut of every shader loop at 65 535
/// iterations (llvmpipe ends a longer loop early without an error; the host's step counters
/// catch it, see the shader's header).
pub const MAX_STEPS_PER_DISPATCH: u32 = 65_000;

/// Steps per dispatch on a CPU adapter: on lavapipe every K from 1 000 to 65 000 is within
/// noise (W1 needs 10 dispatches at 10 000) and waiting between dispatches costs 10-20 %.
pub const CPU_ADAPTER_STEPS: u32 = 10_000;

/// Time one dispatch should take on a hardware adapter: drivers reset a device whose dispatch
/// runs for 1-2 s (Windows TDR: 2 s), and a tenth of that leaves room for a tenfold misestimate
/// while the ~10 µs a dispatch costs stays 1e-4 of it.
pub const DISPATCH_BUDGET: Duration = Duration::from_millis(100);

/// Trajectory-steps of the first dispatch before anything was measured: 10 ms at 1e9
/// trajectory-steps/s, far below what any hardware adapter does.
const PROBE_TRAJECTORY_STEPS: f64 = 1e7;

/// A hardware batch is split in two sub-batches (for the overlap of read-back and integration)
/// when each half has at least this many trajectories: about what a large GPU keeps resident
/// (an H100: 132 SMs × 2 048 invocations), so each half still fills it.
const OVERLAP_HALF: usize = 1 << 18;

/// Most bytes staged for upload before the host waits for the GPU to take them: wgpu keeps
/// each `write_buffer`'s staging copy until its submission is done, and the roads of a 10⁶
/// trajectory batch are gigabytes.
const UPLOAD_STAGE: usize = 256 << 20;

/// Bytes per trajectory in the `Track` buffer.
const TRACK_BYTES: u64 = std::mem::size_of::<layout::Track>() as u64;
/// Bytes per trajectory in the `Trajectory` buffer.
const TRAJECTORY_BYTES: u64 = std::mem::size_of::<layout::Trajectory>() as u64;
/// Bytes of the `Shared` uniform.
const SHARED_BYTES: u64 = std::mem::size_of::<kernel::Shared<f32>>() as u64;
/// Bytes of one sub-batch's `Control` uniform.
const CONTROL_BYTES: u64 = std::mem::size_of::<layout::Control>() as u64;

/// How many steps K one dispatch advances every trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepsPerDispatch {
    /// [`CPU_ADAPTER_STEPS`] on a CPU adapter, [`DISPATCH_BUDGET`] on a hardware one.
    Auto,
    /// A fixed K, 1..=[`MAX_STEPS_PER_DISPATCH`].
    Fixed(u32),
    /// K such that one dispatch takes about this long, from the measured time of the previous
    /// dispatches (a short probe dispatch first), at most [`MAX_STEPS_PER_DISPATCH`].
    Budget(Duration),
}

/// How the GPU path runs; every field is also a test knob. Results do not depend on any of
/// them (tested bit for bit).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GpuConfig {
    /// Invocations per workgroup (the shader's `override WG`). None: 64 on a GPU (two NVIDIA
    /// warps, one AMD wave), 32 on a CPU adapter: lavapipe gives each thread one contiguous
    /// range of a dispatch's workgroups, and smaller groups split the work more evenly (W1,
    /// `examples/gpu_w1.rs`: 32 about 5 % ahead of 64, 128 20 % behind).
    pub workgroup_size: Option<u32>,
    /// K per dispatch (default: the adapter's, see [`StepsPerDispatch::Auto`]).
    pub steps_per_dispatch: StepsPerDispatch,
    /// Most trajectories per sub-batch (None: what one binding and one dispatch allow).
    pub max_sub_batch: Option<usize>,
    /// Most bytes per storage binding (None: the device's limit); small values force road
    /// pages and sub-batches in tests.
    pub max_binding_bytes: Option<u64>,
    /// Test only: a fault to inject, to prove the host notices it.
    #[doc(hidden)]
    pub fault: Option<Fault>,
}

impl Default for GpuConfig {
    fn default() -> Self {
        GpuConfig {
            workgroup_size: None,
            steps_per_dispatch: StepsPerDispatch::Auto,
            max_sub_batch: None,
            max_binding_bytes: None,
            fault: None,
        }
    }
}

impl GpuConfig {
    pub fn validate(&self) -> Result<()> {
        if self.workgroup_size == Some(0) {
            return Err(Error::invalid("workgroup size", 0, "must be at least 1"));
        }
        match self.steps_per_dispatch {
            StepsPerDispatch::Fixed(k) if !(1..=MAX_STEPS_PER_DISPATCH).contains(&k) => {
                return Err(Error::invalid(
                    "steps per dispatch",
                    k,
                    &format!("must be 1..={MAX_STEPS_PER_DISPATCH} (llvmpipe stops every shader loop after 65 535 iterations)"),
                ));
            }
            StepsPerDispatch::Budget(b) if b.is_zero() => {
                return Err(Error::invalid("dispatch budget", "0 s", "must be positive"));
            }
            _ => {}
        }
        if self.max_sub_batch == Some(0) {
            return Err(Error::invalid("max sub-batch", 0, "must be at least 1"));
        }
        Ok(())
    }
}

/// Faults a test can inject (never set outside tests).
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The host dispatches one chunk fewer than the run needs.
    SkipLastDispatch,
    /// The host expects one step more than the grid has.
    ExpectExtraStep,
    /// The host dispatches one workgroup more than the device allows (a validation error).
    OversizedDispatch,
}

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

/// The shader's pipeline constants for a stepper: `STEPPER` (0 = LinearRk4, 1 = MrRk4,
/// 2 = MrExactW), `BACK_TANH`, and `LAW` (0 for the fixed damper, else 1 + the law's place in
/// [`ControlLaw::ALL`]).
fn stepper_constants(kind: StepperKind) -> [(&'static str, f64); 3] {
    let stepper = match kind {
        StepperKind::LinearRk4 => 0,
        StepperKind::MrRk4 { .. } => 1,
        StepperKind::MrExactW { .. } => 2,
    };
    let law = kind.law().map_or(0, |law| {
        1 + ControlLaw::ALL
            .iter()
            .position(|&l| l == law)
            .expect("every law is in ALL")
    });
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    [
        ("STEPPER", f64::from(stepper)),
        ("BACK_TANH", flag(kind.back_tanh())),
        ("LAW", law as f64),
    ]
}

/// What the device callbacks report (they run on wgpu's threads).
#[derive(Default)]
struct Health {
    lost: Mutex<Option<String>>,
    uncaptured: Mutex<Vec<String>>,
}

/// The buffers of one sub-batch, grown as needed and reused.
struct Slot {
    capacity: u64,
    control: wgpu::Buffer,
    trajectories: wgpu::Buffer,
    tracks: wgpu::Buffer,
    readback: wgpu::Buffer,
}

/// The road tables of one Prepared, in f32, packed into pages.
struct RoadCache {
    key: RoadKey,
    layout: RoadLayout,
    pages: Vec<wgpu::Buffer>,
}

/// What a batch layout depends on.
#[derive(Clone, Debug, PartialEq)]
struct LayoutKey {
    roads: RoadKey,
    items: Vec<Item>,
    max_sub_batch: usize,
    interleave: Option<usize>,
}

/// The last batch's sub-batches, whose trajectories are in the slots of the same index.
struct Layout {
    key: LayoutKey,
    subs: Vec<SubBatch>,
}

/// A query set for the begin and end timestamps of `passes` compute passes, and the buffers
/// they are resolved into and read from.
struct Timestamps {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    passes: u32,
}

/// Runs batches on one wgpu device. Built once, reused for every batch.
pub struct GpuEvaluator {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    config: GpuConfig,
    /// The workgroup size in use: the configured one, or the adapter's default.
    workgroup: u32,
    module: wgpu::ShaderModule,
    bind_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: HashMap<(StepperKind, MetricSet), wgpu::ComputePipeline>,
    shared: wgpu::Buffer,
    slots: Vec<Slot>,
    roads: Option<RoadCache>,
    layout: Option<Layout>,
    /// Seconds per trajectory-step of the last dispatches (for [`StepsPerDispatch::Budget`]).
    pace: Option<f64>,
    health: Arc<Health>,
    stats: RunStats,
}

/// Requests a device from `adapter` with the adapter's own limits (the default limits cap
/// buffers at 256 MiB) and, where the adapter has it, `TIMESTAMP_QUERY` (the only optional
/// feature used).
pub fn request_device(adapter: &wgpu::Adapter) -> Result<(wgpu::Device, wgpu::Queue)> {
    let desc = wgpu::DeviceDescriptor {
        label: Some("suspgpu"),
        required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
        required_limits: adapter.limits(),
        ..Default::default()
    };
    pollster::block_on(adapter.request_device(&desc)).map_err(|e| {
        Error::Gpu(format!(
            "could not open a device on {}: {e}",
            describe(&adapter.get_info())
        ))
    })
}

/// "name (type, backend)" of an adapter.
pub fn describe(info: &wgpu::AdapterInfo) -> String {
    format!("{} ({:?}, {})", info.name, info.device_type, info.backend)
}

/// Pushes the three error scopes; `pop` gathers what they caught.
struct Scopes(Vec<wgpu::ErrorScopeGuard>);

impl Scopes {
    fn push(device: &wgpu::Device) -> Self {
        Scopes(vec![
            device.push_error_scope(wgpu::ErrorFilter::OutOfMemory),
            device.push_error_scope(wgpu::ErrorFilter::Validation),
            device.push_error_scope(wgpu::ErrorFilter::Internal),
        ])
    }

    fn pop(mut self) -> Option<String> {
        let mut errors = Vec::new();
        while let Some(scope) = self.0.pop() {
            if let Some(e) = pollster::block_on(scope.pop()) {
                errors.push(one_line(&e.to_string()));
            }
        }
        (!errors.is_empty()).then(|| errors.join("; "))
    }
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
        let health = Arc::new(Health::default());
        {
            let h = health.clone();
            device.set_device_lost_callback(move |reason, message| {
                *h.lost.lock().unwrap() = Some(format!("device lost ({reason:?}): {message}"));
            });
            let h = health.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                h.uncaptured.lock().unwrap().push(one_line(&e.to_string()));
            }));
        }
        let module = compile(&device, "quarter_car.wgsl", SHADER)?;
        let scopes = Scopes::push(&device);
        let storage = |binding, read_only| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let uniform = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("quarter_car"),
            entries: &[
                uniform(0),
                uniform(1),
                storage(2, true),
                storage(3, true),
                storage(4, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("quarter_car"),
            bind_group_layouts: &[Some(&bind_layout)],
            immediate_size: 0,
        });
        let shared = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shared"),
            size: SHARED_BYTES,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let scope_errors = scopes.pop();
        if let Some(e) = scope_errors {
            return Err(Error::Gpu(format!("setting up the GPU evaluator: {e}")));
        }
        Ok(GpuEvaluator {
            device,
            queue,
            info,
            config,
            workgroup,
            module,
            bind_layout,
            pipeline_layout,
            pipelines: HashMap::new(),
            shared,
            slots: Vec::new(),
            roads: None,
            layout: None,
            pace: None,
            health,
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
        let workgroup = workgroup_size(&config, &self.info);
        check_workgroup(&self.device.limits(), workgroup)?;
        if workgroup != self.workgroup {
            self.pipelines.clear();
        }
        self.config = config;
        self.workgroup = workgroup;
        Ok(())
    }

    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    pub fn device_handle(&self) -> &wgpu::Device {
        &self.device
    }

    /// What the last batch did.
    pub fn last_run(&self) -> &RunStats {
        &self.stats
    }

    /// Largest bytes one storage binding may hold, a multiple of 16.
    fn binding_bytes(&self) -> u64 {
        let l = self.device.limits();
        let mut b = l.max_storage_buffer_binding_size.min(l.max_buffer_size);
        if let Some(cap) = self.config.max_binding_bytes {
            b = b.min(cap);
        }
        b / 16 * 16
    }

    /// Most trajectories one sub-batch may hold: one binding of tracks, one dispatch.
    fn max_sub_batch(&self) -> usize {
        let l = self.device.limits();
        let by_binding = self.binding_bytes() / TRACK_BYTES.max(TRAJECTORY_BYTES);
        let by_dispatch = l.max_compute_workgroups_per_dimension as u64 * self.workgroup as u64;
        let mut n = by_binding.min(by_dispatch).max(1) as usize;
        if let Some(cap) = self.config.max_sub_batch {
            n = n.min(cap);
        }
        n
    }

    fn check_health(&self) -> Result<()> {
        if let Some(lost) = self.health.lost.lock().unwrap().clone() {
            return Err(Error::Gpu(lost));
        }
        let mut un = self.health.uncaptured.lock().unwrap();
        if !un.is_empty() {
            let msg = un.join("; ");
            un.clear();
            return Err(Error::Gpu(msg));
        }
        Ok(())
    }

    /// The pipeline of a stepper and a metric set (the shader's `WK`), built on first use.
    fn pipeline(&mut self, kind: StepperKind, set: MetricSet) -> wgpu::ComputePipeline {
        if let Some(p) = self.pipelines.get(&(kind, set)) {
            return p.clone();
        }
        {
            let [stepper, back_tanh, law] = stepper_constants(kind);
            let constants = [
                ("WG", self.workgroup as f64),
                stepper,
                back_tanh,
                law,
                ("WK", if set.weighs() { 1.0 } else { 0.0 }),
            ];
            let p = self
                .device
                .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("quarter_car"),
                    layout: Some(&self.pipeline_layout),
                    module: &self.module,
                    entry_point: Some("integrate"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        zero_initialize_workgroup_memory: false,
                    },
                    cache: None,
                });
            self.pipelines.insert((kind, set), p.clone());
            p
        }
    }

    /// Makes sure the Prepared's roads are on the GPU; returns whether they were uploaded.
    fn ensure_roads(&mut self, prepared: &Prepared) -> Result<bool> {
        let limit = self.binding_bytes();
        let key = RoadKey::of(prepared, limit);
        if self.roads.as_ref().is_some_and(|c| c.key == key) {
            return Ok(false);
        }
        self.roads = None;
        let layout = RoadLayout::pack(prepared, limit)?;
        let mut pages = Vec::with_capacity(layout.pages.len());
        for (p, tables) in layout.pages.iter().enumerate() {
            let data = layout.page_samples(prepared, tables);
            let buf = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("road page {p}")),
                size: (data.len() as u64 * 4).max(16),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.upload(&buf, bytemuck::cast_slice(&data))?;
            self.stats.bytes_uploaded += data.len() as u64 * 4;
            pages.push(buf);
        }
        self.roads = Some(RoadCache { key, layout, pages });
        Ok(true)
    }

    /// Writes `data` to `buffer` in pieces of [`UPLOAD_STAGE`], waiting for each piece of a
    /// larger write to be taken.
    fn upload(&self, buffer: &wgpu::Buffer, data: &[u8]) -> Result<()> {
        for (i, piece) in data.chunks(UPLOAD_STAGE).enumerate() {
            self.queue
                .write_buffer(buffer, (i * UPLOAD_STAGE) as u64, piece);
            if data.len() > UPLOAD_STAGE {
                self.wait(&self.queue.submit([]))?;
            }
        }
        Ok(())
    }

    /// Makes sure slot `i` holds at least `count` trajectories.
    fn ensure_slot(&mut self, i: usize, count: u64, max: u64) {
        if i < self.slots.len() && self.slots[i].capacity >= count {
            return;
        }
        let old = self.slots.get(i).map_or(0, |s| s.capacity);
        let capacity = count.max(old.saturating_mul(2)).min(max).max(count);
        let buf = |label: &str, size: u64, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        let slot = Slot {
            capacity,
            control: buf("control", CONTROL_BYTES, U::UNIFORM | U::COPY_DST),
            trajectories: buf(
                "trajectories",
                capacity * TRAJECTORY_BYTES,
                U::STORAGE | U::COPY_DST,
            ),
            tracks: buf(
                "tracks",
                capacity * TRACK_BYTES,
                U::STORAGE | U::COPY_SRC | U::COPY_DST,
            ),
            readback: buf(
                "readback",
                capacity * TRACK_BYTES,
                U::MAP_READ | U::COPY_DST,
            ),
        };
        if i < self.slots.len() {
            self.slots[i] = slot;
        } else {
            self.slots.push(slot);
        }
    }

    /// Whether the adapter is a CPU (lavapipe): fixed K, workgroups interleaved by speed, no
    /// split for overlap (its threads are the host's).
    fn cpu_adapter(&self) -> bool {
        self.info.device_type == wgpu::DeviceType::Cpu
    }

    /// Makes sure the slots hold this batch's layout; returns whether the previous one was
    /// reused (same Prepared, items and limits: nothing planned, nothing uploaded).
    fn ensure_layout(&mut self, prepared: &Prepared, items: &[Item]) -> bool {
        let n = items.len() * prepared.realisations();
        let mut max = self.max_sub_batch();
        if !self.cpu_adapter() && n >= 2 * OVERLAP_HALF {
            max = max.min(n.div_ceil(2));
        }
        let roads = self.roads.as_ref().expect("roads are ensured first");
        let key = LayoutKey {
            roads: roads.key.clone(),
            items: items.to_vec(),
            max_sub_batch: max,
            interleave: self.cpu_adapter().then_some(self.workgroup as usize),
        };
        if self.layout.as_ref().is_some_and(|l| l.key == key) {
            return true;
        }
        self.layout = None;
        let t = Instant::now();
        let subs = plan::sub_batches(prepared, items, &roads.layout, max, key.interleave);
        self.stats.phases.plan_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        for (i, sb) in subs.iter().enumerate() {
            self.ensure_slot(i, sb.trajectories.len() as u64, max as u64);
            self.queue.write_buffer(
                &self.slots[i].trajectories,
                0,
                bytemuck::cast_slice(&sb.trajectories),
            );
            self.stats.bytes_uploaded += sb.trajectories.len() as u64 * TRAJECTORY_BYTES;
        }
        self.stats.phases.upload_s += t.elapsed().as_secs_f64();
        self.layout = Some(Layout { key, subs });
        false
    }

    /// K for a sub-batch of `count` trajectories: fixed, or from the budget and the pace of the
    /// last dispatches; None when the budget has nothing measured yet (probe first).
    fn steps_per_dispatch(&self, count: u32) -> Option<u32> {
        let budget = match self.config.steps_per_dispatch {
            StepsPerDispatch::Fixed(k) => return Some(k),
            StepsPerDispatch::Auto if self.cpu_adapter() => return Some(CPU_ADAPTER_STEPS),
            StepsPerDispatch::Auto => DISPATCH_BUDGET,
            StepsPerDispatch::Budget(b) => b,
        };
        Some(clamp_steps(
            budget.as_secs_f64() / (self.pace? * count as f64),
        ))
    }

    /// Begin and end timestamps for `passes` compute passes, where the device has them.
    fn timestamps(&self, passes: u32) -> Option<Timestamps> {
        if !self
            .device
            .features()
            .contains(wgpu::Features::TIMESTAMP_QUERY)
        {
            return None;
        }
        let set = self.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("passes"),
            ty: wgpu::QueryType::Timestamp,
            count: 2 * passes,
        });
        let buf = |label, usage| {
            self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 2 * passes as u64 * 8,
                usage,
                mapped_at_creation: false,
            })
        };
        use wgpu::BufferUsages as U;
        Some(Timestamps {
            set,
            resolve: buf("timestamps", U::QUERY_RESOLVE | U::COPY_SRC),
            read: buf("timestamps read", U::MAP_READ | U::COPY_DST),
            passes,
        })
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("batch"),
            })
    }

    fn write_control(&self, slot: &Slot, count: u32, chunk: u32) {
        let control = layout::Control {
            count,
            chunk,
            guard: 0,
            _pad: 0,
        };
        self.queue
            .write_buffer(&slot.control, 0, bytemuck::bytes_of(&control));
    }

    /// One batch: roads and layout (both cached), then the integration.
    fn run(&mut self, prepared: &Prepared, items: &[Item], set: MetricSet) -> Result<Vec<Metrics>> {
        let sc = &prepared.scenario;
        self.stats = RunStats::default();
        // The same stepper as the CPU evaluator's.
        let kind = StepperKind::of(sc.model, &sc.damper, sc.integrator);
        let pipeline = self.pipeline(kind, set);
        let t = Instant::now();
        self.stats.road_uploaded = self.ensure_roads(prepared)?;
        let shared = kernel::Shared::<f32>::new(&sc.car, &sc.damper);
        self.queue
            .write_buffer(&self.shared, 0, bytemuck::bytes_of(&shared));
        self.stats.bytes_uploaded += SHARED_BYTES;
        self.stats.phases.upload_s = t.elapsed().as_secs_f64();
        self.stats.layout_cached = self.ensure_layout(prepared, items);
        let layout = self.layout.take().expect("the layout was just ensured");
        let result = self.integrate(prepared, items, &layout.subs, pipeline, set);
        self.layout = Some(layout);
        self.stats.road_pages = self.roads.as_ref().map_or(0, |c| c.pages.len());
        result
    }

    /// One submission per sub-batch (the first preceded by a probe dispatch when the budget has
    /// no pace yet), each read back and reduced in order while the later ones run.
    fn integrate(
        &mut self,
        prepared: &Prepared,
        items: &[Item],
        subs: &[SubBatch],
        pipeline: wgpu::ComputePipeline,
        set: MetricSet,
    ) -> Result<Vec<Metrics>> {
        let probe = self
            .steps_per_dispatch(subs[0].trajectories.len() as u32)
            .is_none();
        let ts = self.timestamps(subs.len() as u32 + probe as u32);
        let pages = &self.roads.as_ref().expect("roads were just ensured").pages;
        let start = Instant::now();
        let mut kernel_s = 0.0;
        // Trajectory-steps the dispatches cover, for the pace.
        let mut work = 0.0;
        let mut pass = 0;
        let mut pending = Vec::with_capacity(subs.len());
        for (i, (sb, slot)) in subs.iter().zip(&self.slots).enumerate() {
            let count = sb.trajectories.len() as u32;
            let bytes = count as u64 * TRACK_BYTES;
            let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("quarter_car"),
                layout: &self.bind_layout,
                entries: &[
                    entry(0, &self.shared),
                    entry(1, &slot.control),
                    entry(2, &slot.trajectories),
                    entry(3, &pages[sb.page]),
                    entry(4, &slot.tracks),
                ],
            });
            let mut groups = count.div_ceil(self.workgroup);
            if self.config.fault == Some(Fault::OversizedDispatch) {
                groups = self.device.limits().max_compute_workgroups_per_dimension + 1;
            }
            let run = |encoder: &mut wgpu::CommandEncoder, dispatches: u32, pass: u32| {
                encode_pass(
                    encoder,
                    &pipeline,
                    &bind,
                    groups,
                    dispatches,
                    ts.as_ref(),
                    pass,
                );
            };
            let mut encoder = self.encoder();
            encoder.clear_buffer(&slot.tracks, 0, Some(bytes));
            let mut done = 0;
            if probe && i == 0 {
                let k = clamp_steps(PROBE_TRAJECTORY_STEPS / count as f64);
                self.write_control(slot, count, k);
                run(&mut encoder, 1, pass);
                pass += 1;
                let t = Instant::now();
                self.wait(&self.queue.submit(Some(encoder.finish())))?;
                let s = t.elapsed().as_secs_f64();
                kernel_s += s;
                self.pace = Some(s / (k as f64 * count as f64));
                self.stats.dispatches += 1;
                done = k;
                encoder = self.encoder();
            }
            let k = self.steps_per_dispatch(count).expect("paced by the probe");
            self.write_control(slot, count, k);
            self.stats.bytes_uploaded += CONTROL_BYTES * (1 + u64::from(done > 0));
            let mut chunks = sb.max_total.saturating_sub(done).div_ceil(k);
            if self.config.fault == Some(Fault::SkipLastDispatch) {
                chunks = chunks.saturating_sub(1);
            }
            run(&mut encoder, chunks, pass);
            pass += 1;
            self.stats.dispatches += chunks as usize;
            self.stats.steps_per_dispatch = k;
            work += count as f64 * sb.max_total as f64;
            encoder.copy_buffer_to_buffer(&slot.tracks, 0, &slot.readback, 0, bytes);
            if let (Some(t), true) = (&ts, i + 1 == subs.len()) {
                encoder.resolve_query_set(&t.set, 0..2 * t.passes, &t.resolve, 0);
                encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, t.resolve.size());
            }
            let index = self.queue.submit(Some(encoder.finish()));
            pending.push((index, map(&slot.readback, bytes)));
        }
        let stamps = ts.as_ref().map(|t| map(&t.read, t.read.size()));

        let roads_n = prepared.realisations();
        let mut out = vec![Metrics::default(); items.len() * roads_n];
        let (mut readback_s, mut metrics_s) = (0.0, 0.0);
        for ((sb, slot), (index, mapped)) in subs.iter().zip(&self.slots).zip(pending) {
            let t = Instant::now();
            self.wait(&index)?;
            self.mapped(mapped)?;
            kernel_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let bytes = sb.trajectories.len() as u64 * TRACK_BYTES;
            let tracks: Vec<layout::Track> = read_mapped(&slot.readback, bytes)?;
            readback_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            self.stats.compensated += self.reduce(prepared, items, sb, &tracks, set, &mut out)?;
            metrics_s += t.elapsed().as_secs_f64();
        }
        let span = start.elapsed().as_secs_f64() - readback_s - metrics_s;
        let gpu_kernel_s = match (ts, stamps) {
            (Some(t), Some(mapped)) => {
                // Copied in the last submission, which the loop waited for.
                self.mapped(mapped)?;
                let stamps: Vec<u64> = read_mapped(&t.read, t.read.size())?;
                let period = self.queue.get_timestamp_period() as f64 * 1e-9;
                Some(
                    stamps
                        .chunks(2)
                        .map(|p| p[1].saturating_sub(p[0]) as f64 * period)
                        .sum(),
                )
            }
            _ => None,
        };
        let kernel = gpu_kernel_s.filter(|&s| s > 0.0).unwrap_or(span);
        if work > 0.0 && kernel > 0.0 {
            self.pace = Some(kernel / work);
        }
        self.stats.trajectories = subs.iter().map(|s| s.trajectories.len()).sum();
        self.stats.sub_batches = subs.len();
        debug_assert_eq!(self.stats.trajectories, items.len() * roads_n);
        self.stats.phases.kernel_s = kernel_s;
        self.stats.phases.readback_s = readback_s;
        self.stats.phases.metrics_s = metrics_s;
        self.stats.phases.gpu_kernel_s = gpu_kernel_s;
        Ok(out)
    }

    /// Waits for submission `index`, noticing a lost device.
    fn wait(&self, index: &wgpu::SubmissionIndex) -> Result<()> {
        loop {
            let r = self.device.poll(wgpu::PollType::Wait {
                submission_index: Some(index.clone()),
                timeout: Some(Duration::from_millis(500)),
            });
            match r {
                Ok(_) => return Ok(()),
                Err(wgpu::PollError::Timeout) => {
                    if let Some(lost) = self.health.lost.lock().unwrap().clone() {
                        return Err(Error::Gpu(lost));
                    }
                }
                Err(e) => return Err(Error::Gpu(format!("waiting for the GPU: {e}"))),
            }
        }
    }

    /// The outcome of a `map_async` whose submission is done: its callback normally ran in the
    /// wait; if not, after one more poll.
    fn mapped(&self, rx: Mapping) -> Result<()> {
        let r = match rx.try_recv() {
            Ok(r) => r,
            Err(_) => {
                self.device
                    .poll(wgpu::PollType::wait_indefinitely())
                    .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
                rx.try_recv().map_err(|_| {
                    Error::Gpu(
                        "reading the results back: the GPU finished but a buffer was not mapped"
                            .into(),
                    )
                })?
            }
        };
        r.map_err(|e| Error::Gpu(format!("reading the results back: {e}")))
    }

    /// Checks every step counter of a sub-batch and turns its sums into metrics, in parallel,
    /// at each trajectory's result index in `out`; returns how many trajectories have a
    /// non-zero compensation word.
    fn reduce(
        &self,
        prepared: &Prepared,
        items: &[Item],
        sb: &SubBatch,
        tracks: &[layout::Track],
        set: MetricSet,
        out: &mut [Metrics],
    ) -> Result<usize> {
        let roads_n = prepared.realisations();
        // m_s as the f32 kernel holds it, so that a_w is the CPU twin's (block.rs divides by
        // `Shared::sprung_mass`).
        let sprung_mass = f64::from(prepared.scenario.car.sprung_mass as f32);
        let extra = u64::from(self.config.fault == Some(Fault::ExpectExtraStep));
        let reduced: Vec<(Metrics, bool)> = tracks
            .par_iter()
            .zip(sb.outputs.par_iter())
            .enumerate()
            .map(|(t, (track, &(index, speed)))| {
                let grid = &prepared.grids[speed];
                let expected = grid.total_steps() + extra;
                if track.steps as u64 != expected {
                    return Err(Error::Gpu(format!(
                        "trajectory {} of {} (item {}, speed {} m/s, road {}) did {} steps, expected {}: the GPU run is incomplete (a dispatch cut short or not run), its results are discarded",
                        sb.first + t,
                        items.len() * roads_n,
                        index / roads_n,
                        prepared.scenario.speeds[speed],
                        index % roads_n,
                        track.steps,
                        expected
                    )));
                }
                let mut m = track.acc.metrics_of(set, grid, &track.state, sprung_mass);
                m.steps = track.steps as u64;
                let a = &track.acc;
                let compensated = [a.sprung, a.weighted, a.tyre, a.travel];
                Ok((m, compensated.iter().any(|s| s[1] != 0.0)))
            })
            .collect::<Result<_>>()?;
        for (&(m, _), &(index, _)) in reduced.iter().zip(&sb.outputs) {
            out[index] = m;
        }
        Ok(reduced.iter().filter(|r| r.1).count())
    }
}

/// The callback outcome of one `map_async`.
type Mapping = mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>;

/// Maps the first `bytes` of `buffer` for reading once the GPU is done with it.
fn map(buffer: &wgpu::Buffer, bytes: u64) -> Mapping {
    let (tx, rx) = mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, 0..bytes, move |r| {
        let _ = tx.send(r);
    });
    rx
}

/// Copies the first `bytes` of a mapped buffer out and unmaps it.
fn read_mapped<T: bytemuck::Pod>(buffer: &wgpu::Buffer, bytes: u64) -> Result<Vec<T>> {
    let view = buffer
        .get_mapped_range(0..bytes)
        .map_err(|e| Error::Gpu(format!("reading the results back: {e}")))?;
    let out = bytemuck::pod_collect_to_vec(&view[..]);
    drop(view);
    buffer.unmap();
    Ok(out)
}

/// Encodes `dispatches` dispatches of `groups` workgroups as one compute pass, with its begin
/// and end timestamps at pass index `pass` of `ts`.
fn encode_pass(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    bind: &wgpu::BindGroup,
    groups: u32,
    dispatches: u32,
    ts: Option<&Timestamps>,
    pass: u32,
) {
    let timestamp_writes = ts.map(|t| wgpu::ComputePassTimestampWrites {
        query_set: &t.set,
        beginning_of_pass_write_index: Some(2 * pass),
        end_of_pass_write_index: Some(2 * pass + 1),
    });
    let mut cp = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some("integrate"),
        timestamp_writes,
    });
    cp.set_pipeline(pipeline);
    cp.set_bind_group(0, bind, &[]);
    for _ in 0..dispatches {
        cp.dispatch_workgroups(groups, 1, 1);
    }
}

/// A K within 1..=[`MAX_STEPS_PER_DISPATCH`].
fn clamp_steps(k: f64) -> u32 {
    k.clamp(1.0, MAX_STEPS_PER_DISPATCH as f64) as u32
}

/// Compiles a WGSL module on `device`; a compile error comes back with the real WGSL error
/// text (from `get_compilation_info`, as the error scope only says that parsing failed).
pub fn compile(device: &wgpu::Device, name: &str, source: &str) -> Result<wgpu::ShaderModule> {
    let scopes = Scopes::push(device);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let info = pollster::block_on(module.get_compilation_info());
    let caught = scopes.pop();
    let errors: Vec<String> = info
        .messages
        .iter()
        .filter(|m| m.message_type == wgpu::CompilationMessageType::Error)
        .map(|m| match &m.location {
            Some(l) => format!(
                "{name}:{}:{}: {}",
                l.line_number, l.line_position, m.message
            ),
            None => format!("{name}: {}", m.message),
        })
        .collect();
    if !errors.is_empty() {
        return Err(Error::Gpu(format!(
            "the shader did not compile: {}",
            errors.join("; ")
        )));
    }
    if let Some(e) = caught {
        return Err(Error::Gpu(format!("compiling {name}: {e}")));
    }
    Ok(module)
}

/// wgpu's multi-line error chains ("Validation Error\n\nCaused by:\n  In ...") on one line.
fn one_line(text: &str) -> String {
    text.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "Caused by:")
        .collect::<Vec<_>>()
        .join(": ")
}

fn entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

/// The configured workgroup size, or the default for the adapter (see [`GpuConfig`]).
fn workgroup_size(config: &GpuConfig, info: &wgpu::AdapterInfo) -> u32 {
    config
        .workgroup_size
        .unwrap_or(if info.device_type == wgpu::DeviceType::Cpu {
            32
        } else {
            64
        })
}

fn check_workgroup(limits: &wgpu::Limits, wg: u32) -> Result<()> {
    let max = limits
        .max_compute_invocations_per_workgroup
        .min(limits.max_compute_workgroup_size_x);
    if wg > max {
        return Err(Error::invalid(
            "workgroup size",
            wg,
            &format!("this device allows at most {max}"),
        ));
    }
    Ok(())
}

impl Evaluator for GpuEvaluator {
    fn backend(&self) -> crate::eval::Backend {
        crate::eval::Backend::Gpu
    }

    fn device(&self) -> String {
        describe(&self.info)
    }

    fn evaluate_set(
        &mut self,
        prepared: &Prepared,
        items: &[Item],
        set: MetricSet,
    ) -> Result<Vec<Metrics>> {
        prepared.check_items(items)?;
        plan::check_sizes(prepared)?;
        if items.is_empty() {
            self.stats = RunStats::default();
            return Ok(Vec::new());
        }
        self.check_health()?;
        let scopes = Scopes::push(&self.device);
        let result = self.run(prepared, items, set);
        let caught = scopes.pop();
        let health = self.check_health();
        let result = match (caught, health) {
            (Some(e), _) => Err(Error::Gpu(e)),
            (None, Err(e)) => Err(e),
            (None, Ok(())) => result,
        };
        if matches!(result, Err(Error::Gpu(_))) {
            // Whatever state the buffers are in, start afresh next time.
            self.slots.clear();
            self.roads = None;
            self.layout = None;
        }
        result
    }

    fn phases(&self) -> Option<Phases> {
        Some(self.stats.phases)
    }
}
