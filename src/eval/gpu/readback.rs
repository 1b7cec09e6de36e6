//! Reading a batch back: each sub-batch's tracks and bodies' sums are mapped once its
//! submission is done, their step counters checked (a short count is an [`Error::Gpu`]: a
//! dispatch was cut short or not run) and their sums turned into the vehicle's metrics by the
//! CPU reference's own [`Measure`], in parallel, while the GPU integrates the next sub-batch.

use super::config::Fault;
use super::layout::{self, BodyLayout, Footprint};
use super::plan::SubBatch;
use super::{GpuEvaluator, Job};
use crate::error::{Error, Result};
use crate::sim::block::{Accumulator, LaneSums, MotionSums};
use rayon::prelude::*;
use std::sync::mpsc;
use std::time::Instant;

/// The callback outcome of one `map_async`.
pub(super) type Mapping = mpsc::Receiver<std::result::Result<(), wgpu::BufferAsyncError>>;

/// Maps the first `bytes` of `buffer` for reading once the GPU is done with it.
pub(super) fn map(buffer: &wgpu::Buffer, bytes: u64) -> Mapping {
    let (tx, rx) = mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, 0..bytes, move |r| {
        let _ = tx.send(r);
    });
    rx
}

/// The outcome of a `map_async` whose submission is done: its callback normally ran in the
/// wait; if not, after one more poll.
fn mapped(device: &wgpu::Device, rx: Mapping) -> Result<()> {
    let r = match rx.try_recv() {
        Ok(r) => r,
        Err(_) => {
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| Error::Gpu(format!("waiting for the GPU: {e}")))?;
            rx.try_recv().map_err(|_| {
                Error::Gpu(
                    "reading the results back: the GPU finished but a buffer was not mapped".into(),
                )
            })?
        }
    };
    r.map_err(|e| Error::Gpu(format!("reading the results back: {e}")))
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

/// The seconds of the compute passes by the begin and end timestamps in `read`, once its
/// mapping is done.
pub(super) fn pass_seconds(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    read: &wgpu::Buffer,
    mapping: Mapping,
) -> Result<f64> {
    mapped(device, mapping)?;
    let stamps: Vec<u64> = read_mapped(read, read.size())?;
    let period = queue.get_timestamp_period() as f64 * 1e-9;
    Ok(stamps
        .chunks(2)
        .map(|p| p[1].saturating_sub(p[0]) as f64 * period)
        .sum())
}

/// The metrics of a batch and the host's seconds reading it back.
pub(super) struct ReadBack<M> {
    pub metrics: Vec<M>,
    /// Waiting for the GPU, added to the seconds the batch had waited before.
    pub kernel_s: f64,
    pub readback_s: f64,
    pub metrics_s: f64,
}

impl GpuEvaluator {
    /// Waits for each sub-batch's submission of `job` in order (`pending`: its index and the
    /// mapping of its slot's read-back buffer), reads it back and reduces it; `kernel_s`: the
    /// seconds the host already waited for the GPU in this batch.
    pub(super) fn read_back<B: BodyLayout<N>, const N: usize>(
        &mut self,
        job: &Job<B, N>,
        subs: &[SubBatch],
        pending: Vec<(wgpu::SubmissionIndex, Mapping)>,
        mut kernel_s: f64,
    ) -> Result<ReadBack<B::Metrics>> {
        let footprint = Footprint::of(job.prepared.scenario.vehicle.kind());
        let mut out = vec![B::Metrics::default(); job.items * job.prepared.realisations()];
        let (mut readback_s, mut metrics_s) = (0.0, 0.0);
        let slots = &self.buffers.slots;
        for ((sb, slot), (index, mapping)) in subs.iter().zip(slots).zip(pending) {
            let t = Instant::now();
            self.gpu.wait(&index)?;
            mapped(&self.gpu.device, mapping)?;
            kernel_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let count = sb.trajectories.len() as u64;
            let raw: Vec<u8> = read_mapped(&slot.readback, footprint.readback_bytes(count))?;
            let (tracks, motions) = raw.split_at(footprint.track_bytes(count) as usize);
            let tracks: Vec<layout::Track> = bytemuck::pod_collect_to_vec(tracks);
            let motions: Vec<MotionSums<f32>> = bytemuck::pod_collect_to_vec(motions);
            readback_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let read = Read {
                tracks: &tracks,
                motions: &motions,
            };
            self.stats.compensated += self.reduce(job, sb, read, &mut out)?;
            metrics_s += t.elapsed().as_secs_f64();
        }
        Ok(ReadBack {
            metrics: out,
            kernel_s,
            readback_s,
            metrics_s,
        })
    }

    /// Checks every step counter of a sub-batch of `job` and turns its sums into metrics as the
    /// vehicle's body measures them, in parallel, at each trajectory's result index in `out`;
    /// returns how many trajectories have a non-zero compensation word.
    fn reduce<B: BodyLayout<N>, const N: usize>(
        &self,
        job: &Job<B, N>,
        sb: &SubBatch,
        read: Read,
        out: &mut [B::Metrics],
    ) -> Result<usize> {
        let (prepared, chassis) = (job.prepared, job.chassis);
        let roads_n = prepared.realisations();
        let extra = u64::from(self.config.fault == Some(Fault::ExpectExtraStep));
        let reduced: Vec<(B::Metrics, bool)> = (0..sb.outputs.len())
            .into_par_iter()
            .map(|t| {
                let (index, speed) = sb.outputs[t];
                let grid = &prepared.grids[speed];
                let expected = grid.total_steps() + extra;
                let corners: [layout::Track; N] = read.tracks[t * N..(t + 1) * N]
                    .try_into()
                    .expect("N tracks a trajectory");
                if let Some(short) = corners.iter().find(|c| c.steps as u64 != expected) {
                    return Err(Error::Gpu(format!(
                        "trajectory {} of {} (item {}, speed {} m/s, road {}) did {} steps, expected {}: the GPU run is incomplete (a dispatch cut short or not run), its results are discarded",
                        sb.first + t,
                        job.items * roads_n,
                        index / roads_n,
                        prepared.scenario.speeds[speed],
                        index % roads_n,
                        short.steps,
                        expected
                    )));
                }
                let acc: [Accumulator<f32>; N] = corners.map(|c| c.acc);
                // A vehicle without a body of its own has no sums of it, and reads none.
                let motion = read.motions.get(t).copied();
                let sums = LaneSums {
                    corners: &acc,
                    ends: &corners.map(|c| c.state),
                    motion: &motion.unwrap_or_else(bytemuck::Zeroable::zeroed),
                    lane: 0,
                };
                let m = chassis.body.metrics::<f32>(job.set, grid, &chassis.shared, &sums);
                let compensated = acc.iter().any(|a| {
                    [a.sprung, a.weighted, a.tyre, a.travel]
                        .iter()
                        .any(|s| s[1] != 0.0)
                });
                Ok((m, compensated))
            })
            .collect::<Result<_>>()?;
        for (&(m, _), &(index, _)) in reduced.iter().zip(&sb.outputs) {
            out[index] = m;
        }
        Ok(reduced.iter().filter(|r| r.1).count())
    }
}

/// One sub-batch as read back: each trajectory's corners' tracks in turn, and its body's sums
/// where it has a body.
#[derive(Clone, Copy)]
struct Read<'a> {
    tracks: &'a [layout::Track],
    motions: &'a [MotionSums<f32>],
}
