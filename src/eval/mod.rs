//! Evaluators: the CPU reference and the GPU path, behind one trait over one batch layout.

pub mod cpu;
pub mod gpu;
pub mod select;

use crate::batch::{Item, Prepared};
use crate::error::Result;
use crate::model::Metrics;

/// Integrates a batch: every item over every road realisation of the prepared scenario. `Send`,
/// so that a batch can run off the thread that owns the evaluator (Python's, with the GIL
/// released).
pub trait Evaluator: Send {
    /// Backend name ("cpu" or "gpu").
    fn backend(&self) -> &'static str;
    /// What runs the batch (CPU threads, or the adapter's name and type).
    fn device(&self) -> String;
    /// Metrics indexed `item * realisations + road`.
    fn evaluate(&mut self, prepared: &Prepared, items: &[Item]) -> Result<Vec<Metrics>>;
}
