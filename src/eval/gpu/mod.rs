//! The GPU evaluator (wgpu): `shaders/quarter_car.wgsl` integrates every trajectory of a batch
//! at once, one invocation per trajectory, in f32, and the host turns the shader's sums into
//! [`Metrics`] with the same code as the CPU reference.
//!
//! - The code takes a device: [`GpuEvaluator::new`] gets a `wgpu::Device` and `wgpu::Queue`
//!   (choosing one is `eval::select`'s business, or [`request_device`] for a given adapter).
//!   Module, pipelines, buffers and the road tables live in the evaluator and are reused by
//!   every batch; buffers only grow.
//! - Chunked integration: each dispatch advances every trajectory by at most K steps (K below
//!   llvmpipe's silent loop cut at 65 535), many dispatches per submit, one wait per batch. A
//!   per-trajectory step counter is checked on the host: a short count is an [`Error::Gpu`].
//! - The road tables (f32) are uploaded once per [`Prepared`] and cached, keyed by the
//!   Prepared's address, its scenario's grid, its table lengths and a fingerprint of the
//!   samples (`plan::RoadKey`): the GA's repeated batches upload only the per-item parameters.
//! - A batch larger than one binding or one dispatch is split into sub-batches; road tables are
//!   packed into pages of at most one binding each, and a sub-batch reads one page.
//! - Validation errors, out-of-memory and device loss become [`Error::Gpu`], never numbers.

pub mod layout;
mod plan;

use super::Evaluator;
use crate::batch::{Item, Prepared};
use crate::error::{Error, Result};
use crate::model::{Metrics, Model};
use crate::sim::kernel;
use crate::sim::Integrator;
use plan::{RoadKey, RoadLayout, SubBatch};
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

/// The shader source (WGSL).
pub const SHADER: &str = include_str!("../../../shaders/quarter_car.wgsl");

/// Most steps one dispatch may do: below llvmpipe's cut of every shader loop at 65 535
/// iterations (WGPU_NOTES.md, pitfall 1).
pub const MAX_STEPS_PER_DISPATCH: u32 = 65_000;

/// Bytes per trajectory in the `Track` buffer.
const TRACK_BYTES: u64 = std::mem::size_of::<layout::Track>() as u64;
/// Bytes per trajectory in the `Trajectory` buffer.
const TRAJECTORY_BYTES: u64 = std::mem::size_of::<layout::Trajectory>() as u64;
/// Bytes of the `Shared` uniform.
const SHARED_BYTES: u64 = std::mem::size_of::<kernel::Shared<f32>>() as u64;
/// Bytes of one sub-batch's `Control` uniform.
const CONTROL_BYTES: u64 = std::mem::size_of::<layout::Control>() as u64;

/// How the GPU path runs; every field is also a test knob. Results do not depend on any of
/// them (tested bit for bit).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GpuConfig {
    /// Invocations per workgroup (the shader's `override WG`). None: 64 on a GPU (two NVIDIA
    /// warps, one AMD wave), 32 on a CPU adapter: lavapipe gives each thread one contiguous
    /// range of a dispatch's workgroups, and smaller groups split the work more evenly (W1,
    /// `examples/gpu_w1.rs`: 32 about 5 % ahead of 64, 128 20 % behind).
    pub workgroup_size: Option<u32>,
    /// Steps per dispatch K, 1..=[`MAX_STEPS_PER_DISPATCH`]. Default 10 000: on lavapipe
    /// every K from 1 000 to 65 000 is within noise (W1 needs 10 dispatches at 10 000); it
    /// keeps one dispatch of 100 000 trajectories to tens of ms on a large GPU and stays far
    /// below llvmpipe's loop cut.
    pub steps_per_dispatch: u32,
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
            steps_per_dispatch: 10_000,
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
        if !(1..=MAX_STEPS_PER_DISPATCH).contains(&self.steps_per_dispatch) {
            return Err(Error::invalid(
                "steps per dispatch",
                self.steps_per_dispatch,
                &format!("must be 1..={MAX_STEPS_PER_DISPATCH} (llvmpipe stops every shader loop after 65 535 iterations)"),
            ));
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
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RunStats {
    pub trajectories: usize,
    pub sub_batches: usize,
    pub dispatches: usize,
    pub road_pages: usize,
    /// Whether the road tables were uploaded for this batch (false: reused from the cache).
    pub road_uploaded: bool,
    /// Bytes written to the GPU for this batch.
    pub bytes_uploaded: u64,
}

/// Which kernel.rs `Stepper` a pipeline runs (the shader's `override STEPPER`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stepper {
    LinearRk4 = 0,
    MrRk4 = 1,
    MrExactW = 2,
}

