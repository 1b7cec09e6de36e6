//! NSGA-II (Deb, Pratap, Agarwal & Meyarivan 2002) as an ask/tell state machine: a front of
//! designs trading several objectives off, for one speed. Each tell merges the offspring asked
//! with their parents, keeps the best half by non-dominated rank and then crowding distance, and
//! breeds the next offspring by binary tournaments on (rank, crowding), simulated binary
//! crossover (SBX) and polynomial mutation, both bounded (Deb & Agrawal 1995; Deb's reference
//! code).
//!
//! Domination is constrained (Deb 2000): a feasible point dominates an infeasible one, between
//! infeasible points the smaller violation dominates, between feasible points Pareto dominance
//! decides. Seeded and deterministic: the same seed and the same values told give the same run.

use super::ga::{at_least, fraction, uniform_genomes, unit};
use super::{check_told, validate_genes, AskTell, Gene};
use crate::error::{positive, Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;

/// NSGA-II settings; the defaults are Deb's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Nsga2Config {
    /// Parents kept and offspring bred per generation.
    pub population: usize,
    /// Generations bred after the initial population.
    pub generations: usize,
    /// Probability that a pair of parents is crossed (SBX); otherwise the children copy them.
    pub crossover_probability: f64,
    /// SBX distribution index: larger keeps children nearer their parents.
    pub crossover_eta: f64,
    /// Polynomial mutation distribution index.
    pub mutation_eta: f64,
    /// Probability that a gene mutates; None: 1 / number of genes.
    pub mutation_probability: Option<f64>,
}

impl Default for Nsga2Config {
    fn default() -> Self {
        Nsga2Config {
            population: 100,
            generations: 100,
            crossover_probability: 0.9,
            crossover_eta: 15.0,
            mutation_eta: 20.0,
            mutation_probability: None,
        }
    }
}

impl Nsga2Config {
    pub fn validate(&self) -> Result<()> {
        at_least("NSGA-II population", self.population, 4)?;
        if self.population > super::ga::MAX_POPULATION {
            return Err(Error::invalid(
                "NSGA-II population",
                self.population,
                &format!("must be at most {} per speed", super::ga::MAX_POPULATION),
            ));
        }
        at_least("NSGA-II generations", self.generations, 1)?;
        fraction("NSGA-II crossover_probability", self.crossover_probability)?;
        positive("NSGA-II crossover_eta", self.crossover_eta, "")?;
        positive("NSGA-II mutation_eta", self.mutation_eta, "")?;
        if let Some(p) = self.mutation_probability {
            fraction("NSGA-II mutation_probability", p)?;
        }
        Ok(())
    }
}

/// What a design scores: the objectives (all minimised) and its total normalised constraint
/// violation (0 when feasible).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParetoFitness {
    #[serde(deserialize_with = "crate::serde_float::infs_if_null")]
    pub objectives: Vec<f64>,
    #[serde(deserialize_with = "crate::serde_float::inf_if_null")]
    pub violation: f64,
}

impl ParetoFitness {
    /// NaN reads as +inf (a failed evaluation never wins a comparison).
    pub fn new(objectives: Vec<f64>, violation: f64) -> Self {
        let clean = |x: f64| if x.is_nan() { f64::INFINITY } else { x };
        ParetoFitness {
            objectives: objectives.into_iter().map(clean).collect(),
            violation: clean(violation).max(0.0),
        }
    }

    pub fn is_feasible(&self) -> bool {
        self.violation == 0.0
    }

    /// Constrained domination (see the module notes).
    pub fn dominates(&self, other: &ParetoFitness) -> bool {
        match (self.is_feasible(), other.is_feasible()) {
            (true, false) => true,
            (false, true) => false,
            (false, false) => self.violation < other.violation,
            (true, true) => {
                let pairs = || self.objectives.iter().zip(&other.objectives);
                pairs().all(|(a, b)| a <= b) && pairs().any(|(a, b)| a < b)
            }
        }
    }
}

/// A design of the population and what it scored.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub genome: Vec<f64>,
    pub fitness: ParetoFitness,
}

/// A parent with its non-dominated rank (0: the front) and crowding distance.
#[derive(Clone, Debug)]
struct Member {
    point: Point,
    rank: usize,
    crowding: f64,
}

/// NSGA-II over `genes`.
#[derive(Clone, Debug)]
pub struct Nsga2 {
    config: Nsga2Config,
    genes: Vec<Gene>,
    rng: ChaCha8Rng,
    parents: Vec<Member>,
    /// The genomes awaiting scores (generation 0: the initial population).
    offspring: Vec<Vec<f64>>,
    asked: bool,
    generation: usize,
    evaluations: usize,
    done: bool,
}

