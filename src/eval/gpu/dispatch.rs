//! Chunked integration: each dispatch advances every trajectory of a sub-batch by at most K
//! steps (K below llvmpipe's silent loop cut at 65 535), and the shader's step counters say
//! whether all ran. K comes from a time budget per dispatch (drivers reset a device whose
//! dispatch runs for seconds; on lavapipe a signal waits for it) and the measured time of the
//! previous dispatches, at most [`CPU_ADAPTER_STEPS`] on lavapipe, whose sub-batches are small
//! (a lavapipe dispatch costs about 0.7 µs a trajectory whatever its K).
//!
//! A sub-batch's dispatches go in submissions of about [`SUBMISSION_BUDGET`] of work, at most
//! two in flight, and a signal ([`crate::signal`]) is looked for between them: SIGINT or SIGTERM
//! stops a GPU batch within about a second, not at its end. Each sub-batch has its own buffers,
//! so the host reads back and reduces one while the GPU integrates the next; a large batch on a
//! hardware adapter is split in two for that overlap. Host phase timers, and GPU timestamps
//! where the adapter has `TIMESTAMP_QUERY`, time every batch ([`Phases`](crate::eval::Phases)).

use super::buffers::Slot;
use super::config::{
    Fault, StepsPerDispatch, CPU_ADAPTER_STEPS, CPU_ADAPTER_SUB_BATCH, DISPATCH_BUDGET,
    MAX_STEPS_PER_DISPATCH,
};
use super::layout::{self, BodyLayout, Footprint, CONTROL_BYTES};
use super::plan::SubBatch;
use super::readback::{map, pass_seconds, Mapping};
use super::{GpuEvaluator, Job};
use crate::error::Result;
use crate::model::VehicleKind;
use std::time::{Duration, Instant};

/// Trajectory-steps of the first dispatch before anything was measured: 10 ms at 1e9
/// trajectory-steps/s, far below what any hardware adapter does.
const PROBE_TRAJECTORY_STEPS: f64 = 1e7;

/// GPU work one submission holds, by the measured pace: a signal waits for the submission that
/// runs and the one queued behind it, so a GPU batch stops within about half a second, while a
/// submission's cost (tens of µs) stays 1e-4 of it.
const SUBMISSION_BUDGET: Duration = Duration::from_millis(200);

/// A hardware batch is split in two sub-batches (for the overlap of read-back and integration)
/// when each half has at least this many trajectories: about what a large GPU keeps resident
/// (an H100: 132 SMs × 2 048 invocations), so each half still fills it.
const OVERLAP_HALF: usize = 1 << 18;

/// A query set for the begin and end timestamps of `passes` compute passes, and the buffers
/// they are resolved into and read from.
struct Timestamps {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    passes: u32,
}

impl Timestamps {
    /// The writes of pass `pass`'s begin timestamp (`begin`) and end timestamp (`end`), where
    /// one is asked for: a pass spread over several submissions stamps its first and its last.
    fn writes(
        &self,
        pass: u32,
        begin: bool,
        end: bool,
    ) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        (begin || end).then(|| wgpu::ComputePassTimestampWrites {
            query_set: &self.set,
            beginning_of_pass_write_index: begin.then_some(2 * pass),
            end_of_pass_write_index: end.then_some(2 * pass + 1),
        })
    }
}

/// A batch's submissions, running.
struct Submitted {
    /// When the first was encoded.
    start: Instant,
    /// Seconds the host waited for the GPU while submitting: the probe dispatch, and the
    /// submissions before the newest two.
    waited_s: f64,
    /// Trajectory-steps the dispatches cover, for the pace.
    work: f64,
    /// Per sub-batch: its submission and the mapping of its slot's read-back buffer.
    pending: Vec<(wgpu::SubmissionIndex, Mapping)>,
    /// The timestamps, copied in the last submission, and the mapping of their read buffer.
    stamps: Option<(Timestamps, Mapping)>,
}

impl GpuEvaluator {
    /// Most trajectories of `vehicle` per sub-batch for a batch of `n`: what the device and
    /// the config allow, at most [`CPU_ADAPTER_SUB_BATCH`] on a CPU adapter (so that a dispatch
    /// ends within a fraction of a second), and on a hardware adapter at most half a large
    /// batch (for the overlap).
    pub(super) fn sub_batch_limit(&self, vehicle: VehicleKind, n: usize) -> usize {
        let binding = self.gpu.binding_bytes(self.config.max_binding_bytes);
        let footprint = Footprint::of(vehicle);
        let mut max = self.gpu.max_sub_batch(footprint, binding, self.workgroup);
        if self.gpu.cpu_adapter() {
            max = max.min(CPU_ADAPTER_SUB_BATCH);
        }
        if let Some(cap) = self.config.max_sub_batch {
            max = max.min(cap);
        }
        if !self.gpu.cpu_adapter() && n >= 2 * OVERLAP_HALF {
            max = max.min(n.div_ceil(2));
        }
        max
    }

