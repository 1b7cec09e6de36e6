//! The executor: drives one ask/tell optimiser per speed in lockstep, packing every speed's
//! asks of a generation into ONE bulk evaluation, and tells observers how it goes. It owns the
//! loop; the optimisers own their state and their stopping rules.

use super::objective::BulkObjective;
use super::results::ModelRun;
use crate::batch::{Item, MetricSet};
use crate::error::{Error, Result};
use crate::model::constraints::Constraints;
use crate::model::space::{design_from, DesignGene};
use crate::model::{Design, Weights};
use crate::optim::{AskTell, Fitness};

/// What a stage of a study runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The optimisers of a run, resumable from the costs they were told.
    Search,
    /// A round of `--target-ci`'s optimisers: resumed from the start of the run.
    Round,
    /// The Brent polish of the optima.
    Polish,
    /// The k_s scan behind the bootstrap interval.
    Bootstrap,
    /// The optima re-run at half the step.
    HalfStepCheck,
}

/// Watches a study: what stage it is in, how each generation went, which runs are complete.
/// An observer's error (an interrupt) stops the study after the batch in flight.
pub trait Observer {
    /// A stage starts: `label` says what runs; `limit` is the most steps it can take (it may
    /// stop sooner, e.g. a GA on stall), None when unknown.
    fn stage(&mut self, stage: Stage, label: &str, limit: Option<usize>);
    /// A generation was told: the step reached, the best J (N) held at each speed, and what
    /// each speed's optimiser was told (empty where it was done).
    fn generation(&mut self, step: usize, best: &[f64], told: &[Vec<Fitness>]) -> Result<()>;
    /// The stage is done.
    fn done(&mut self);
    /// A model × objective run is complete.
    fn finished(&mut self, run: &ModelRun) -> Result<()>;
}

/// Watches nothing.
pub struct Unobserved;

impl Observer for Unobserved {
    fn stage(&mut self, _: Stage, _: &str, _: Option<usize>) {}
    fn generation(&mut self, _: usize, _: &[f64], _: &[Vec<Fitness>]) -> Result<()> {
        Ok(())
    }
    fn done(&mut self) {}
    fn finished(&mut self, _: &ModelRun) -> Result<()> {
        Ok(())
    }
}

/// Two observers, told in turn.
pub struct Both<'a>(pub &'a mut dyn Observer, pub &'a mut dyn Observer);

impl Observer for Both<'_> {
    fn stage(&mut self, stage: Stage, label: &str, limit: Option<usize>) {
        self.0.stage(stage, label, limit);
        self.1.stage(stage, label, limit);
    }
    fn generation(&mut self, step: usize, best: &[f64], told: &[Vec<Fitness>]) -> Result<()> {
        self.0.generation(step, best, told)?;
        self.1.generation(step, best, told)
    }
    fn done(&mut self) {
        self.0.done();
        self.1.done();
    }
    fn finished(&mut self, run: &ModelRun) -> Result<()> {
        self.0.finished(run)?;
        self.1.finished(run)
    }
}

/// What one speed's optimiser searches: the genes it varies, on a base design.
pub struct Search {
    pub optimiser: Box<dyn AskTell>,
    /// The design whose `space` genes the genome replaces.
    pub base: Design,
    pub space: Vec<DesignGene>,
}

impl Search {
    /// The design of genome `x`.
    pub fn design(&self, x: &[f64]) -> Design {
        design_from(self.base, &self.space, x)
    }

    /// The best design found so far and its fitness.
    pub fn best(&self) -> (Design, Fitness) {
        let (x, fitness) = self.optimiser.best();
        (self.design(&x), fitness)
    }
}

/// One search per speed (index = `Item::speed`), all under the same constraints.
pub struct Executor {
    pub searches: Vec<Search>,
    pub constraints: Constraints,
}

impl Executor {
    /// Runs every optimiser to its end; each generation is one call of `objective`.
    pub fn run(
        &mut self,
        objective: &mut dyn BulkObjective,
        weights: &Weights,
        observer: &mut dyn Observer,
    ) -> Result<()> {
        while self.searches.iter().any(|s| !s.optimiser.is_done()) {
            let asks: Vec<Vec<Vec<f64>>> = self
                .searches
                .iter_mut()
                .map(|s| match s.optimiser.is_done() {
                    true => Vec::new(),
                    false => s.optimiser.ask(),
                })
                .collect();
            let items = self.items(&asks);
            let summaries = if items.is_empty() {
                Vec::new()
            } else {
                let set = MetricSet::read_by(weights);
                objective.evaluate(&items, weights, set)?.summaries
            };
            let method = objective.method();
            let mut fitness = summaries
                .iter()
                .map(|s| self.constraints.fitness(s, method));
            let told: Vec<Vec<Fitness>> = asks
                .iter()
                .map(|a| fitness.by_ref().take(a.len()).collect())
                .collect();
            for (s, c) in self.searches.iter_mut().zip(&told) {
                if !s.optimiser.is_done() {
                    s.optimiser.tell(c)?;
                }
            }
            let best: Vec<f64> = self
                .searches
                .iter()
                .map(|s| s.optimiser.best().1.cost)
                .collect();
            let step = self.searches.iter().map(|s| s.optimiser.generation()).max();
            observer.generation(step.unwrap_or(0), &best, &told)?;
        }
        Ok(())
    }

    /// Tells the optimisers the fitness of earlier generations (`told[generation][speed]`, as
    /// observed) without evaluating anything: the optimisers are deterministic given their
    /// seeds and what they are told, so this restores their state bit for bit. A recorded
    /// generation that does not answer what is asked (another configuration) is an error.
    pub fn replay(&mut self, told: &[Vec<Vec<Fitness>>]) -> Result<()> {
        let mismatch = |what: String| {
            Error::invalid(
                "checkpoint",
                what,
                "does not match this study's optimisers: resume with the configuration it was saved with",
            )
        };
        for (g, generation) in told.iter().enumerate() {
            if generation.len() != self.searches.len() {
                return Err(mismatch(format!(
                    "generation {g} with {} speeds",
                    generation.len()
                )));
            }
            for (s, costs) in self.searches.iter_mut().zip(generation) {
                if s.optimiser.is_done() {
                    if costs.is_empty() {
                        continue;
                    }
                    return Err(mismatch(format!(
                        "generation {g}: costs for a finished search"
                    )));
                }
                if s.optimiser.ask().len() != costs.len() {
                    return Err(mismatch(format!("generation {g}: {} costs", costs.len())));
                }
                s.optimiser.tell(costs)?;
            }
        }
        Ok(())
    }

    /// Every speed's asks as one list of items, speed by speed.
    fn items(&self, asks: &[Vec<Vec<f64>>]) -> Vec<Item> {
        asks.iter()
            .zip(&self.searches)
            .enumerate()
            .flat_map(|(speed, (a, s))| {
                a.iter().map(move |x| Item {
                    design: s.design(x),
                    speed,
                })
            })
            .collect()
    }
}
