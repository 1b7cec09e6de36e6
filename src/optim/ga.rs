//! Real-coded genetic algorithm on a ring of islands, in the manner of MATLAB's `ga`: elites,
//! tournament selection, crossover, Gaussian mutation that shrinks over the generations, migration,
//! and a stall stop.
//!
//! Crossover is BLX-α (Eshelman & Schaffer 1993) rather than MATLAB's scattered crossover, which
//! with one gene only copies a parent. Each gene of the child is uniform on the parents' interval
//! widened by α times its length on each side: it works gene by gene (so with one gene), its spread
//! follows the population's as it converges, and α = 0.5 lets crossover reach beyond the parents
//! instead of only contracting. Offspring are clamped into the bounds, so that a minimum on a bound
//! is reached exactly rather than approached.
//!
//! Costs are cached by cell of a grid of `resolution` × each gene's width, so elites, migrants,
//! repeated children and children closer to a known genome than the resolution are never asked
//! again: such a child is replaced by the known genome of its cell (resolution 0: bit for bit).
//! The cost must be a deterministic function of the genome, as it is with common random numbers.
//!
//! Under constraints the individuals rank by [`Fitness`] (Deb's feasibility rules) wherever they
//! would rank by cost: elites, tournaments, migrants, the best and the stall rule.

use super::{
    check_told, mean_finite, validate_genes, AskTell, Fitness, Gene, GenerationRecord, Minimizer,
};
use crate::error::{non_negative, Error, Result};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;
use std::collections::BTreeMap;
use std::f64::consts::TAU;

/// Most individuals a population may hold (the study's batches hold population × speeds ×
/// realisations trajectories).
pub const MAX_POPULATION: usize = 100_000;

/// GA settings; the defaults are MATLAB's where MATLAB has one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GaConfig {
    /// Individuals per generation, all islands together.
    pub population: usize,
    /// Generations bred after the initial population (generation 0).
    pub generations: usize,
    /// Share of the non-elite offspring made by crossover; the rest are mutants.
    pub crossover_fraction: f64,
    /// Individuals carried over unchanged; `None`: ceil(5 % of the population). Each island keeps
    /// its share, rounded up, so that none loses its best.
    pub elite_count: Option<usize>,
    /// Individuals drawn, with replacement, per tournament.
    pub tournament_size: usize,
    /// BLX-α: how far, as a fraction of the parents' distance, a child may fall outside them.
    pub blend_alpha: f64,
    /// Mutation standard deviation in generation 1, as a fraction of each gene's width.
    pub mutation_scale: f64,
    /// How much of the mutation scale is gone, linearly, by the last generation (1: all).
    pub mutation_shrink: f64,
    /// Subpopulations, in a ring; the population is shared out in order.
    pub islands: usize,
    /// Share of the smallest island whose best individuals migrate.
    pub migration_fraction: f64,
    /// Generations between migrations.
    pub migration_interval: usize,
    /// Stop after this many generations without a relative improvement above `tolerance`.
    pub stall_generations: usize,
    /// Relative improvement of the best cost that counts as progress.
    pub tolerance: f64,
    /// Genomes closer than this fraction of each gene's width share one cost (0: only equal
    /// genomes do): the resolution below which the GA does not tell designs apart.
    pub resolution: f64,
}

impl Default for GaConfig {
    fn default() -> Self {
        GaConfig {
            population: 50,
            generations: 100,
            crossover_fraction: 0.8,
            elite_count: None,
            tournament_size: 2,
            blend_alpha: 0.5,
            mutation_scale: 1.0,
            mutation_shrink: 1.0,
            islands: 2,
            migration_fraction: 0.2,
            migration_interval: 20,
            stall_generations: 50,
            tolerance: 1e-6,
            resolution: 0.0,
        }
    }
}