impl Stepper {
    fn of(model: Model, integrator: Integrator) -> Self {
        match (model, integrator) {
            (Model::Linear, _) => Stepper::LinearRk4,
            (Model::Mr, Integrator::Rk4) => Stepper::MrRk4,
            (Model::Mr, Integrator::ExactW) => Stepper::MrExactW,
        }
    }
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
    pipelines: [Option<wgpu::ComputePipeline>; 6],
    shared: wgpu::Buffer,
    slots: Vec<Slot>,
    roads: Option<RoadCache>,
    health: Arc<Health>,
    stats: RunStats,
}

/// Requests a device from `adapter` with the adapter's own limits (the default limits cap
/// buffers at 256 MiB) and no optional features.
pub fn request_device(adapter: &wgpu::Adapter) -> Result<(wgpu::Device, wgpu::Queue)> {
    let desc = wgpu::DeviceDescriptor {
        label: Some("suspgpu"),
        required_features: wgpu::Features::empty(),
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
            pipelines: Default::default(),
            shared,
            slots: Vec::new(),
            roads: None,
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
            self.pipelines = Default::default();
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

    /// The pipeline of `stepper` (`back_tanh`: the shader's `BACK_TANH`), built on first use;
    /// returns its index in `pipelines`.
    fn pipeline(&mut self, stepper: Stepper, back_tanh: bool) -> usize {
        let k = 2 * stepper as usize + back_tanh as usize;
        if self.pipelines[k].is_none() {
            let constants = [
                ("WG", self.workgroup as f64),
                ("STEPPER", stepper as u32 as f64),
                ("BACK_TANH", if back_tanh { 1.0 } else { 0.0 }),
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
            self.pipelines[k] = Some(p);
        }
        k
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
            self.queue
                .write_buffer(&buf, 0, bytemuck::cast_slice(&data));
            self.stats.bytes_uploaded += data.len() as u64 * 4;
            pages.push(buf);
        }
        self.roads = Some(RoadCache { key, layout, pages });
        Ok(true)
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

    /// One batch: upload, encode every sub-batch's dispatches, one submit, one wait, read.
    fn run(&mut self, prepared: &Prepared, items: &[Item]) -> Result<Vec<Metrics>> {
        let sc = &prepared.scenario;
        let roads_n = prepared.realisations();
        self.stats = RunStats::default();
        let shared = kernel::Shared::<f32>::new(&sc.car, &sc.damper);
        // The same choice of `BACK_TANH` as the CPU evaluator's.
        let back_tanh = sc.damper.beta > sc.damper.gamma;
        let pipeline = self.pipeline(Stepper::of(sc.model, sc.integrator), back_tanh);
        self.stats.road_uploaded = self.ensure_roads(prepared)?;
        self.queue
            .write_buffer(&self.shared, 0, bytemuck::bytes_of(&shared));

        let max = self.max_sub_batch();
        let cache = self.roads.as_ref().expect("roads were just ensured");
        let subs: Vec<SubBatch> =
            plan::sub_batches(prepared, items, &cache.layout, max, self.workgroup as usize);
        let k = self.config.steps_per_dispatch;
        for (i, sb) in subs.iter().enumerate() {
            self.ensure_slot(i, sb.trajectories.len() as u64, max as u64);
        }
        let cache = self.roads.as_ref().expect("roads were just ensured");
        let pipeline = self.pipelines[pipeline].as_ref().unwrap();
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("batch"),
            });
        let mut uploaded = 0u64;
        let mut dispatches = 0usize;
        for (sb, slot) in subs.iter().zip(&self.slots) {
            let count = sb.trajectories.len() as u32;
            let control = layout::Control {
                count,
                chunk: k,
                guard: 0,
                _pad: 0,
            };
            self.queue
                .write_buffer(&slot.control, 0, bytemuck::bytes_of(&control));
            self.queue.write_buffer(
                &slot.trajectories,
                0,
                bytemuck::cast_slice(&sb.trajectories),
            );
            uploaded += CONTROL_BYTES + sb.trajectories.len() as u64 * TRAJECTORY_BYTES;
            let bind = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("quarter_car"),
                layout: &self.bind_layout,
                entries: &[
                    entry(0, &self.shared),
                    entry(1, &slot.control),
                    entry(2, &slot.trajectories),
                    entry(3, &cache.pages[sb.page]),
                    entry(4, &slot.tracks),
                ],
            });
            let bytes = count as u64 * TRACK_BYTES;
            encoder.clear_buffer(&slot.tracks, 0, Some(bytes));
            let mut chunks = sb.max_total.div_ceil(k);
            if self.config.fault == Some(Fault::SkipLastDispatch) {
                chunks -= 1;
            }
            let mut groups = count.div_ceil(self.workgroup);
            if self.config.fault == Some(Fault::OversizedDispatch) {
                groups = self.device.limits().max_compute_workgroups_per_dimension + 1;
            }
            {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("integrate"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, &bind, &[]);
                for _ in 0..chunks {
                    pass.dispatch_workgroups(groups, 1, 1);
                }
            }
            dispatches += chunks as usize;
            encoder.copy_buffer_to_buffer(&slot.tracks, 0, &slot.readback, 0, bytes);
        }
        let index = self.queue.submit(Some(encoder.finish()));

        let (tx, rx) = mpsc::channel();
        for (i, (sb, slot)) in subs.iter().zip(&self.slots).enumerate() {
            let tx = tx.clone();
            let bytes = sb.trajectories.len() as u64 * TRACK_BYTES;
            slot.readback
                .map_async(wgpu::MapMode::Read, 0..bytes, move |r| {
                    let _ = tx.send((i, r));
                });
        }
        drop(tx);
        self.wait(index)?;
        let mut mapped = vec![false; subs.len()];
        let mut map_error = None;
        for (i, r) in rx.try_iter() {
            match r {
                Ok(()) => mapped[i] = true,
                Err(e) => map_error = Some(e.to_string()),
            }
        }
        let result = if let Some(e) = map_error {
            Err(Error::Gpu(format!("reading the results back: {e}")))
        } else if mapped.iter().any(|m| !m) {
            Err(Error::Gpu(
                "reading the results back: the GPU finished but a buffer was not mapped".into(),
            ))
        } else {
            self.read(prepared, items, &subs)
        };
        for (slot, &m) in self.slots.iter().zip(&mapped) {
            if m {
                slot.readback.unmap();
            }
        }
        self.stats.trajectories = subs.iter().map(|s| s.trajectories.len()).sum();
        self.stats.sub_batches = subs.len();
        self.stats.dispatches = dispatches;
        self.stats.road_pages = self.roads.as_ref().map_or(0, |c| c.pages.len());
        self.stats.bytes_uploaded += uploaded + SHARED_BYTES;
        debug_assert_eq!(self.stats.trajectories, items.len() * roads_n);
        result
    }

    /// Waits for submission `index`, noticing a lost device.
    fn wait(&self, index: wgpu::SubmissionIndex) -> Result<()> {
        loop {
            let r = self.device.poll(wgpu::PollType::Wait {
                submission_index: Some(index.clone()),
                timeout: Some(Duration::from_millis(500)),
            });
            match r {
                Ok(_) => break,
                Err(wgpu::PollError::Timeout) => {
                    if let Some(lost) = self.health.lost.lock().unwrap().clone() {
                        return Err(Error::Gpu(lost));
                    }
                }
                Err(e) => return Err(Error::Gpu(format!("waiting for the GPU: {e}"))),
            }
        }
        // The map callbacks of buffers copied in this submission run in this poll.
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
        Ok(())
    }

    /// Checks every step counter and turns the sums into metrics.
    fn read(&self, prepared: &Prepared, items: &[Item], subs: &[SubBatch]) -> Result<Vec<Metrics>> {
        let roads_n = prepared.realisations();
        let mut out = vec![Metrics::default(); items.len() * roads_n];
        let extra = u64::from(self.config.fault == Some(Fault::ExpectExtraStep));
        for (sb, slot) in subs.iter().zip(&self.slots) {
            let bytes = sb.trajectories.len() as u64 * TRACK_BYTES;
            let view = slot
                .readback
                .get_mapped_range(0..bytes)
                .map_err(|e| Error::Gpu(format!("reading the results back: {e}")))?;
            let tracks: Vec<layout::Track> = bytemuck::pod_collect_to_vec(&view[..]);
            drop(view);
            for (t, track) in tracks.iter().enumerate() {
                let (index, speed) = sb.outputs[t];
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
                let mut m = track.acc.metrics(grid, &track.state);
                m.steps = track.steps as u64;
                out[index] = m;
            }
        }
        Ok(out)
    }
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

    fn evaluate(&mut self, prepared: &Prepared, items: &[Item]) -> Result<Vec<Metrics>> {
        prepared.check_items(items)?;
        plan::check_sizes(prepared)?;
        if items.is_empty() {
            self.stats = RunStats::default();
            return Ok(Vec::new());
        }
        self.check_health()?;
        let scopes = Scopes::push(&self.device);
        let result = self.run(prepared, items);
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
        }
        result
    }
}
