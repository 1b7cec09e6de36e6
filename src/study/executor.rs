//! The executor: drives one ask/tell optimiser per speed in lockstep, packing every speed's
//! asks of a generation into ONE bulk evaluation, and tells observers how it goes. It owns the
//! loop; the optimisers own their state and their stopping rules.

use super::objective::BulkObjective;
use super::space::{design_of, DesignGene};
use crate::batch::Item;
use crate::error::Result;
use crate::model::objective::Summary;
use crate::model::Weights;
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

/// One optimiser per speed (index = `Item::speed`) over a design space.
pub struct Executor<'a> {
    pub optimisers: Vec<Box<dyn AskTell>>,
    pub space: &'a [DesignGene],
}

impl Executor<'_> {
    /// Runs every optimiser to its end; each generation is one call of `objective`.
    pub fn run(
        &mut self,
        objective: &mut dyn BulkObjective,
        weights: &Weights,
        observer: &mut dyn Observer,
    ) -> Result<()> {
        while self.optimisers.iter().any(|o| !o.is_done()) {
            let asks: Vec<Vec<Vec<f64>>> = self
                .optimisers
                .iter_mut()
                .map(|o| if o.is_done() { Vec::new() } else { o.ask() })
                .collect();
            let items = self.items(&asks);
            let summaries = if items.is_empty() {
                Vec::new()
            } else {
                objective.evaluate(&items, weights)?.summaries
            };
            let mut costs = summaries.iter().map(cost);
            for (o, a) in self.optimisers.iter_mut().zip(&asks) {
                if !o.is_done() {
                    o.tell(&costs.by_ref().take(a.len()).collect::<Vec<f64>>())?;
                }
            }
            let best: Vec<f64> = self.optimisers.iter().map(|o| o.best().1).collect();
            let step = self.optimisers.iter().map(|o| o.generation()).max();
            observer.generation(step.unwrap_or(0), &best);
        }
        Ok(())
    }

    /// Every speed's asks as one list of items, speed by speed.
    fn items(&self, asks: &[Vec<Vec<f64>>]) -> Vec<Item> {
        asks.iter()
            .enumerate()
            .flat_map(|(speed, a)| {
                a.iter().map(move |x| Item {
                    design: design_of(self.space, x),
                    speed,
                })
            })
            .collect()
    }

    /// The best design found at each speed.
    pub fn optima(&self) -> Vec<crate::model::Design> {
        self.optimisers
            .iter()
            .map(|o| design_of(self.space, &o.best().0))
            .collect()
    }
}
