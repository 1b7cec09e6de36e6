//! What the evaluator keeps on the GPU between batches: the vehicle's buffers (each corner's
//! `Shared`, the body), one slot of buffers per sub-batch, which only grow, and two caches.
//!
//! - The road tables (f32) are uploaded once per [`Prepared`], keyed by the Prepared's unique
//!   id (its tables never change after `prepare`) and the page limit they were packed for
//!   ([`RoadKey`]): the GA's repeated batches upload only the per-item parameters.
//! - The batch layout (the plan and the uploaded trajectories) is kept while the Prepared, the
//!   vehicle, the items and the limits are unchanged: a repeated batch uploads nothing, and a
//!   batch of another vehicle is laid out anew.

use super::device::Gpu;
use super::layout::{
    Footprint, BODY_BYTES, CONTROL_BYTES, CORNER_BYTES, MOTION_BYTES, SHARED_BYTES,
    TRAJECTORY_BYTES,
};
use super::plan::{self, RoadKey, RoadLayout, SubBatch};
use super::RunStats;
use crate::batch::{CornerDesigns, Item, Prepared};
use crate::error::Result;
use crate::model::{Design, VehicleKind};
use crate::sim::kernel;
use std::time::Instant;

/// Most bytes staged for upload before the host waits for the GPU to take them: wgpu keeps
/// each `write_buffer`'s staging copy until its submission is done, and the roads of a 10⁶
/// trajectory batch are gigabytes.
const UPLOAD_STAGE: usize = 256 << 20;

/// The buffers of one sub-batch, grown as needed and reused.
pub(super) struct Slot {
    /// Trajectories it holds, of the vehicle of `footprint`.
    capacity: u64,
    footprint: Footprint,
    pub control: wgpu::Buffer,
    pub trajectories: wgpu::Buffer,
    pub corners: wgpu::Buffer,
    pub tracks: wgpu::Buffer,
    /// The bodies' sums (one entry, never read, for a vehicle without a body).
    pub motions: wgpu::Buffer,
    /// The tracks, then the bodies' sums.
    pub readback: wgpu::Buffer,
}

/// The batch's vehicle: each corner's `Shared` (room for the most corners of any vehicle) and
/// the body that joins them.
pub(super) struct VehicleBuffers {
    pub shared: wgpu::Buffer,
    pub body: wgpu::Buffer,
}

/// The road tables of one Prepared, in f32, packed into pages.
pub(super) struct RoadCache {
    key: RoadKey,
    layout: RoadLayout,
    pub pages: Vec<wgpu::Buffer>,
}

/// What a batch layout depends on: the vehicle, so that one layout never serves a batch of
/// another, and each item's speed and corner designs.
#[derive(Clone, Debug, PartialEq)]
struct BatchKey {
    roads: RoadKey,
    vehicle: VehicleKind,
    speeds: Vec<usize>,
    designs: Vec<Design>,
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
    pub vehicle: VehicleBuffers,
    pub slots: Vec<Slot>,
    pub roads: Option<RoadCache>,
    pub batch: Option<BatchLayout>,
}

impl Buffers {
    /// The vehicle's buffers; everything else comes with the first batch.
    pub fn new(device: &wgpu::Device) -> Self {
        let most_corners = <VehicleKind as clap::ValueEnum>::value_variants()
            .iter()
            .map(|v| v.corners() as u64)
            .max()
            .unwrap_or(1);
        let buf = |label, size, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let vehicle = VehicleBuffers {
            shared: buf(
                "shared",
                most_corners * SHARED_BYTES,
                wgpu::BufferUsages::UNIFORM,
            ),
            body: buf("body", BODY_BYTES, wgpu::BufferUsages::STORAGE),
        };
        Buffers {
            vehicle,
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

    /// Writes the batch's vehicle: each corner's `Shared` and the body's bytes (none for a
    /// body the shader never reads).
    pub fn write_vehicle<const N: usize>(
        &self,
        gpu: &Gpu,
        shared: &[kernel::Shared<f32>; N],
        body: &[u8],
        stats: &mut RunStats,
    ) {
        let corners = bytemuck::cast_slice(shared);
        gpu.queue.write_buffer(&self.vehicle.shared, 0, corners);
        if !body.is_empty() {
            gpu.queue.write_buffer(&self.vehicle.body, 0, body);
        }
        stats.bytes_uploaded += (corners.len() + body.len()) as u64;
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
    /// returns whether the previous one was reused (same Prepared, vehicle, items and limits:
    /// nothing planned, nothing uploaded).
    pub fn ensure_layout<D: CornerDesigns<N>, const N: usize>(
        &mut self,
        gpu: &Gpu,
        prepared: &Prepared,
        items: &[Item<D>],
        max: usize,
        interleave: Option<usize>,
        stats: &mut RunStats,
    ) -> bool {
        let roads = self.roads.as_ref().expect("roads are ensured first");
        let vehicle = prepared.scenario.vehicle.kind();
        let footprint = Footprint::of(vehicle);
        let key = BatchKey {
            roads: roads.key.clone(),
            vehicle,
            speeds: items.iter().map(|it| it.speed).collect(),
            designs: items.iter().flat_map(|it| it.design.corners()).collect(),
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
            let count = sb.trajectories.len() as u64;
            self.ensure_slot(&gpu.device, i, count, max as u64, footprint);
            let slot = &self.slots[i];
            let queue = &gpu.queue;
            queue.write_buffer(
                &slot.trajectories,
                0,
                bytemuck::cast_slice(&sb.trajectories),
            );
            queue.write_buffer(&slot.corners, 0, bytemuck::cast_slice(&sb.corners));
            stats.bytes_uploaded +=
                count * TRAJECTORY_BYTES + sb.corners.len() as u64 * CORNER_BYTES;
        }
        stats.phases.upload_s += t.elapsed().as_secs_f64();
        self.batch = Some(BatchLayout { key, subs });
        false
    }

    /// Makes sure slot `i` holds at least `count` trajectories of `footprint`: a slot that
    /// grows at least doubles, up to `max`; one of another vehicle is made anew.
    fn ensure_slot(
        &mut self,
        device: &wgpu::Device,
        i: usize,
        count: u64,
        max: u64,
        footprint: Footprint,
    ) {
        let fits = |s: &Slot| s.footprint == footprint && s.capacity >= count;
        if self.slots.get(i).is_some_and(fits) {
            return;
        }
        let old = (self.slots.get(i))
            .filter(|s| s.footprint == footprint)
            .map_or(0, |s| s.capacity);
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
            footprint,
            control: buf("control", CONTROL_BYTES, U::UNIFORM | U::COPY_DST),
            trajectories: buf(
                "trajectories",
                capacity * TRAJECTORY_BYTES,
                U::STORAGE | U::COPY_DST,
            ),
            corners: buf(
                "corners",
                capacity * footprint.corners * CORNER_BYTES,
                U::STORAGE | U::COPY_DST,
            ),
            tracks: buf(
                "tracks",
                footprint.track_bytes(capacity),
                U::STORAGE | U::COPY_SRC | U::COPY_DST,
            ),
            motions: buf(
                "motions",
                footprint.motion_bytes(capacity).max(MOTION_BYTES),
                U::STORAGE | U::COPY_SRC | U::COPY_DST,
            ),
            readback: buf(
                "readback",
                footprint.readback_bytes(capacity),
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
