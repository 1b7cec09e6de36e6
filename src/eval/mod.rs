//! Evaluators: the CPU reference and the GPU path, behind one trait over one batch layout.

pub mod cpu;
pub mod gpu;
pub mod select;

use crate::batch::{Item, Prepared};
use crate::error::Result;
use crate::model::Metrics;
pub use select::Backend;

/// Integrates a batch: every item over every road realisation of the prepared scenario.
pub trait Evaluator {
    /// Which backend runs the batches: [`Backend::Cpu`] or [`Backend::Gpu`], never `Auto`.
    fn backend(&self) -> Backend;
    /// What runs the batch (CPU threads, or the adapter's name and type).
    fn device(&self) -> String;
    /// Metrics indexed `item * realisations + road`.
    fn evaluate(&mut self, prepared: &Prepared, items: &[Item]) -> Result<Vec<Metrics>>;
}
