//! How a batch is laid out on the GPU: road tables packed into pages of at most one binding
//! (each road's tables under every corner together), trajectories ordered so that a workgroup
//! mostly shares (speed, road), and cut into sub-batches that fit one binding and one dispatch.

use super::layout;
use crate::batch::{CornerDesigns, Item, Prepared};
use crate::error::{Error, Result};
use crate::sim::kernel;

/// Identifies the road tables uploaded: the Prepared's unique id (its tables never change after
/// `prepare`) and the page limit they were packed for.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RoadKey {
    id: u64,
    limit: u64,
}

impl RoadKey {
    pub fn of(prepared: &Prepared, limit: u64) -> Self {
        RoadKey {
            id: prepared.id,
            limit,
        }
    }
}

/// Where each (speed, road) table lies: `pages[p]` lists its tables in order, `loc[speed][road]`
/// gives (page, index of the first sample in the page). A table is the road under every
/// corner, one after the other: the front's, then (the half car) the rear's.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RoadLayout {
    pub pages: Vec<Vec<(usize, usize)>>,
    pub loc: Vec<Vec<(usize, u32)>>,
}

/// Speeds ordered by decreasing run length, so that the longest runs start first.
fn speed_order(prepared: &Prepared) -> Vec<usize> {
    let mut order: Vec<usize> = (0..prepared.grids.len()).collect();
    order.sort_by_key(|&s| std::cmp::Reverse(prepared.grids[s].total_steps()));
    order
}

impl RoadLayout {
    /// Packs the tables greedily into pages of at most `limit` bytes.
    pub fn pack(prepared: &Prepared, limit: u64) -> Result<Self> {
        let cap = (limit / 4) as usize;
        let corners = prepared.scenario.corners();
        let mut pages: Vec<Vec<(usize, usize)>> = vec![Vec::new()];
        let mut loc = vec![vec![(0usize, 0u32); prepared.realisations()]; prepared.grids.len()];
        let mut used = 0usize;
        // The first table always starts page 0, so the first page is never empty.
        for speed in speed_order(prepared) {
            for (road, table) in prepared.samples()[speed].iter().enumerate() {
                let len = table.len() * corners;
                if len > cap {
                    return Err(Error::Gpu(format!(
                        "the road table at {} m/s has {len} samples under its corners ({:.1} MiB in f32), more than one GPU binding holds ({:.1} MiB): use a larger dt or a shorter road, or the CPU backend",
                        prepared.scenario.speeds[speed],
                        len as f64 * 4.0 / 1048576.0,
                        limit as f64 / 1048576.0
                    )));
                }
                if used + len > cap {
                    pages.push(Vec::new());
                    used = 0;
                }
                loc[speed][road] = (pages.len() - 1, used as u32);
                pages.last_mut().unwrap().push((speed, road));
                used += len;
            }
        }
        Ok(RoadLayout { pages, loc })
    }

    /// The f32 samples of one page, tables one after the other, each the road under every
    /// corner in turn.
    pub fn page_samples(&self, prepared: &Prepared, tables: &[(usize, usize)]) -> Vec<f32> {
        let corners = 0..prepared.scenario.corners();
        let table = |c: usize, (s, r): (usize, usize)| &prepared.corner_samples(c)[s][r];
        let len = tables
            .iter()
            .map(|&t| table(0, t).len() * corners.len())
            .sum();
        let mut out = Vec::with_capacity(len);
        for &t in tables {
            for c in corners.clone() {
                out.extend(table(c, t).iter().map(|&z| z as f32));
            }
        }
        out
    }
}

/// Checks that the grid fits the shader's u32 counters.
pub fn check_sizes(prepared: &Prepared) -> Result<()> {
    for (g, &v) in prepared.grids.iter().zip(&prepared.scenario.speeds) {
        if 2 * g.total_steps() + 1 > u32::MAX as u64 {
            return Err(Error::Gpu(format!(
                "{} steps at {v} m/s: the GPU path counts steps in 32 bits",
                g.total_steps()
            )));
        }
    }
    Ok(())
}

/// Trajectories that read one road page and fit one binding and one dispatch.
#[derive(Clone, Debug)]
pub struct SubBatch {
    pub page: usize,
    /// Position of the first trajectory in the batch's GPU order (for error messages).
    pub first: usize,
    pub trajectories: Vec<layout::Trajectory>,
    /// Each trajectory's corners in turn (the vehicle's count of them a trajectory).
    pub corners: Vec<layout::Corner>,
    /// Per trajectory: (result index `item * realisations + road`, speed index).
    pub outputs: Vec<(usize, usize)>,
    /// Longest run of the sub-batch, steps: it needs ceil(max_total / K) dispatches.
    pub max_total: u32,
}

impl SubBatch {
    /// A sub-batch of page `page` whose first trajectory will be the batch's `first`.
    fn empty(page: usize, first: usize) -> Self {
        SubBatch {
            page,
            first,
            trajectories: Vec::new(),
            corners: Vec::new(),
            outputs: Vec::new(),
            max_total: 0,
        }
    }
}

