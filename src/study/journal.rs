//! What a study has done so far, enough to resume it: the runs it has completed and, of the run
//! in progress, every fitness its optimisers were told. The optimisers are deterministic given
//! their seeds and what they were told, so replaying it restores them bit for bit, random
//! generators included, without storing their internals.

use super::results::ModelRun;
use crate::optim::Fitness;
use serde::{Deserialize, Serialize};

/// A study's progress.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Journal {
    /// Runs complete, in study order (model by model, objective by objective).
    pub runs: Vec<ModelRun>,
    /// Of the next run: `told[generation][speed]`, what its optimisers were told (a cost, a
    /// cost with its violation, or null for a failed design).
    pub told: Vec<Vec<Vec<Fitness>>>,
}

impl Journal {
    /// Records a generation of the run in progress.
    pub fn told(&mut self, generation: &[Vec<Fitness>]) {
        self.told.push(generation.to_vec());
    }

    /// Records a finished run: the next starts afresh.
    pub fn finished(&mut self, run: &ModelRun) {
        self.runs.push(run.clone());
        self.told.clear();
    }
}
