//! What a study has done so far, enough to resume it: the runs and fronts it has completed and,
//! of the one in progress, everything its optimisers were told. The optimisers are deterministic
//! given their seeds and what they were told, so replaying it restores them bit for bit, random
//! generators included, without storing their internals.

use super::results::ModelRun;
use super::results::ParetoRun;
use crate::optim::{Fitness, ParetoFitness};
use serde::{Deserialize, Serialize};

/// A study's progress.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Journal {
    /// Runs complete, in study order (model by model, objective by objective).
    pub runs: Vec<ModelRun>,
    /// Of the next run: `told[generation][speed]`, what its optimisers were told (a cost, a
    /// cost with its violation, or null for a failed design).
    pub told: Vec<Vec<Vec<Fitness>>>,
    /// Fronts complete (after every run), model by model.
    #[serde(default)]
    pub fronts: Vec<ParetoRun>,
    /// Of the next model's fronts: `fronts_told[generation][speed]`, NSGA-II's objectives and
    /// violations.
    #[serde(default)]
    pub fronts_told: Vec<Vec<Vec<ParetoFitness>>>,
}

impl Journal {
    /// Records a finished run: the next starts afresh.
    pub fn finished(&mut self, run: &ModelRun) {
        self.runs.push(run.clone());
        self.told.clear();
    }

    /// Records a model's finished fronts: the next starts afresh.
    pub fn fronts_finished(&mut self, fronts: &ParetoRun) {
        self.fronts.push(fronts.clone());
        self.fronts_told.clear();
    }
}
