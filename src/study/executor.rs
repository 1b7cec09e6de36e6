//! The executor: drives one ask/tell optimiser per speed in lockstep, packing every speed's
//! asks of a generation into ONE bulk evaluation, and tells observers how it goes. It owns the
//! loop; the optimisers own their state and their stopping rules.

use super::objective::BulkObjective;
use super::space::{design_from, DesignGene};
use crate::batch::Item;
use crate::error::Result;
use crate::model::objective::Summary;
use crate::model::{Design, Weights};
use crate::optim::AskTell;

/// Watches a study: what stage it is in and how each generation went.
pub trait Observer {
    /// A stage starts: `label` says what runs; `limit` is the most steps it can take (it may
    /// stop sooner, e.g. a GA on stall), None when unknown.
    fn stage(&mut self, label: &str, limit: Option<usize>);
    /// A generation was told: the step reached and the best J (N) held at each speed.
    fn generation(&mut self, step: usize, best: &[f64]);
    /// The stage is done.
    fn done(&mut self);
}

/// Watches nothing.
pub struct Unobserved;

impl Observer for Unobserved {
    fn stage(&mut self, _: &str, _: Option<usize>) {}
    fn generation(&mut self, _: usize, _: &[f64]) {}
    fn done(&mut self) {}
}

/// The optimiser's cost of a summary: J, or +inf if any realisation failed (J over a subset of
/// the roads would not compare with the others').
pub fn cost(s: &Summary) -> f64 {
    if s.failed > 0 {
        f64::INFINITY
    } else {
        s.j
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

    /// The best design found so far and its cost.
    pub fn best(&self) -> (Design, f64) {
        let (x, cost) = self.optimiser.best();
        (self.design(&x), cost)
    }
}

/// One search per speed (index = `Item::speed`).
pub struct Executor {
    pub searches: Vec<Search>,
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
                objective.evaluate(&items, weights)?.summaries
            };
            let mut costs = summaries.iter().map(cost);
            for (s, a) in self.searches.iter_mut().zip(&asks) {
                if !s.optimiser.is_done() {
                    s.optimiser
                        .tell(&costs.by_ref().take(a.len()).collect::<Vec<f64>>())?;
                }
            }
            let best: Vec<f64> = self.searches.iter().map(|s| s.optimiser.best().1).collect();
            let step = self.searches.iter().map(|s| s.optimiser.generation()).max();
            observer.generation(step.unwrap_or(0), &best);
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