impl Nsga2 {
    /// The initial population drawn uniformly in the bounds from a ChaCha8 seeded with `seed`.
    pub fn seeded(genes: &[Gene], config: &Nsga2Config, seed: u64) -> Result<Self> {
        validate_genes(genes)?;
        config.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let offspring = uniform_genomes(genes, config.population, &mut rng);
        Ok(Nsga2 {
            config: config.clone(),
            genes: genes.to_vec(),
            rng,
            parents: Vec::new(),
            offspring,
            asked: false,
            generation: 0,
            evaluations: 0,
            done: false,
        })
    }

    /// The current non-dominated front (rank 0 of the parents): under constraints the feasible
    /// non-dominated points, or, with none feasible, the least-violating ones.
    pub fn front(&self) -> Vec<Point> {
        self.parents
            .iter()
            .filter(|m| m.rank == 0)
            .map(|m| m.point.clone())
            .collect()
    }

    /// `population` children: pairs of tournament winners crossed by SBX, each child mutated.
    fn breed(&mut self) -> Vec<Vec<f64>> {
        let n = self.config.population;
        let mutation = self
            .config
            .mutation_probability
            .unwrap_or(1.0 / self.genes.len() as f64);
        let mut children = Vec::with_capacity(n + 1);
        while children.len() < n {
            let a = self.tournament();
            let b = self.tournament();
            let (mut c1, mut c2) = (a.clone(), b.clone());
            if unit(&mut self.rng) < self.config.crossover_probability {
                for (i, g) in self.genes.iter().enumerate() {
                    (c1[i], c2[i]) = sbx(a[i], b[i], g, self.config.crossover_eta, &mut self.rng);
                }
            }
            for child in [&mut c1, &mut c2] {
                for (x, g) in child.iter_mut().zip(&self.genes) {
                    if unit(&mut self.rng) < mutation {
                        *x = polynomial_mutation(*x, g, self.config.mutation_eta, &mut self.rng);
                    }
                }
            }
            children.push(c1);
            children.push(c2);
        }
        children.truncate(n);
        children
    }

    /// Binary tournament: the lower rank wins, then the larger crowding distance, then the
    /// first drawn.
    fn tournament(&mut self) -> Vec<f64> {
        let n = self.parents.len();
        let mut draw = || ((unit(&mut self.rng) * n as f64) as usize).min(n - 1);
        let (a, b) = (draw(), draw());
        let (ma, mb) = (&self.parents[a], &self.parents[b]);
        let b_wins = mb.rank < ma.rank || (mb.rank == ma.rank && mb.crowding > ma.crowding);
        if b_wins { &mb.point } else { &ma.point }.genome.clone()
    }
}

impl AskTell for Nsga2 {
    type Told = ParetoFitness;

    /// The genomes to score now (empty when done); asking again before telling repeats them.
    fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.done {
            return Vec::new();
        }
        self.asked = true;
        self.offspring.clone()
    }

    /// ParetoFitness of the last ask, in its order: selects the next parents and breeds.
    fn tell(&mut self, scores: &[ParetoFitness]) -> Result<()> {
        check_told(self.asked.then_some(self.offspring.len()), scores.len())?;
        if let Some(s) = scores
            .iter()
            .find(|s| s.objectives.len() != scores[0].objectives.len() || s.objectives.is_empty())
        {
            return Err(Error::invalid(
                "NSGA-II objectives",
                s.objectives.len(),
                "every point needs the same number (>= 1) of objectives",
            ));
        }
        self.asked = false;
        self.evaluations += scores.len();
        let mut pool: Vec<Point> = self.parents.drain(..).map(|m| m.point).collect();
        pool.extend(
            std::mem::take(&mut self.offspring)
                .into_iter()
                .zip(scores)
                .map(|(genome, s)| Point {
                    genome,
                    fitness: ParetoFitness::new(s.objectives.clone(), s.violation),
                }),
        );
        self.parents = survivors(pool, self.config.population);
        self.done = self.generation >= self.config.generations;
        self.generation += 1;
        if !self.done {
            self.offspring = self.breed();
        }
        Ok(())
    }

    fn is_done(&self) -> bool {
        self.done
    }

    /// Generations told so far.
    fn generation(&self) -> usize {
        self.generation
    }

    /// ParetoFitness told so far.
    fn evaluations(&self) -> usize {
        self.evaluations
    }

    fn lowest(&self) -> f64 {
        self.parents
            .iter()
            .filter(|m| m.rank == 0 && m.point.fitness.is_feasible())
            .map(|m| m.point.fitness.objectives[0])
            .fold(f64::INFINITY, f64::min)
    }
}

