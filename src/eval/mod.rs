//! Evaluators: the CPU reference and the GPU path, behind one trait over one batch layout.

pub mod cpu;
pub mod gpu;
pub mod select;

use crate::batch::{check_results_of, Chunked, Item, MetricSet, Prepared};
use crate::error::Result;
use crate::model::{HalfCarDesign, HalfCarMetrics, Metrics};
pub use select::Backend;
use serde::Serialize;

/// Host wall time of each phase of a batch, s, and the GPU's own time for its compute passes
/// where the adapter has timestamp queries. Phases that overlap (the host reducing one
/// sub-batch while the GPU integrates the next) count once, where the host spent the time, so
/// `kernel_s` is the time the host waited for the GPU.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Phases {
    /// Ordering the trajectories into sub-batches (0 when the batch layout was cached).
    pub plan_s: f64,
    /// Writing roads, parameters and trajectories to the GPU (0 when all were cached).
    pub upload_s: f64,
    /// Waiting for the GPU: the integration and the copy of its results.
    pub kernel_s: f64,
    /// Reading the mapped results.
    pub readback_s: f64,
    /// Turning the sums into metrics.
    pub metrics_s: f64,
    /// The compute passes by the GPU's timestamps, each sub-batch's from its first dispatch to
    /// its last (None: no `TIMESTAMP_QUERY`).
    pub gpu_kernel_s: Option<f64>,
}

/// Integrates a batch: every item over every road realisation of the prepared scenario. `Send`,
/// so that a batch can run off the thread that owns the evaluator (Python's, with the GIL
/// released).
pub trait Evaluator: Send {
    /// Which backend runs the batches: [`Backend::Cpu`] or [`Backend::Gpu`], never `Auto`.
    fn backend(&self) -> Backend;
    /// What runs the batch (CPU threads, or the adapter's name and type).
    fn device(&self) -> String;
    /// Every metric, indexed `item * realisations + road`.
    fn evaluate(&mut self, prepared: &Prepared, items: &[Item]) -> Result<Vec<Metrics>> {
        self.evaluate_set(prepared, items, MetricSet::All)
    }
    /// The metrics of `set` (see [`MetricSet`]), indexed `item * realisations + road`.
    fn evaluate_set(
        &mut self,
        prepared: &Prepared,
        items: &[Item],
        set: MetricSet,
    ) -> Result<Vec<Metrics>>;
    /// The half car's metrics, indexed `item * realisations + road`, for a scenario of the half
    /// car.
    fn evaluate_half_car(
        &mut self,
        prepared: &Prepared,
        items: &[Item<HalfCarDesign>],
        set: MetricSet,
    ) -> Result<Vec<HalfCarMetrics>>;
    /// The phases of the last batch, where the evaluator times them (the GPU path).
    fn phases(&self) -> Option<Phases> {
        None
    }
}

/// Mesa's Vulkan drivers complain on every instance without a private runtime folder; give
/// them one (mode 0700) when the session has none. Call it early: before any GPU instance
/// exists, and while no other thread reads the environment. The folder is removed when the
/// returned guard drops: hold it for the process's life.
#[must_use = "the runtime folder is removed when the guard drops"]
pub fn ensure_runtime_dir() -> Option<tempfile::TempDir> {
    let ok = std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if ok {
        return None;
    }
    let dir = tempfile::Builder::new()
        .prefix("suspgpu-runtime-")
        .tempdir()
        .ok()?;
    std::env::set_var("XDG_RUNTIME_DIR", dir.path());
    Some(dir)
}

/// The chunk loop: a batch over a scenario whose road tables are prepared chunk by chunk.
impl Chunked {
    /// Every item over every road on `evaluator`, every metric, indexed
    /// `item * realisations + road`, as one batch per chunk (refused up front when the metrics
    /// would not fit).
    pub fn evaluate(&self, evaluator: &mut dyn Evaluator, items: &[Item]) -> Result<Vec<Metrics>> {
        self.evaluate_set(evaluator, items, MetricSet::All)
    }

    /// [`Chunked::evaluate`] computing only the metrics of `set`.
    pub fn evaluate_set(
        &self,
        evaluator: &mut dyn Evaluator,
        items: &[Item],
        set: MetricSet,
    ) -> Result<Vec<Metrics>> {
        self.per_chunk(items.len(), |part| evaluator.evaluate_set(part, items, set))
    }

    /// [`Chunked::evaluate_set`] for the half car's items.
    pub fn evaluate_half_car(
        &self,
        evaluator: &mut dyn Evaluator,
        items: &[Item<HalfCarDesign>],
        set: MetricSet,
    ) -> Result<Vec<HalfCarMetrics>> {
        self.per_chunk(items.len(), |part| {
            evaluator.evaluate_half_car(part, items, set)
        })
    }

    /// The per-road results of `items` items, `batch` run on each chunk, indexed
    /// `item * realisations + road`.
    fn per_chunk<M: Copy + Default>(
        &self,
        items: usize,
        mut batch: impl FnMut(&Prepared) -> Result<Vec<M>>,
    ) -> Result<Vec<M>> {
        let roads = self.realisations();
        check_results_of::<M>(items, roads, 1, "the batch")?;
        if let Some(whole) = self.whole() {
            return batch(whole);
        }
        let mut out = vec![M::default(); items * roads];
        self.for_each_chunk(|first, part| {
            let count = part.realisations();
            for (item, m) in batch(part)?.chunks(count).enumerate() {
                out[item * roads + first..][..count].copy_from_slice(m);
            }
            Ok(())
        })?;
        Ok(out)
    }
}