impl GaConfig {
    pub fn validate(&self) -> Result<()> {
        at_least("GA population", self.population, 2)?;
        if self.population > MAX_POPULATION {
            return Err(Error::invalid(
                "GA population",
                self.population,
                &format!("must be at most {MAX_POPULATION} per speed"),
            ));
        }
        at_least("GA generations", self.generations, 1)?;
        fraction("GA crossover_fraction", self.crossover_fraction)?;
        if let Some(elites) = self.elite_count {
            if elites >= self.population {
                return Err(Error::invalid(
                    "GA elite_count",
                    elites,
                    &format!("must be < population ({})", self.population),
                ));
            }
        }
        at_least("GA tournament_size", self.tournament_size, 1)?;
        non_negative("GA blend_alpha", self.blend_alpha, "")?;
        non_negative(
            "GA mutation_scale",
            self.mutation_scale,
            "(of the gene width)",
        )?;
        fraction("GA mutation_shrink", self.mutation_shrink)?;
        at_least("GA islands", self.islands, 1)?;
        if self.population / self.islands < 2 {
            return Err(Error::invalid(
                "GA islands",
                self.islands,
                &format!(
                    "each island needs >= 2 of the population ({})",
                    self.population
                ),
            ));
        }
        fraction("GA migration_fraction", self.migration_fraction)?;
        at_least("GA migration_interval", self.migration_interval, 1)?;
        at_least("GA stall_generations", self.stall_generations, 1)?;
        non_negative("GA tolerance", self.tolerance, "(relative)")?;
        if !(0.0..=0.01).contains(&self.resolution) {
            return Err(Error::invalid(
                "GA resolution",
                self.resolution,
                "must be in [0, 0.01] (a fraction of each gene's width)",
            ));
        }
        Ok(())
    }

    /// Elites, all islands together, before rounding up the islands' shares.
    pub fn elites(&self) -> usize {
        self.elite_count
            .unwrap_or((0.05 * self.population as f64).ceil() as usize)
    }

    /// Elites of an island of `size`: its share of [`GaConfig::elites`], rounded up (at least one
    /// if there are any elites; at most `size`, since elites < population).
    fn island_elites(&self, size: usize) -> usize {
        (self.elites() * size).div_ceil(self.population)
    }

    /// Mutation standard deviation (fraction of the gene width) for breeding `generation`
    /// (1..=generations): MATLAB's `mutationgaussian` schedule, shrinking linearly.
    fn mutation_sigma(&self, generation: usize) -> f64 {
        let progress = generation as f64 / self.generations as f64;
        self.mutation_scale * (1.0 - self.mutation_shrink * progress)
    }

    /// Individuals that migrate from each island: at least one unless the fraction is 0.
    fn migrants(&self) -> usize {
        let smallest = self.population / self.islands;
        if self.migration_fraction == 0.0 {
            0
        } else {
            ((self.migration_fraction * smallest as f64).round() as usize).clamp(1, smallest)
        }
    }
}

pub(super) fn at_least(name: &str, value: usize, min: usize) -> Result<()> {
    if value >= min {
        Ok(())
    } else {
        Err(Error::invalid(name, value, &format!("must be >= {min}")))
    }
}

pub(super) fn fraction(name: &str, value: f64) -> Result<()> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(Error::invalid(name, value, "must be in [0, 1]"))
    }
}

/// An evaluated individual.
#[derive(Clone, Debug, PartialEq)]
struct Scored {
    genome: Vec<f64>,
    fitness: Fitness,
}

fn by_fitness(a: &Scored, b: &Scored) -> Ordering {
    a.fitness.cmp(&b.fitness)
}