/// The `n` best of `pool` by rank, then by crowding distance within the last front admitted,
/// with their ranks and distances.
fn survivors(pool: Vec<Point>, n: usize) -> Vec<Member> {
    let scores: Vec<&ParetoFitness> = pool.iter().map(|p| &p.fitness).collect();
    let mut keyed: Vec<(usize, usize, f64)> = Vec::with_capacity(pool.len());
    for (rank, front) in non_dominated_fronts(&scores).into_iter().enumerate() {
        let crowding = crowding_distances(&scores, &front);
        keyed.extend(front.into_iter().zip(crowding).map(|(i, c)| (i, rank, c)));
    }
    keyed.sort_by(|a, b| a.1.cmp(&b.1).then(b.2.total_cmp(&a.2)));
    keyed.truncate(n);
    let mut pool: Vec<Option<Point>> = pool.into_iter().map(Some).collect();
    keyed
        .into_iter()
        .map(|(i, rank, crowding)| Member {
            point: pool[i].take().expect("each point kept once"),
            rank,
            crowding,
        })
        .collect()
}

/// Fast non-dominated sorting: the indices of `scores` front by front (front 0 dominated by
/// none), each in index order.
pub fn non_dominated_fronts(scores: &[&ParetoFitness]) -> Vec<Vec<usize>> {
    let n = scores.len();
    let mut dominated_by = vec![0usize; n];
    let mut dominates: Vec<Vec<usize>> = vec![Vec::new(); n];
    for i in 0..n {
        for j in i + 1..n {
            if scores[i].dominates(scores[j]) {
                dominates[i].push(j);
                dominated_by[j] += 1;
            } else if scores[j].dominates(scores[i]) {
                dominates[j].push(i);
                dominated_by[i] += 1;
            }
        }
    }
    let mut fronts = Vec::new();
    let mut current: Vec<usize> = (0..n).filter(|&i| dominated_by[i] == 0).collect();
    while !current.is_empty() {
        let mut next = Vec::new();
        for &i in &current {
            for &j in &dominates[i] {
                dominated_by[j] -= 1;
                if dominated_by[j] == 0 {
                    next.push(j);
                }
            }
        }
        next.sort_unstable();
        fronts.push(std::mem::replace(&mut current, next));
    }
    fronts
}

/// Crowding distance of each point of `front` (in its order): the sum over objectives of the
/// normalised gap between its neighbours; +inf at each objective's extremes.
pub fn crowding_distances(scores: &[&ParetoFitness], front: &[usize]) -> Vec<f64> {
    let mut distance = vec![0.0; front.len()];
    let objectives = front.first().map_or(0, |&i| scores[i].objectives.len());
    let mut order: Vec<usize> = (0..front.len()).collect();
    for m in 0..objectives {
        let value = |k: usize| scores[front[k]].objectives[m];
        order.sort_by(|&a, &b| value(a).total_cmp(&value(b)).then(a.cmp(&b)));
        let (Some(&first), Some(&last)) = (order.first(), order.last()) else {
            continue;
        };
        let span = value(last) - value(first);
        distance[first] = f64::INFINITY;
        distance[last] = f64::INFINITY;
        if !(span.is_finite() && span > 0.0) {
            continue;
        }
        for w in order.windows(3) {
            distance[w[1]] += (value(w[2]) - value(w[0])) / span;
        }
    }
    distance
}

/// SBX of one gene of two parents, bounded (Deb's reference code): each gene crossed with
/// probability ½; the children swapped with probability ½.
fn sbx(a: f64, b: f64, gene: &Gene, eta: f64, rng: &mut ChaCha8Rng) -> (f64, f64) {
    if unit(rng) >= 0.5 || (a - b).abs() <= 1e-14 * gene.width() {
        return (a, b);
    }
    let (y1, y2) = (a.min(b), a.max(b));
    let spread = |beta: f64, u: f64| {
        let alpha = 2.0 - beta.powf(-(eta + 1.0));
        if u <= 1.0 / alpha {
            (u * alpha).powf(1.0 / (eta + 1.0))
        } else {
            (1.0 / (2.0 - u * alpha)).powf(1.0 / (eta + 1.0))
        }
    };
    let u = unit(rng);
    let low = spread(1.0 + 2.0 * (y1 - gene.low) / (y2 - y1), u);
    let high = spread(1.0 + 2.0 * (gene.high - y2) / (y2 - y1), u);
    let c1 = gene.clamp(0.5 * ((y1 + y2) - low * (y2 - y1)));
    let c2 = gene.clamp(0.5 * ((y1 + y2) + high * (y2 - y1)));
    if unit(rng) < 0.5 {
        (c2, c1)
    } else {
        (c1, c2)
    }
}

