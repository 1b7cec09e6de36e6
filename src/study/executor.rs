//! The executor: drives one ask/tell optimiser per speed in lockstep, packing every speed's
//! asks of a generation into ONE bulk evaluation, and tells observers how it goes. It owns the
//! loop for every optimiser of a study (the GA, Brent's polish, NSGA-II's fronts); the
//! optimisers own their state and their stopping rules.

use super::objective::{BulkObjective, StudyItem};
use super::results::ModelRun;
use super::results::ParetoRun;
use crate::batch::{Item, MetricSet};
use crate::error::{Error, Result};
use crate::model::constraints::Constraints;
use crate::model::objective::{Method, ParetoObjective, Summary};
use crate::model::space::{design_from, DesignGene, VehicleDesign};
use crate::model::Weights;
use crate::optim::{AskTell, Fitness, Minimizer, ParetoFitness};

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
    /// NSGA-II's fronts, resumable from the objectives they were told.
    Fronts,
}

/// What a generation's optimisers were told, speed by speed (empty where one was done).
#[derive(Clone, Copy, Debug)]
pub enum Told<'a> {
    /// Costs (the GA, Brent).
    Costs(&'a [Vec<Fitness>]),
    /// Objectives (NSGA-II).
    Objectives(&'a [Vec<ParetoFitness>]),
}

/// A score the journal keeps: it names its kind for the observers.
pub trait Journaled: Sized {
    fn told(generation: &[Vec<Self>]) -> Told<'_>;
}

impl Journaled for Fitness {
    fn told(generation: &[Vec<Self>]) -> Told<'_> {
        Told::Costs(generation)
    }
}

impl Journaled for ParetoFitness {
    fn told(generation: &[Vec<Self>]) -> Told<'_> {
        Told::Objectives(generation)
    }
}

/// Watches a study: what stage it is in, how each generation went, which runs are complete.
/// An observer's error (an interrupt) stops the study after the batch in flight.
pub trait Observer {
    /// A stage starts: `label` says what runs; `limit` is the most steps it can take (it may
    /// stop sooner, e.g. a GA on stall), None when unknown.
    fn stage(&mut self, _stage: Stage, _label: &str, _limit: Option<usize>) {}
    /// A generation was told: the step reached, the lowest cost held at each speed (see
    /// [`AskTell::lowest`]), and what each speed's optimiser was told.
    fn generation(&mut self, _step: usize, _lowest: &[f64], _told: Told<'_>) -> Result<()> {
        Ok(())
    }
    /// The stage is done.
    fn done(&mut self) {}
    /// A model × objective run is complete.
    fn finished(&mut self, _run: &ModelRun) -> Result<()> {
        Ok(())
    }
    /// A model's fronts are complete.
    fn fronts_finished(&mut self, _fronts: &ParetoRun) -> Result<()> {
        Ok(())
    }
}

/// Watches nothing.
pub struct Unobserved;

impl Observer for Unobserved {}

/// Two observers, told in turn.
pub struct Both<'a>(pub &'a mut dyn Observer, pub &'a mut dyn Observer);

impl Observer for Both<'_> {
    fn stage(&mut self, stage: Stage, label: &str, limit: Option<usize>) {
        self.0.stage(stage, label, limit);
        self.1.stage(stage, label, limit);
    }
    fn generation(&mut self, step: usize, lowest: &[f64], told: Told<'_>) -> Result<()> {
        self.0.generation(step, lowest, told)?;
        self.1.generation(step, lowest, told)
    }
    fn done(&mut self) {
        self.0.done();
        self.1.done();
    }
    fn finished(&mut self, run: &ModelRun) -> Result<()> {
        self.0.finished(run)?;
        self.1.finished(run)
    }
    fn fronts_finished(&mut self, fronts: &ParetoRun) -> Result<()> {
        self.0.fronts_finished(fronts)?;
        self.1.fronts_finished(fronts)
    }
}

/// How a design's summary becomes what the optimisers are told.
pub trait Scoring {
    type Told: Journaled;
    /// The weights the batch is evaluated under.
    fn weights(&self) -> &Weights;
    /// The metrics the scores read.
    fn metric_set(&self) -> MetricSet;
    fn score(&self, summary: &Summary, method: Method) -> Self::Told;
}

