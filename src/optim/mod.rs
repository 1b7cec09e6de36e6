//! Optimisers as ask/tell state machines.
//!
//! The study runs one optimiser per vehicle speed in lockstep and packs every speed's genomes into
//! one batch evaluation per generation, so an optimiser never calls a cost function: it says what
//! it needs ([`AskTell::ask`]), is told what each genome scored ([`AskTell::tell`]: its cost, or
//! NSGA-II's objectives, and how far it violates the constraints), and the driver owns the loop
//! (the study's executor; [`minimize`] is the plain one).

pub mod brent;
mod fitness;
pub mod ga;
pub mod nsga2;

pub use brent::{brent_min, Brent, BrentConfig};
pub use fitness::Fitness;
pub use ga::{Ga, GaConfig};
pub use nsga2::{Nsga2, Nsga2Config, ParetoFitness};

use crate::error::{num, Error, Result};
use serde::{Deserialize, Serialize};

/// One design variable and its bounds, in physical units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gene {
    pub name: String,
    pub low: f64,
    pub high: f64,
}

impl Gene {
    pub fn new(name: &str, low: f64, high: f64) -> Result<Self> {
        let gene = Gene {
            name: name.to_string(),
            low,
            high,
        };
        gene.validate()?;
        Ok(gene)
    }

    /// Bounds must be finite with `low < high`, and the width finite so that sampling cannot
    /// overflow.
    pub fn validate(&self) -> Result<()> {
        let width = self.high - self.low;
        if self.low.is_finite() && self.high.is_finite() && width > 0.0 && width.is_finite() {
            Ok(())
        } else {
            Err(Error::invalid(
                &format!("bounds of gene {}", self.name),
                format!("[{}, {}]", num(self.low), num(self.high)),
                "must be finite with low < high",
            ))
        }
    }

    pub fn width(&self) -> f64 {
        self.high - self.low
    }

    pub fn clamp(&self, x: f64) -> f64 {
        x.clamp(self.low, self.high)
    }
}

/// Checks a genome's genes: at least one, each valid.
pub fn validate_genes(genes: &[Gene]) -> Result<()> {
    if genes.is_empty() {
        return Err(Error::invalid("genes", 0, "need at least one gene"));
    }
    genes.iter().try_for_each(Gene::validate)
}

/// Which optimiser a study runs (`--optimizer ga|brent`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum OptimizerKind {
    /// The real-coded genetic algorithm, any number of genes.
    Ga,
    /// Brent's bounded minimiser, one gene, unimodal cost.
    Brent,
}

/// One row of the history table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationRecord {
    /// 0 for the initial population (GA) or the first point (Brent).
    pub generation: usize,
    /// Lowest cost held after this generation (GA: of the population; Brent: of the bracket).
    #[serde(deserialize_with = "crate::serde_float::inf_if_null")]
    pub best: f64,
    /// Mean of the finite costs of this generation; +inf when none is finite.
    #[serde(deserialize_with = "crate::serde_float::inf_if_null")]
    pub mean: f64,
    /// Costs asked so far, this generation included.
    pub evaluations: usize,
}

/// An optimiser driven from outside: ask for genomes, evaluate them in one batch, tell what
/// each scored.
pub trait AskTell {
    /// What a genome's evaluation is told as: a [`Fitness`] (one cost) or a [`ParetoFitness`].
    type Told;
    /// Genomes (physical units, within bounds) that need a score now, each asked once. Asking
    /// again before telling returns the same genomes. Empty when done, or when every genome of
    /// the generation already has a known score (then `tell(&[])` moves on).
    fn ask(&mut self) -> Vec<Vec<f64>>;
    /// The scores of the last ask, in its order.
    fn tell(&mut self, told: &[Self::Told]) -> Result<()>;
    fn is_done(&self) -> bool;
    /// Generations told so far.
    fn generation(&self) -> usize;
    /// Scores told so far.
    fn evaluations(&self) -> usize;
    /// The lowest (first) cost held, for progress: a single-objective search's best cost, the
    /// lowest first objective on NSGA-II's feasible front (+inf while there is none).
    fn lowest(&self) -> f64;
}

/// A single-objective optimiser: it holds one best genome, and a history of its generations.
pub trait Minimizer: AskTell<Told = Fitness> {
    /// Best genome and its fitness so far, by [`Fitness`]'s order ([`Fitness::FAILED`] before
    /// anything is told).
    fn best(&self) -> (Vec<f64>, Fitness);
    fn history(&self) -> &[GenerationRecord];
}

/// Runs `opt` to the end, evaluating each ask with one call of `f` (plain costs, or
/// [`Fitness`] under constraints); returns the best genome and its fitness. Fails only if `f`
/// returns the wrong number of values.
pub fn minimize<O: Minimizer + ?Sized, F: Into<Fitness>>(
    opt: &mut O,
    mut f: impl FnMut(&[Vec<f64>]) -> Vec<F>,
) -> Result<(Vec<f64>, Fitness)> {
    while !opt.is_done() {
        let genomes = opt.ask();
        let told: Vec<Fitness> = f(&genomes).into_iter().map(Into::into).collect();
        opt.tell(&told)?;
    }
    Ok(opt.best())
}

/// Checks that `told` costs answer an open ask of `asked` genomes (`None`: no ask is open).
fn check_told(asked: Option<usize>, told: usize) -> Result<()> {
    match asked {
        None => Err(Error::invalid(
            "costs told",
            told,
            "no genomes were asked: call ask before tell",
        )),
        Some(n) if n != told => Err(Error::invalid(
            "costs told",
            told,
            &format!("must be one per genome asked ({n})"),
        )),
        Some(_) => Ok(()),
    }
}

/// Mean of the finite costs; +inf when there is none.
fn mean_finite(costs: impl Iterator<Item = f64>) -> f64 {
    let (sum, count) = costs
        .filter(|c| c.is_finite())
        .fold((0.0, 0usize), |(s, n), c| (s + c, n + 1));
    if count == 0 {
        f64::INFINITY
    } else {
        sum / count as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_ignores_failed_costs() {
        let costs = [1.0, f64::INFINITY, 3.0, Fitness::from(f64::NAN).cost];
        assert_eq!(mean_finite(costs.into_iter()), 2.0);
        assert_eq!(mean_finite([f64::INFINITY].into_iter()), f64::INFINITY);
    }

    #[test]
    fn tell_must_answer_an_open_ask() {
        assert!(check_told(None, 0).is_err());
        let err = check_told(Some(3), 2).unwrap_err().to_string();
        assert!(err.contains('2') && err.contains('3'), "{err}");
        assert!(check_told(Some(2), 2).is_ok());
    }
}