/// The GA as an ask/tell state machine: each tell scores the generation asked and breeds the next.
#[derive(Clone, Debug)]
pub struct Ga {
    config: GaConfig,
    genes: Vec<Gene>,
    rng: ChaCha8Rng,
    /// The generation awaiting its costs, island by island.
    population: Vec<Vec<Vec<f64>>>,
    /// Every fitness told, with the genome it was told for, by cell (a BTreeMap: no
    /// iteration-order randomness).
    known: BTreeMap<Vec<u64>, (Vec<f64>, Fitness)>,
    /// The genomes of the open ask.
    asked: Option<Vec<Vec<f64>>>,
    best: (Vec<f64>, Fitness),
    /// Best fitness at the last generation that counted as progress.
    stall_reference: Fitness,
    stall: usize,
    history: Vec<GenerationRecord>,
    evaluations: usize,
    done: bool,
}

impl Ga {
    /// A GA whose initial population is drawn uniformly in the bounds from `rng`.
    pub fn new(genes: &[Gene], config: &GaConfig, mut rng: ChaCha8Rng) -> Result<Self> {
        validate_genes(genes)?;
        config.validate()?;
        let flat = uniform_genomes(genes, config.population, &mut rng);
        let population = into_islands(flat, config.islands);
        Ok(Ga {
            best: (population[0][0].clone(), Fitness::FAILED),
            config: config.clone(),
            genes: genes.to_vec(),
            rng,
            population,
            known: BTreeMap::new(),
            asked: None,
            stall_reference: Fitness::FAILED,
            stall: 0,
            history: Vec::new(),
            evaluations: 0,
            done: false,
        })
    }

    /// [`Ga::new`] with a ChaCha8 generator seeded from `seed`.
    pub fn seeded(genes: &[Gene], config: &GaConfig, seed: u64) -> Result<Self> {
        Self::new(genes, config, ChaCha8Rng::seed_from_u64(seed))
    }

    /// Replaces the first `rows.len()` individuals of the initial population (island 0 first);
    /// only before the first ask.
    pub fn with_initial_population(mut self, rows: Vec<Vec<f64>>) -> Result<Self> {
        if self.asked.is_some() || !self.history.is_empty() {
            return Err(Error::invalid(
                "initial population",
                "after the first ask",
                "must be set before the first ask",
            ));
        }
        if rows.len() > self.config.population {
            return Err(Error::invalid(
                "initial population rows",
                rows.len(),
                &format!("must be <= population ({})", self.config.population),
            ));
        }
        for (i, row) in rows.iter().enumerate() {
            self.check_row(i, row)?;
        }
        let mut flat: Vec<Vec<f64>> = self.population.concat();
        flat.splice(..rows.len(), rows);
        self.best.0 = flat[0].clone();
        self.population = into_islands(flat, self.config.islands);
        Ok(self)
    }

    fn check_row(&self, i: usize, row: &[f64]) -> Result<()> {
        if row.len() != self.genes.len() {
            return Err(Error::invalid(
                &format!("initial population row {i} length"),
                row.len(),
                &format!("must be the number of genes ({})", self.genes.len()),
            ));
        }
        match self
            .genes
            .iter()
            .zip(row)
            .find(|(g, &x)| !(g.low..=g.high).contains(&x))
        {
            Some((g, x)) => Err(Error::invalid(
                &format!("initial population row {i}, gene {}", g.name),
                x,
                &format!("must be in [{}, {}]", g.low, g.high),
            )),
            None => Ok(()),
        }
    }

    /// The cache cell of a genome.
    fn key(&self, genome: &[f64]) -> Vec<u64> {
        cell(genome, &self.genes, self.config.resolution)
    }

    /// The asked generation, scored from the cache, each island sorted best first.
    fn score(&mut self) -> Vec<Vec<Scored>> {
        std::mem::take(&mut self.population)
            .into_iter()
            .map(|island| {
                let mut scored: Vec<Scored> = island
                    .into_iter()
                    .map(|genome| Scored {
                        fitness: self.known[&self.key(&genome)].1,
                        genome,
                    })
                    .collect();
                scored.sort_by(by_fitness);
                scored
            })
            .collect()
    }