/// The weighted J under the constraints: what the GA and Brent minimise.
pub struct WeightedJ {
    pub weights: Weights,
    pub constraints: Constraints,
}

impl Scoring for WeightedJ {
    type Told = Fitness;
    fn weights(&self) -> &Weights {
        &self.weights
    }
    fn metric_set(&self) -> MetricSet {
        MetricSet::read_by(&self.weights)
    }
    fn score(&self, summary: &Summary, method: Method) -> Fitness {
        self.constraints.fitness(summary, method)
    }
}

/// Two objectives under the constraints: what NSGA-II trades off.
pub struct TwoObjectives {
    pub objectives: [ParetoObjective; 2],
    pub constraints: Constraints,
    /// The weights a weighted objective (J) reads.
    pub weights: Weights,
}

impl Scoring for TwoObjectives {
    type Told = ParetoFitness;
    fn weights(&self) -> &Weights {
        &self.weights
    }
    fn metric_set(&self) -> MetricSet {
        self.objectives
            .iter()
            .fold(MetricSet::read_by(&self.weights), |set, o| {
                set.with(match o.weighted() {
                    true => MetricSet::All,
                    false => MetricSet::Unweighted,
                })
            })
    }
    /// The objectives and the violation; a failure is +inf in both.
    fn score(&self, s: &Summary, method: Method) -> ParetoFitness {
        if s.failed > 0 {
            return ParetoFitness::new(vec![f64::INFINITY; 2], f64::INFINITY);
        }
        ParetoFitness::new(
            self.objectives.iter().map(|o| o.value(s)).collect(),
            self.constraints.violation(s, method),
        )
    }
}

/// What one speed's optimiser searches: the genes it varies, on a base design.
pub struct Search<O: ?Sized> {
    pub optimiser: Box<O>,
    /// The design whose `space` genes the genome replaces.
    pub base: VehicleDesign,
    pub space: Vec<DesignGene>,
}

impl<O: ?Sized> Search<O> {
    /// The design of genome `x`.
    pub fn design(&self, x: &[f64]) -> VehicleDesign {
        design_from(self.base, &self.space, x)
    }
}

impl Search<dyn Minimizer> {
    /// The best design found so far and its fitness.
    pub fn best(&self) -> (VehicleDesign, Fitness) {
        let (x, fitness) = self.optimiser.best();
        (self.design(&x), fitness)
    }
}

/// One search per speed (index = `Item::speed`).
pub struct Executor<O: ?Sized> {
    pub searches: Vec<Search<O>>,
}

impl<O: AskTell + ?Sized> Executor<O>
where
    O::Told: Journaled,
{
    /// Runs every optimiser to its end; each generation is one call of `objective`, scored by
    /// `scoring`.
    pub fn run(
        &mut self,
        objective: &mut dyn BulkObjective,
        scoring: &dyn Scoring<Told = O::Told>,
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
                let (weights, set) = (scoring.weights(), scoring.metric_set());
                objective.evaluate(&items, weights, set)?.summaries
            };
            let method = objective.method();
            let mut scores = summaries.iter().map(|s| scoring.score(s, method));
            let told: Vec<Vec<O::Told>> = asks
                .iter()
                .map(|a| scores.by_ref().take(a.len()).collect())
                .collect();
            for (s, c) in self.searches.iter_mut().zip(&told) {
                if !s.optimiser.is_done() {
                    s.optimiser.tell(c)?;
                }
            }
            let lowest: Vec<f64> = self.searches.iter().map(|s| s.optimiser.lowest()).collect();
            let step = self.searches.iter().map(|s| s.optimiser.generation()).max();
            observer.generation(step.unwrap_or(0), &lowest, O::Told::told(&told))?;
        }
        Ok(())
    }

    /// Tells the optimisers the scores of earlier generations (`told[generation][speed]`, as
    /// observed) without evaluating anything: the optimisers are deterministic given their
    /// seeds and what they are told, so this restores their state bit for bit. A recorded
    /// generation that does not answer what is asked (another configuration) is an error.
    pub fn replay(&mut self, told: &[Vec<Vec<O::Told>>]) -> Result<()> {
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
    fn items(&self, asks: &[Vec<Vec<f64>>]) -> Vec<StudyItem> {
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
