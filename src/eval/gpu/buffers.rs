//! What the evaluator keeps on the GPU between batches: the `Shared` uniform, one slot of
//! buffers per sub-batch, which only grow, and two caches.
//!
//! - The road tables (f32) are uploaded once per [`Prepared`], keyed by the Prepared's unique
//!   id (its tables never change after `prepare`) and the page limit they were packed for
//!   ([`RoadKey`]): the GA's repeated batches upload only the per-item parameters.
//! - The batch layout (the plan and the uploaded trajectories) is kept while the Prepared, the
//!   items and the limits are unchanged: a repeated batch uploads nothing.

use super::device::Gpu;
use super::layout::{CONTROL_BYTES, SHARED_BYTES, TRACK_BYTES, TRAJECTORY_BYTES};
use super::plan::{self, RoadKey, RoadLayout, SubBatch};
use super::RunStats;
use crate::batch::{Item, Prepared};
use crate::error::Result;
use crate::sim::kernel;
use std::time::Instant;

/// Most bytes staged for upload before the host waits for the GPU to take them: wgpu keeps
/// each `write_buffer`'s staging copy until its submission is done, and the roads of a 10⁶
/// trajectory batch are gigabytes.
const UPLOAD_STAGE: usize = 256 << 20;

/// The buffers of one sub-batch, grown as needed and reused.
pub(super) struct Slot {
    capacity: u64,
    pub control: wgpu::Buffer,
    pub trajectories: wgpu::Buffer,
    pub tracks: wgpu::Buffer,
    pub readback: wgpu::Buffer,
}

/// The road tables of one Prepared, in f32, packed into pages.
pub(super) struct RoadCache {
    key: RoadKey,
    layout: RoadLayout,
    pub pages: Vec<wgpu::Buffer>,
}

/// What a batch layout depends on.
#[derive(Clone, Debug, PartialEq)]
struct BatchKey {
    roads: RoadKey,
    items: Vec<Item>,
    max_sub_batch: usize,
    interleave: Option<usize>,
}

/// The last batch's sub-batches, whose trajectories are in the slots of the same index.
pub(super) struct BatchLayout {
    key: BatchKey,
    pub subs: Vec<SubBatch>,
}

/// The buffers and caches of one evaluator.
pub(super) struct Buffers {
    pub shared: wgpu::Buffer,
    pub slots: Vec<Slot>,
    pub roads: Option<RoadCache>,
    pub batch: Option<BatchLayout>,
}

impl Buffers {
    /// The `Shared` uniform; everything else comes with the first batch.
    pub fn new(device: &wgpu::Device) -> Self {
        let shared = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shared"),
            size: SHARED_BYTES,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Buffers {
            shared,
            slots: Vec::new(),
            roads: None,
            batch: None,
        }
    }

    /// Forgets every slot and cache (after a GPU error, whatever state they are in).
    pub fn clear(&mut self) {
        self.slots.clear();
        self.roads = None;
        self.batch = None;
    }

    /// Writes the scenario's `Shared` uniform.
    pub fn write_shared(&self, gpu: &Gpu, prepared: &Prepared, stats: &mut RunStats) {
        let sc = &prepared.scenario;
        let car = sc
            .quarter_car()
            .expect("check_items refuses the half car's scenario for its items");
        let shared = kernel::Shared::<f32>::new(car, &sc.damper);
        gpu.queue
            .write_buffer(&self.shared, 0, bytemuck::bytes_of(&shared));
        stats.bytes_uploaded += SHARED_BYTES;
    }

    /// Makes sure the Prepared's roads are on the GPU in pages of at most `limit` bytes;
    /// returns whether they were uploaded.
    pub fn ensure_roads(
        &mut self,
        gpu: &Gpu,
        prepared: &Prepared,
        limit: u64,
        stats: &mut RunStats,
    ) -> Result<bool> {
        let key = RoadKey::of(prepared, limit);
        if self.roads.as_ref().is_some_and(|c| c.key == key) {
            return Ok(false);
        }
        self.roads = None;
        let layout = RoadLayout::pack(prepared, limit)?;
        let mut pages = Vec::with_capacity(layout.pages.len());
        for (p, tables) in layout.pages.iter().enumerate() {
            let data = layout.page_samples(prepared, tables);
            let buf = gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(&format!("road page {p}")),
                size: (data.len() as u64 * 4).max(16),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            upload(gpu, &buf, bytemuck::cast_slice(&data))?;
            stats.bytes_uploaded += data.len() as u64 * 4;
            pages.push(buf);
        }
        self.roads = Some(RoadCache { key, layout, pages });
        Ok(true)
    }

    /// Makes sure the slots hold this batch's layout, in sub-batches of at most `max`
    /// trajectories (workgroups of `interleave` interleaved, see [`plan::sub_batches`]);
    /// returns whether the previous one was reused (same Prepared, items and limits: nothing
    /// planned, nothing uploaded).
    pub fn ensure_layout(
        &mut self,
        gpu: &Gpu,
        prepared: &Prepared,
        items: &[Item],
        max: usize,
        interleave: Option<usize>,
        stats: &mut RunStats,
    ) -> bool {
        let roads = self.roads.as_ref().expect("roads are ensured first");
        let key = BatchKey {
            roads: roads.key.clone(),
            items: items.to_vec(),
            max_sub_batch: max,
            interleave,
        };
        if self.batch.as_ref().is_some_and(|l| l.key == key) {
            return true;
        }
        self.batch = None;
        let t = Instant::now();
        let subs = plan::sub_batches(prepared, items, &roads.layout, max, key.interleave);
        stats.phases.plan_s = t.elapsed().as_secs_f64();
        let t = Instant::now();
        for (i, sb) in subs.iter().enumerate() {
            self.ensure_slot(&gpu.device, i, sb.trajectories.len() as u64, max as u64);
            gpu.queue.write_buffer(
                &self.slots[i].trajectories,
                0,
                bytemuck::cast_slice(&sb.trajectories),
            );
            stats.bytes_uploaded += sb.trajectories.len() as u64 * TRAJECTORY_BYTES;
        }
        stats.phases.upload_s += t.elapsed().as_secs_f64();
        self.batch = Some(BatchLayout { key, subs });
        false
    }

    /// Makes sure slot `i` holds at least `count` trajectories: a slot that grows at least
    /// doubles, up to `max`.
    fn ensure_slot(&mut self, device: &wgpu::Device, i: usize, count: u64, max: u64) {
        if i < self.slots.len() && self.slots[i].capacity >= count {
            return;
        }
        let old = self.slots.get(i).map_or(0, |s| s.capacity);
        let capacity = count.max(old.saturating_mul(2)).min(max).max(count);
        let buf = |label: &str, size: u64, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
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
}

/// Writes `data` to `buffer` in pieces of [`UPLOAD_STAGE`], waiting for each piece of a
/// larger write to be taken.
fn upload(gpu: &Gpu, buffer: &wgpu::Buffer, data: &[u8]) -> Result<()> {
    for (i, piece) in data.chunks(UPLOAD_STAGE).enumerate() {
        gpu.queue
            .write_buffer(buffer, (i * UPLOAD_STAGE) as u64, piece);
        if data.len() > UPLOAD_STAGE {
            gpu.wait(&gpu.queue.submit([]))?;
        }
    }
    Ok(())
}