    /// Adds the history row, updates the best and the stall count, and decides whether to stop.
    fn record(&mut self, islands: &[Vec<Scored>]) {
        let generation = self.history.len();
        let best = islands
            .iter()
            .filter_map(|island| island.first())
            .min_by(|a, b| by_fitness(a, b))
            .expect("islands are never empty");
        if best.fitness < self.best.1 {
            self.best = (best.genome.clone(), best.fitness);
        }
        if improved(best.fitness, self.stall_reference, self.config.tolerance) {
            self.stall_reference = best.fitness;
            self.stall = 0;
        } else {
            self.stall += 1;
        }
        self.history.push(GenerationRecord {
            generation,
            best: best.fitness.cost,
            mean: mean_finite(islands.iter().flatten().map(|m| m.fitness.cost)),
            evaluations: self.evaluations,
        });
        self.done =
            generation >= self.config.generations || self.stall >= self.config.stall_generations;
    }

    /// The next generation from the scored one: migration when due, then each island bred.
    fn breed(&mut self, mut islands: Vec<Vec<Scored>>) -> Vec<Vec<Vec<f64>>> {
        let scored = self.history.len() - 1;
        if scored > 0 && scored.is_multiple_of(self.config.migration_interval) {
            migrate(&mut islands, self.config.migrants());
        }
        let sigma = self.config.mutation_sigma(scored + 1);
        islands
            .iter()
            .map(|island| {
                breed_island(
                    island,
                    self.config.island_elites(island.len()),
                    sigma,
                    &self.config,
                    &self.genes,
                    &mut self.rng,
                )
            })
            .collect()
    }
}

impl AskTell for Ga {
    type Told = Fitness;

    fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.done {
            return Vec::new();
        }
        if let Some(asked) = &self.asked {
            return asked.clone();
        }
        // Every genome of a known or already asked cell becomes that cell's genome.
        let mut fresh: BTreeMap<Vec<u64>, Vec<f64>> = BTreeMap::new();
        let mut asked = Vec::new();
        let mut population = std::mem::take(&mut self.population);
        for genome in population.iter_mut().flatten() {
            let k = self.key(genome);
            if let Some((known, _)) = self.known.get(&k) {
                genome.clone_from(known);
            } else if let Some(first) = fresh.get(&k) {
                genome.clone_from(first);
            } else {
                fresh.insert(k, genome.clone());
                asked.push(genome.clone());
            }
        }
        self.population = population;
        self.asked = Some(asked.clone());
        asked
    }

    fn tell(&mut self, told: &[Fitness]) -> Result<()> {
        check_told(self.asked.as_ref().map(Vec::len), told.len())?;
        for (genome, &fitness) in self.asked.take().into_iter().flatten().zip(told) {
            self.known.insert(self.key(&genome), (genome, fitness));
        }
        self.evaluations += told.len();
        let islands = self.score();
        self.record(&islands);
        if !self.done {
            self.population = self.breed(islands);
        }
        Ok(())
    }

    fn is_done(&self) -> bool {
        self.done
    }

    fn generation(&self) -> usize {
        self.history.len()
    }

    fn evaluations(&self) -> usize {
        self.evaluations
    }

    fn lowest(&self) -> f64 {
        self.best.1.cost
    }
}

impl Minimizer for Ga {
    fn best(&self) -> (Vec<f64>, Fitness) {
        self.best.clone()
    }

    fn history(&self) -> &[GenerationRecord] {
        &self.history
    }
}

/// Progress for the stall rule: becoming feasible, or a drop of more than `tolerance` relative
/// to the reference in the cost (both feasible) or in the violation (both infeasible); anything
/// evaluated improves on a failure.
fn improved(best: Fitness, reference: Fitness, tolerance: f64) -> bool {
    let drop = |x: f64, reference: f64| x < reference - tolerance * reference.abs();
    match (best.is_feasible(), reference.is_feasible()) {
        _ if reference == Fitness::FAILED => best < reference,
        (true, true) => drop(best.cost, reference.cost),
        (true, false) => true,
        (false, true) => false,
        (false, false) => drop(best.violation, reference.violation),
    }
}