    /// Integrates `job` laid out in `subs` and reads it back; the measured time sets the pace
    /// for the next batch's K.
    pub(super) fn integrate<B: BodyLayout<N>, const N: usize>(
        &mut self,
        job: &Job<B, N>,
        subs: &[SubBatch],
        pipeline: wgpu::ComputePipeline,
    ) -> Result<Vec<B::Metrics>> {
        let footprint = Footprint::of(job.prepared.scenario.vehicle.kind());
        let sent = self.submit(subs, &pipeline, footprint)?;
        let read = self.read_back(job, subs, sent.pending, sent.waited_s)?;
        let span = sent.start.elapsed().as_secs_f64() - read.readback_s - read.metrics_s;
        let gpu_kernel_s = sent
            .stamps
            .map(|(t, mapping)| pass_seconds(&self.gpu.device, &self.gpu.queue, &t.read, mapping))
            .transpose()?;
        let kernel = gpu_kernel_s.filter(|&s| s > 0.0).unwrap_or(span);
        if sent.work > 0.0 && kernel > 0.0 {
            self.pace = Some(kernel / sent.work);
        }
        self.stats.trajectories = subs.iter().map(|s| s.trajectories.len()).sum();
        self.stats.sub_batches = subs.len();
        debug_assert_eq!(
            self.stats.trajectories,
            job.items * job.prepared.realisations()
        );
        self.stats.phases.kernel_s = read.kernel_s;
        self.stats.phases.readback_s = read.readback_s;
        self.stats.phases.metrics_s = read.metrics_s;
        self.stats.phases.gpu_kernel_s = gpu_kernel_s;
        Ok(read.metrics)
    }

    /// The submissions of every sub-batch of trajectories of `footprint` (the first preceded by
    /// a probe dispatch when the budget has no pace yet): its dispatches in submissions of about
    /// [`SUBMISSION_BUDGET`], the last ending in the copy of its tracks and bodies' sums to its
    /// read-back buffer. At most two are in flight, and a signal between them stops the batch
    /// once the GPU is done with them.
    fn submit(
        &mut self,
        subs: &[SubBatch],
        pipeline: &wgpu::ComputePipeline,
        footprint: Footprint,
    ) -> Result<Submitted> {
        let probe = self
            .steps_per_dispatch(subs[0].trajectories.len() as u32)
            .is_none();
        let ts = self.timestamps(subs.len() as u32 + probe as u32);
        let pages = &self
            .buffers
            .roads
            .as_ref()
            .expect("roads were just ensured")
            .pages;
        let start = Instant::now();
        let mut waited_s = 0.0;
        let mut work = 0.0;
        let mut pass = 0;
        let mut newest = None;
        let mut pending = Vec::with_capacity(subs.len());
        for (i, (sb, slot)) in subs.iter().zip(&self.buffers.slots).enumerate() {
            let count = sb.trajectories.len() as u32;
            let tracks = footprint.track_bytes(count as u64);
            let motions = footprint.motion_bytes(count as u64);
            let bind = self.pipelines.bind_group(
                &self.gpu.device,
                &self.buffers.vehicle,
                slot,
                &pages[sb.page],
            );
            let mut groups = count.div_ceil(self.workgroup);
            if self.config.fault == Some(Fault::OversizedDispatch) {
                groups = self
                    .gpu
                    .device
                    .limits()
                    .max_compute_workgroups_per_dimension
                    + 1;
            }
            let stamps = |pass, begin, end| ts.as_ref().and_then(|t| t.writes(pass, begin, end));
            let mut encoder = self.encoder();
            encoder.clear_buffer(&slot.tracks, 0, Some(tracks));
            if motions > 0 {
                encoder.clear_buffer(&slot.motions, 0, Some(motions));
            }
            let mut done = 0;
            if probe && i == 0 {
                let k = clamp_steps(PROBE_TRAJECTORY_STEPS / count as f64);
                self.write_control(slot, count, k);
                encode_pass(
                    &mut encoder,
                    pipeline,
                    &bind,
                    groups,
                    1,
                    stamps(pass, true, true),
                );
                pass += 1;
                let t = Instant::now();
                self.gpu
                    .wait(&self.gpu.queue.submit(Some(encoder.finish())))?;
                let s = t.elapsed().as_secs_f64();
                waited_s += s;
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
            let per_submission = self.dispatches_per_submission(count, k);
            let mut left = chunks;
            loop {
                let n = left.min(per_submission);
                let writes = stamps(pass, left == chunks, left == n);
                encode_pass(&mut encoder, pipeline, &bind, groups, n, writes);
                left -= n;
                if left == 0 {
                    break;
                }
                let index = self.gpu.queue.submit(Some(encoder.finish()));
                waited_s += self.throttle(&mut newest, index)?;
                encoder = self.encoder();
            }
            pass += 1;
            self.stats.dispatches += chunks as usize;
            self.stats.steps_per_dispatch = k;
            work += count as f64 * sb.max_total as f64;
            encoder.copy_buffer_to_buffer(&slot.tracks, 0, &slot.readback, 0, tracks);
            if motions > 0 {
                encoder.copy_buffer_to_buffer(&slot.motions, 0, &slot.readback, tracks, motions);
            }
            if let (Some(t), true) = (&ts, i + 1 == subs.len()) {
                encoder.resolve_query_set(&t.set, 0..2 * t.passes, &t.resolve, 0);
                encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, t.resolve.size());
            }
            let index = self.gpu.queue.submit(Some(encoder.finish()));
            pending.push((index.clone(), map(&slot.readback, tracks + motions)));
            waited_s += self.throttle(&mut newest, index)?;
        }
        let stamps = ts.map(|t| {
            let mapping = map(&t.read, t.read.size());
            (t, mapping)
        });
        Ok(Submitted {
            start,
            waited_s,
            work,
            pending,
            stamps,
        })
    }

