//! Reading a batch back: each sub-batch's tracks are mapped once its submission is done, their
//! step counters checked (a short count is an [`Error::Gpu`]: a dispatch was cut short or not
//! run) and their sums turned into [`Metrics`] in parallel, while the GPU integrates the next
//! sub-batch.

use super::config::Fault;
use super::layout::{self, TRACK_BYTES};
use super::plan::SubBatch;
use super::GpuEvaluator;
use crate::batch::{Item, MetricSet, Prepared};
use crate::error::{Error, Result};
use crate::model::Metrics;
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
pub(super) struct ReadBack {
    pub metrics: Vec<Metrics>,
    /// Waiting for the GPU, added to the seconds the batch had waited before.
    pub kernel_s: f64,
    pub readback_s: f64,
    pub metrics_s: f64,
}

impl GpuEvaluator {
    /// Waits for each sub-batch's submission in order (`pending`: its index and the mapping of
    /// its slot's read-back buffer), reads it back and reduces it; `kernel_s`: the seconds the
    /// host already waited for the GPU in this batch.
    pub(super) fn read_back(
        &mut self,
        prepared: &Prepared,
        items: &[Item],
        subs: &[SubBatch],
        set: MetricSet,
        pending: Vec<(wgpu::SubmissionIndex, Mapping)>,
        mut kernel_s: f64,
    ) -> Result<ReadBack> {
        let mut out = vec![Metrics::default(); items.len() * prepared.realisations()];
        let (mut readback_s, mut metrics_s) = (0.0, 0.0);
        let slots = &self.buffers.slots;
        for ((sb, slot), (index, mapping)) in subs.iter().zip(slots).zip(pending) {
            let t = Instant::now();
            self.gpu.wait(&index)?;
            mapped(&self.gpu.device, mapping)?;
            kernel_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            let bytes = sb.trajectories.len() as u64 * TRACK_BYTES;
            let tracks: Vec<layout::Track> = read_mapped(&slot.readback, bytes)?;
            readback_s += t.elapsed().as_secs_f64();
            let t = Instant::now();
            self.stats.compensated += self.reduce(prepared, items, sb, &tracks, set, &mut out)?;
            metrics_s += t.elapsed().as_secs_f64();
        }
        Ok(ReadBack {
            metrics: out,
            kernel_s,
            readback_s,
            metrics_s,
        })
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
        let car = (prepared.scenario.quarter_car())
            .expect("check_items refuses the half car's scenario for its items");
        let sprung_mass = f64::from(car.sprung_mass as f32);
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