/// Ring migration: copies of each island's `count` best replace the next island's `count` worst.
/// Islands are sorted best first, before and after.
fn migrate(islands: &mut [Vec<Scored>], count: usize) {
    if islands.len() < 2 || count == 0 {
        return;
    }
    let migrants: Vec<Vec<Scored>> = islands.iter().map(|i| i[..count].to_vec()).collect();
    let ring = islands.len();
    for (from, group) in migrants.into_iter().enumerate() {
        let to = &mut islands[(from + 1) % ring];
        to.truncate(to.len() - count);
        to.extend(group);
        to.sort_by(by_fitness);
    }
}

/// One island's next generation: its `elites` best, then crossover children, then mutants.
fn breed_island(
    island: &[Scored],
    elites: usize,
    sigma: f64,
    config: &GaConfig,
    genes: &[Gene],
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<f64>> {
    let rest = island.len() - elites;
    let crossovers = (config.crossover_fraction * rest as f64).round() as usize;
    let mut next: Vec<Vec<f64>> = island[..elites].iter().map(|m| m.genome.clone()).collect();
    for _ in 0..crossovers {
        let a = tournament(island.len(), config.tournament_size, rng);
        let b = tournament(island.len(), config.tournament_size, rng);
        let child = blend(
            &island[a].genome,
            &island[b].genome,
            config.blend_alpha,
            genes,
            rng,
        );
        next.push(child);
    }
    for _ in crossovers..rest {
        let parent = tournament(island.len(), config.tournament_size, rng);
        next.push(mutate(&island[parent].genome, sigma, genes, rng));
    }
    next
}

/// Index of the tournament winner among `size` draws from an island sorted best first: the
/// smallest index drawn.
fn tournament(len: usize, size: usize, rng: &mut impl RngCore) -> usize {
    (0..size)
        .map(|_| ((unit(rng) * len as f64) as usize).min(len - 1))
        .fold(len - 1, usize::min)
}

/// BLX-α child of `a` and `b`, clamped into the bounds.
fn blend(a: &[f64], b: &[f64], alpha: f64, genes: &[Gene], rng: &mut impl RngCore) -> Vec<f64> {
    genes
        .iter()
        .zip(a.iter().zip(b))
        .map(|(g, (&x, &y))| {
            let span = (x - y).abs();
            g.clamp(x.min(y) - alpha * span + unit(rng) * (1.0 + 2.0 * alpha) * span)
        })
        .collect()
}

/// Gaussian mutant: each gene moved by N(0, (sigma × width)^2), clamped into the bounds.
fn mutate(parent: &[f64], sigma: f64, genes: &[Gene], rng: &mut impl RngCore) -> Vec<f64> {
    genes
        .iter()
        .zip(parent)
        .map(|(g, &x)| g.clamp(x + sigma * g.width() * gaussian(rng)))
        .collect()
}

/// `count` genomes drawn uniformly within the genes' bounds: an initial population.
pub(super) fn uniform_genomes(
    genes: &[Gene],
    count: usize,
    rng: &mut impl RngCore,
) -> Vec<Vec<f64>> {
    (0..count)
        .map(|_| {
            genes
                .iter()
                .map(|g| g.clamp(g.low + unit(rng) * g.width()))
                .collect()
        })
        .collect()
}

/// Uniform on [0, 1) from 53 random bits (as the road phases: the same on every platform).
pub(super) fn unit(rng: &mut impl RngCore) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Standard normal by Box-Muller (finite: the logarithm's argument is in (0, 1]).
fn gaussian(rng: &mut impl RngCore) -> f64 {
    let radius = (-2.0 * (1.0 - unit(rng)).ln()).sqrt();
    radius * (TAU * unit(rng)).cos()
}

/// Cache cell of a genome: per gene, the index of its `resolution` × width interval from the
/// lower bound; with resolution 0, the gene's bits (-0 read as +0).
fn cell(genome: &[f64], genes: &[Gene], resolution: f64) -> Vec<u64> {
    genome
        .iter()
        .zip(genes)
        .map(|(&x, g)| {
            if resolution > 0.0 {
                ((x - g.low) / (resolution * g.width())).round() as u64
            } else {
                (x + 0.0).to_bits()
            }
        })
        .collect()
}

/// Sizes of `parts` near-equal shares of `total`, the larger first.
fn split(total: usize, parts: usize) -> Vec<usize> {
    (0..parts)
        .map(|i| total / parts + usize::from(i < total % parts))
        .collect()
}

fn into_islands(flat: Vec<Vec<f64>>, islands: usize) -> Vec<Vec<Vec<f64>>> {
    let mut rest = flat.into_iter();
    split(rest.len(), islands)
        .into_iter()
        .map(|n| rest.by_ref().take(n).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::minimize;

    fn scored(costs: &[f64]) -> Vec<Scored> {
        costs
            .iter()
            .map(|&c| Scored {
                genome: vec![c],
                fitness: Fitness::from(c),
            })
            .collect()
    }

    /// Every island keeps at least one elite when there are any, and never more than it holds.
    #[test]
    fn elite_shares_fit_the_islands() {
        for population in 2..40 {
            for islands in 1..=population / 2 {
                let sizes = split(population, islands);
                assert_eq!(sizes.iter().sum::<usize>(), population);
                for elite_count in 0..population {
                    let config = GaConfig {
                        population,
                        islands,
                        elite_count: Some(elite_count),
                        ..GaConfig::default()
                    };
                    let shares: Vec<usize> =
                        sizes.iter().map(|&n| config.island_elites(n)).collect();
                    assert!(sizes.iter().zip(&shares).all(|(&n, &e)| e <= n));
                    assert!(shares.iter().all(|&e| e >= elite_count.min(1)));
                    assert!(shares.iter().sum::<usize>() >= elite_count);
                }
            }
        }
    }

    #[test]
    fn migration_replaces_the_worst_of_the_next_island_in_a_ring() {
        let mut islands = vec![
            scored(&[1.0, 2.0, 3.0]),
            scored(&[10.0, 20.0, 30.0]),
            scored(&[100.0, 200.0, 300.0]),
        ];
        migrate(&mut islands, 1);
        assert_eq!(islands[0], scored(&[1.0, 2.0, 100.0]));
        assert_eq!(islands[1], scored(&[1.0, 10.0, 20.0]));
        assert_eq!(islands[2], scored(&[10.0, 100.0, 200.0]));
    }

    /// Island 0 starts in [0, 1], island 1 in [9, 10]; without mutation and with α = 0 neither can
    /// leave its hull, so a genome below 9 in island 1 can only have migrated.
    #[test]
    fn island_best_reaches_the_next_island_at_the_migration_interval() {
        let genes = [Gene::new("x", 0.0, 10.0).unwrap()];
        let config = GaConfig {
            population: 20,
            islands: 2,
            migration_interval: 3,
            migration_fraction: 0.1,
            elite_count: Some(2),
            blend_alpha: 0.0,
            mutation_scale: 0.0,
            ..GaConfig::default()
        };
        let rows = (0..20)
            .map(|i| {
                vec![if i < 10 {
                    0.1 * i as f64
                } else {
                    9.0 + 0.1 * (i - 10) as f64
                }]
            })
            .collect();
        let mut ga = Ga::seeded(&genes, &config, 1)
            .unwrap()
            .with_initial_population(rows)
            .unwrap();
        let step = |ga: &mut Ga| {
            let asked = ga.ask();
            let costs: Vec<Fitness> = asked.iter().map(|g| Fitness::from(g[0] * g[0])).collect();
            ga.tell(&costs).unwrap();
        };
        for _ in 0..3 {
            step(&mut ga);
            assert!(ga.population[1].iter().all(|g| g[0] >= 9.0));
        }
        step(&mut ga);
        assert!(
            ga.population[1].contains(&ga.best.0),
            "{:?}",
            ga.population[1]
        );
        assert!(ga.best.0[0] < 1.0);
    }

    #[test]
    fn blend_crosses_one_gene_and_stays_in_bounds() {
        let genes = [Gene::new("x", 0.0, 1.0).unwrap()];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let children: Vec<f64> = (0..1000)
            .map(|_| blend(&[0.2], &[0.9], 0.5, &genes, &mut rng)[0])
            .collect();
        assert!(children.iter().all(|&c| (0.0..=1.0).contains(&c)));
        // α = 0.5 reaches beyond the parents on both sides (the upper side is clamped to 1).
        assert!(children.iter().any(|&c| c < 0.2) && children.contains(&1.0));
        assert!(children.iter().any(|&c| c > 0.2 && c < 0.9));
    }

    /// With no mutation left the child is its parent bit for bit, so the cache answers it.
    #[test]
    fn spent_mutation_copies_the_parent() {
        let genes = [Gene::new("x", 0.0, 1.0).unwrap()];
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        assert_eq!(mutate(&[0.3], 0.0, &genes, &mut rng), vec![0.3]);
        let far = mutate(&[0.3], 1e6, &genes, &mut rng)[0];
        assert!(far == 0.0 || far == 1.0);
    }

    #[test]
    fn initial_population_rows_are_checked() {
        let genes = [Gene::new("k_s", 4000.0, 60000.0).unwrap()];
        let ga = || Ga::seeded(&genes, &GaConfig::default(), 0).unwrap();
        let err = ga()
            .with_initial_population(vec![vec![70000.0]])
            .unwrap_err();
        assert!(err.to_string().contains("k_s") && err.to_string().contains("70000"));
        assert!(ga()
            .with_initial_population(vec![vec![5000.0, 1.0]])
            .is_err());
        assert!(ga()
            .with_initial_population(vec![vec![5000.0]; 51])
            .is_err());
        let mut started = ga();
        started.ask();
        assert!(started.with_initial_population(vec![vec![5000.0]]).is_err());
    }

    #[test]
    fn mutation_scale_shrinks_linearly_to_the_last_generation() {
        let config = GaConfig {
            generations: 10,
            mutation_scale: 0.5,
            mutation_shrink: 0.8,
            ..GaConfig::default()
        };
        for (generation, want) in [(1, 0.46), (5, 0.3), (10, 0.1)] {
            assert!((config.mutation_sigma(generation) - want).abs() < 1e-15);
        }
    }

    fn generations_until_stall(f: fn(f64) -> f64, tolerance: f64) -> usize {
        let genes = [Gene::new("x", 0.0, 1.0).unwrap()];
        let config = GaConfig {
            stall_generations: 5,
            tolerance,
            ..GaConfig::default()
        };
        let mut ga = Ga::seeded(&genes, &config, 2).unwrap();
        minimize(&mut ga, |asked| asked.iter().map(|g| f(g[0])).collect()).unwrap();
        ga.history.len()
    }

    /// Generation 0 sets the reference; five more without progress stop the run.
    #[test]
    fn stall_counts_only_improvements_above_the_tolerance() {
        assert_eq!(generations_until_stall(|_| 1.0, 1e-6), 6);
        // Still improving, but by less than 1e-9 relative each time.
        let creeping = |x: f64| 1.0 + 1e-9 * x;
        assert_eq!(generations_until_stall(creeping, 1e-6), 6);
        assert!(generations_until_stall(creeping, 1e-12) > 6);
    }
}