    /// Dispatches of K = `k` steps over `count` trajectories that one submission holds: about
    /// [`SUBMISSION_BUDGET`] by the pace, at least one; one while nothing is measured (a fixed
    /// K's first batch).
    fn dispatches_per_submission(&self, count: u32, k: u32) -> u32 {
        let Some(pace) = self.pace else {
            return 1;
        };
        let dispatch_s = pace * count as f64 * k as f64;
        (SUBMISSION_BUDGET.as_secs_f64() / dispatch_s).clamp(1.0, u32::MAX as f64) as u32
    }

    /// After submitting `index`: waits for the submission before it (`newest` holds it, and then
    /// `index`), so that at most two are in flight; once a signal asks, waits for `index` too
    /// and stops. Returns the seconds waited.
    fn throttle(
        &self,
        newest: &mut Option<wgpu::SubmissionIndex>,
        index: wgpu::SubmissionIndex,
    ) -> Result<f64> {
        let t = Instant::now();
        if let Some(before) = newest.replace(index.clone()) {
            self.gpu.wait(&before)?;
        }
        if crate::signal::raised() {
            // Nothing of this batch runs on behind the error.
            self.gpu.wait(&index)?;
            crate::signal::check()?;
        }
        Ok(t.elapsed().as_secs_f64())
    }

    /// K for a sub-batch of `count` trajectories: fixed, or from the budget and the pace of the
    /// last dispatches (at most [`CPU_ADAPTER_STEPS`] on a CPU adapter); None when the budget has
    /// nothing measured yet (probe first).
    fn steps_per_dispatch(&self, count: u32) -> Option<u32> {
        let (budget, most) = match self.config.steps_per_dispatch {
            StepsPerDispatch::Fixed(k) => return Some(k),
            StepsPerDispatch::Auto if self.gpu.cpu_adapter() => {
                (DISPATCH_BUDGET, CPU_ADAPTER_STEPS)
            }
            StepsPerDispatch::Auto => (DISPATCH_BUDGET, MAX_STEPS_PER_DISPATCH),
            StepsPerDispatch::Budget(b) => (b, MAX_STEPS_PER_DISPATCH),
        };
        let k = clamp_steps(budget.as_secs_f64() / (self.pace? * count as f64));
        Some(k.min(most))
    }

    /// Begin and end timestamps for `passes` compute passes, where the device has them.
    fn timestamps(&self, passes: u32) -> Option<Timestamps> {
        let device = &self.gpu.device;
        if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            return None;
        }
        let set = device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("passes"),
            ty: wgpu::QueryType::Timestamp,
            count: 2 * passes,
        });
        let buf = |label, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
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
        self.gpu
            .device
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
        self.gpu
            .queue
            .write_buffer(&slot.control, 0, bytemuck::bytes_of(&control));
    }
}

/// Encodes `dispatches` dispatches of `groups` workgroups as one compute pass, with the
/// timestamps `writes`.
fn encode_pass(
    encoder: &mut wgpu::CommandEncoder,
    pipeline: &wgpu::ComputePipeline,
    bind: &wgpu::BindGroup,
    groups: u32,
    dispatches: u32,
    writes: Option<wgpu::ComputePassTimestampWrites<'_>>,
) {
    let mut cp = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
        label: Some("integrate"),
        timestamp_writes: writes,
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