/// Bounded polynomial mutation of one gene (Deb's reference code).
fn polynomial_mutation(x: f64, gene: &Gene, eta: f64, rng: &mut ChaCha8Rng) -> f64 {
    let width = gene.width();
    let (d1, d2) = ((x - gene.low) / width, (gene.high - x) / width);
    let u = unit(rng);
    let power = 1.0 / (eta + 1.0);
    let dq = if u < 0.5 {
        let v = 2.0 * u + (1.0 - 2.0 * u) * (1.0 - d1).powf(eta + 1.0);
        v.powf(power) - 1.0
    } else {
        let v = 2.0 * (1.0 - u) + 2.0 * (u - 0.5) * (1.0 - d2).powf(eta + 1.0);
        1.0 - v.powf(power)
    };
    gene.clamp(x + dq * width)
}

/// Orders points by their first objective (a front's natural order for two objectives).
pub fn by_first_objective(a: &Point, b: &Point) -> Ordering {
    a.fitness.objectives[0].total_cmp(&b.fitness.objectives[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(objectives: &[f64], violation: f64) -> ParetoFitness {
        ParetoFitness::new(objectives.to_vec(), violation)
    }

    #[test]
    fn constrained_domination_follows_debs_rules() {
        let (a, b) = (s(&[1.0, 2.0], 0.0), s(&[2.0, 2.0], 0.0));
        assert!(a.dominates(&b) && !b.dominates(&a));
        let (c, d) = (s(&[1.0, 3.0], 0.0), s(&[2.0, 1.0], 0.0));
        assert!(!c.dominates(&d) && !d.dominates(&c));
        let infeasible = s(&[0.0, 0.0], 0.1);
        assert!(b.dominates(&infeasible));
        assert!(infeasible.dominates(&s(&[0.0, 0.0], 0.2)));
        assert!(!a.dominates(&a.clone()));
        assert_eq!(s(&[f64::NAN], f64::NAN), s(&[f64::INFINITY], f64::INFINITY));
    }

    #[test]
    fn fronts_and_crowding_of_a_small_set() {
        let points = [
            s(&[1.0, 4.0], 0.0),
            s(&[2.0, 2.0], 0.0),
            s(&[4.0, 1.0], 0.0),
            s(&[3.0, 3.0], 0.0),
            s(&[5.0, 5.0], 0.0),
            s(&[0.0, 0.0], 1.0),
        ];
        let refs: Vec<&ParetoFitness> = points.iter().collect();
        let fronts = non_dominated_fronts(&refs);
        assert_eq!(fronts, vec![vec![0, 1, 2], vec![3], vec![4], vec![5]]);
        let d = crowding_distances(&refs, &fronts[0]);
        assert_eq!(d[0], f64::INFINITY);
        assert_eq!(d[2], f64::INFINITY);
        // Neighbours of (2, 2): (1, 4) and (4, 1); spans 3 and 3.
        assert!((d[1] - (3.0 / 3.0 + 3.0 / 3.0)).abs() < 1e-15);
    }

    #[test]
    fn operators_stay_in_bounds_and_spread_around_the_parents() {
        let g = Gene::new("x", 0.0, 1.0).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let children: Vec<(f64, f64)> = (0..2000)
            .map(|_| sbx(0.3, 0.6, &g, 15.0, &mut rng))
            .collect();
        let all = children.iter().flat_map(|&(a, b)| [a, b]);
        assert!(all.clone().all(|x| (0.0..=1.0).contains(&x)));
        assert!(all.clone().any(|x| x < 0.3) && all.clone().any(|x| x > 0.6));
        let mutants: Vec<f64> = (0..2000)
            .map(|_| polynomial_mutation(0.95, &g, 20.0, &mut rng))
            .collect();
        assert!(mutants.iter().all(|x| (0.0..=1.0).contains(x)));
        assert!(mutants.iter().any(|&x| x < 0.95) && mutants.iter().any(|&x| x > 0.95));
    }
}