/// Orders the trajectories page by page, and within a page by (speed, road) table, the items
/// of the table's speed together (so a workgroup shares a speed and mostly a road), cuts them
/// into sub-batches of at most `max` trajectories and, given `interleave` (a CPU adapter's
/// workgroup size), interleaves each sub-batch's workgroups across speeds (see
/// [`interleave_workgroups`]).
pub fn sub_batches<D: CornerDesigns<N>, const N: usize>(
    prepared: &Prepared,
    items: &[Item<D>],
    roads: &RoadLayout,
    max: usize,
    interleave: Option<usize>,
) -> Vec<SubBatch> {
    let sc = &prepared.scenario;
    let realisations = prepared.realisations();
    let mut by_speed = vec![Vec::new(); prepared.grids.len()];
    for (i, it) in items.iter().enumerate() {
        by_speed[it.speed].push(i);
    }
    let lanes: Vec<[kernel::Lane<f32>; N]> = items
        .iter()
        .map(|it| {
            (it.design.corners()).map(|design| kernel::Lane::new(sc.model, &sc.damper, &design))
        })
        .collect();
    // One cascade per grid: its coefficients depend on the step.
    let weightings: Vec<kernel::Weighting<f32>> = prepared
        .grids
        .iter()
        .map(|g| kernel::Weighting::new(g.dt))
        .collect();
    let mut out: Vec<SubBatch> = Vec::new();
    let mut first = 0usize;
    for (p, tables) in roads.pages.iter().enumerate() {
        let mut cur = SubBatch::empty(p, first);
        for &(speed, road) in tables {
            let grid = &prepared.grids[speed];
            let (_, offset) = roads.loc[speed][road];
            // The road under corner c follows the tables of the corners before it.
            let table = 2 * grid.total_steps() as u32 + 1;
            for &i in &by_speed[speed] {
                let total = grid.total_steps() as u32;
                cur.corners.extend((0..N).map(|c| layout::Corner {
                    lane: lanes[i][c],
                    road: offset + c as u32 * table,
                }));
                cur.trajectories.push(layout::Trajectory {
                    wk: weightings[speed],
                    h: grid.dt as f32,
                    total,
                    warm: grid.warm_steps as u32,
                    // A period beyond u32::MAX steps is beyond every trajectory's steps
                    // (`check_sizes`): the same one sample at the start.
                    control_steps: u32::try_from(grid.control_steps).unwrap_or(u32::MAX),
                });
                cur.outputs.push((i * realisations + road, speed));
                cur.max_total = cur.max_total.max(total);
                first += 1;
                if cur.trajectories.len() == max {
                    out.push(std::mem::replace(&mut cur, SubBatch::empty(p, first)));
                }
            }
        }
        if !cur.trajectories.is_empty() {
            out.push(cur);
        }
    }
    if let Some(workgroup) = interleave {
        for sb in &mut out {
            interleave_workgroups(sb, workgroup, N);
        }
    }
    out
}

/// Reorders a sub-batch's workgroups (runs of `workgroup` trajectories, each mostly one speed)
/// round-robin over the speeds, longest runs first in each round; the last, partial workgroup
/// stays last. lavapipe hands each of its threads one contiguous range of a dispatch's
/// workgroups: grouped by speed, the late dispatches (only the slowest speed still running)
/// kept one thread busy and the other idle (W1: 1.4 of 2 cores used). Real GPUs schedule
/// workgroups dynamically and do not mind the order. Each trajectory keeps its `corners`
/// corners.
fn interleave_workgroups(sb: &mut SubBatch, workgroup: usize, corners: usize) {
    let n = sb.trajectories.len();
    let full = n / workgroup;
    let mut rank_in_speed = std::collections::HashMap::new();
    let mut groups: Vec<(usize, u32, usize)> = (0..full)
        .map(|g| {
            let speed = sb.outputs[g * workgroup].1;
            let rank = rank_in_speed.entry(speed).or_insert(0);
            *rank += 1;
            (*rank, sb.trajectories[g * workgroup].total, g)
        })
        .collect();
    groups.sort_by_key(|&(rank, total, g)| (rank, std::cmp::Reverse(total), g));
    let order = groups
        .iter()
        .flat_map(|&(_, _, g)| g * workgroup..(g + 1) * workgroup)
        .chain(full * workgroup..n);
    let order: Vec<usize> = order.collect();
    sb.corners = (order.iter())
        .flat_map(|&t| &sb.corners[t * corners..(t + 1) * corners])
        .copied()
        .collect();
    (sb.trajectories, sb.outputs) = (order.iter())
        .map(|&t| (sb.trajectories[t], sb.outputs[t]))
        .unzip();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Workgroups of 2: three of speed 0 (longest), two of speed 1, one of speed 2 and a partial
    /// one; interleaved round-robin, longest first in each round, the partial one last, and
    /// every trajectory kept with its output and its two corners.
    #[test]
    fn workgroups_interleave_across_speeds() {
        let speeds = [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2];
        let totals = [300, 200, 100];
        let mut sb = SubBatch {
            page: 0,
            first: 0,
            trajectories: speeds
                .iter()
                .map(|&s| layout::Trajectory {
                    total: totals[s],
                    ..bytemuck::Zeroable::zeroed()
                })
                .collect(),
            // Two corners a trajectory, whose roads name it and the corner.
            corners: (0..2 * speeds.len() as u32)
                .map(|k| layout::Corner {
                    road: k,
                    ..bytemuck::Zeroable::zeroed()
                })
                .collect(),
            outputs: speeds.iter().enumerate().map(|(i, &s)| (i, s)).collect(),
            max_total: 300,
        };
        interleave_workgroups(&mut sb, 2, 2);
        let order: Vec<usize> = sb.outputs.iter().map(|o| o.0).collect();
        assert_eq!(order, [0, 1, 6, 7, 10, 11, 2, 3, 8, 9, 4, 5, 12]);
        for (t, o) in sb.trajectories.iter().zip(&sb.outputs) {
            assert_eq!(t.total, totals[o.1]);
        }
        let roads: Vec<u32> = sb.corners.iter().map(|c| c.road).collect();
        let expected: Vec<u32> = (order.iter())
            .flat_map(|&t| [2 * t as u32, 2 * t as u32 + 1])
            .collect();
        assert_eq!(roads, expected);
    }
}
