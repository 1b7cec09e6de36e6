//! What a study has done so far, enough to resume it: the runs it has completed and, of the run
//! in progress, every cost its optimisers were told. The optimisers are deterministic given
//! their seeds and the costs told, so replaying the costs restores them bit for bit, random
//! generators included, without storing their internals.

use super::run::ModelRun;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A study's progress.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Journal {
    /// Runs complete, in study order (model by model, objective by objective).
    pub runs: Vec<ModelRun>,
    /// Of the next run: `told[generation][speed]`, the costs its optimisers were told (+inf for
    /// a failed design; JSON writes it as null).
    #[serde(serialize_with = "costs_out", deserialize_with = "costs_in")]
    pub told: Vec<Vec<Vec<f64>>>,
}

impl Journal {
    /// Records a generation of the run in progress.
    pub fn told(&mut self, generation: &[Vec<f64>]) {
        self.told.push(generation.to_vec());
    }

    /// Records a finished run: the next starts afresh.
    pub fn finished(&mut self, run: &ModelRun) {
        self.runs.push(run.clone());
        self.told.clear();
    }
}

type Costs = Vec<Vec<Vec<Option<f64>>>>;

fn costs_out<S: Serializer>(told: &[Vec<Vec<f64>>], s: S) -> Result<S::Ok, S::Error> {
    let finite = |c: &f64| c.is_finite().then_some(*c);
    let v: Costs = told
        .iter()
        .map(|g| {
            g.iter()
                .map(|speed| speed.iter().map(finite).collect())
                .collect()
        })
        .collect();
    v.serialize(s)
}

fn costs_in<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Vec<Vec<f64>>>, D::Error> {
    let v = Costs::deserialize(d)?;
    Ok(v.into_iter()
        .map(|g| {
            g.into_iter()
                .map(|speed| {
                    speed
                        .into_iter()
                        .map(|c| c.unwrap_or(f64::INFINITY))
                        .collect()
                })
                .collect()
        })
        .collect())
}
