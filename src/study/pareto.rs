//! Pareto fronts (`suspgpu run --objective pareto`): per model and speed, the designs of the
//! genome that trade two objectives off (`--pareto-objectives`, J1 and J2 by default), found by
//! NSGA-II with one batch per generation over all speeds, under the study's constraints. Beside
//! each front: the paper's weighted optimum and the classic design of the weighted study that
//! runs first, on the same roads.

use super::objective::{BulkObjective, TimeDomain};
use super::run::{frequency_domain, ModelRun};
use crate::batch::{Item, MetricSet, TABLE_MEMORY};
use crate::config::Config;
use crate::error::Result;
use crate::eval::Evaluator;
use crate::model::constraints::Constraints;
use crate::model::objective::Summary;
use crate::model::objective::{Method, ParetoObjective};
use crate::model::space::{design_from, genes, DesignGene};
use crate::model::{Design, Model, RoadSet, Weights};
use crate::optim::nsga2::{by_first_objective, Point};
use crate::optim::{Nsga2, ParetoFitness};
use serde::{Deserialize, Serialize};

/// A design beside a front, with its results on the study's roads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontPoint {
    pub design: Design,
    pub summary: Summary,
    /// Keeps every constraint (true without constraints).
    pub feasible: bool,
}

/// One speed's front, ordered by the first objective.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpeedFront {
    /// m/s.
    pub speed: f64,
    pub front: Vec<FrontPoint>,
    /// The weighted study's optimum and classic design at this speed.
    pub weighted: FrontPoint,
    pub classic: FrontPoint,
}

/// One model's fronts.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ParetoRun {
    pub model: Model,
    pub method: Method,
    pub genes: Vec<DesignGene>,
    pub objectives: [ParetoObjective; 2],
    pub speeds: Vec<SpeedFront>,
}

impl SpeedFront {
    /// (low, high) of `objective` over the front.
    pub fn span(&self, objective: ParetoObjective) -> (f64, f64) {
        self.front
            .iter()
            .map(|p| objective.value(&p.summary))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    }
}

/// The fronts of every model of `config` on `roads`, beside `weighted` (the mixed study's runs
/// of the same models, on the same roads).
pub fn run_fronts(
    config: &Config,
    roads: &std::sync::Arc<RoadSet>,
    evaluator: &mut dyn Evaluator,
    weighted: &[ModelRun],
) -> Result<Vec<ParetoRun>> {
    config
        .study
        .models
        .list()
        .into_iter()
        .filter_map(|model| weighted.iter().find(|r| r.model == model))
        .map(|w| match w.method {
            Method::Freq => {
                let classes = vec![config.road.class; config.speeds.values.len()];
                fronts(config, w, &mut frequency_domain(config, roads, &classes))
            }
            Method::Time => {
                let prepared = config
                    .scenario(w.model, roads.clone())?
                    .chunked(TABLE_MEMORY)?;
                fronts(config, w, &mut TimeDomain::new(&mut *evaluator, &prepared))
            }
        })
        .collect()
}

/// What NSGA-II is told of `s`: the objectives and the violation; a failure is +inf in both.
fn pareto_fitness(
    s: &Summary,
    objectives: [ParetoObjective; 2],
    constraints: &Constraints,
    method: Method,
) -> ParetoFitness {
    if s.failed > 0 {
        return ParetoFitness::new(vec![f64::INFINITY; 2], f64::INFINITY);
    }
    ParetoFitness::new(
        objectives.iter().map(|o| o.value(s)).collect(),
        constraints.violation(s, method),
    )
}

/// One NSGA-II per speed (speed i seeded with seed + i) over the model's genome, in lockstep.
fn fronts(config: &Config, weighted: &ModelRun, bulk: &mut dyn BulkObjective) -> Result<ParetoRun> {
    let space = config.genes(weighted.model)?;
    let base = config.vehicle.design(Design::default().ks);
    let objectives = config.study.pareto_objectives;
    let method = bulk.method();
    let weights = Weights::default();
    let mut searches: Vec<Nsga2> = (0..config.speeds.values.len())
        .map(|i| {
            Nsga2::seeded(
                &genes(&space),
                &config.search.nsga2,
                config.search.seed + i as u64,
            )
        })
        .collect::<Result<_>>()?;
    let set = objectives
        .iter()
        .fold(MetricSet::read_by(&weights), |set, o| {
            set.with(if o.weighted() {
                MetricSet::All
            } else {
                MetricSet::Unweighted
            })
        });
    while searches.iter().any(|s| !s.is_done()) {
        let asks: Vec<Vec<Vec<f64>>> = searches.iter_mut().map(Nsga2::ask).collect();
        let summaries = bulk
            .evaluate(&items(base, &space, &asks), &weights, set)?
            .summaries;
        let mut told = summaries
            .iter()
            .map(|s| pareto_fitness(s, objectives, &config.constraints, method));
        for (search, a) in searches.iter_mut().zip(&asks) {
            if !a.is_empty() {
                search.tell(&told.by_ref().take(a.len()).collect::<Vec<_>>())?;
            }
        }
    }
    let fronts: Vec<Vec<Vec<f64>>> = searches
        .iter()
        .map(|s| distinct_front(s).into_iter().map(|p| p.genome).collect())
        .collect();
    let items = items(base, &space, &fronts);
    let summaries = bulk.evaluate(&items, &weights, MetricSet::All)?.summaries;
    let point = |design: Design, summary: &Summary| FrontPoint {
        design,
        summary: summary.clone(),
        feasible: config
            .constraints
            .assess(summary, method)
            .is_none_or(|f| f.feasible),
    };
    let mut results = items.iter().zip(&summaries);
    let speeds = fronts
        .iter()
        .zip(&weighted.speeds)
        .map(|(f, w)| SpeedFront {
            speed: w.speed,
            front: results
                .by_ref()
                .take(f.len())
                .map(|(item, s)| point(item.design, s))
                .collect(),
            weighted: point(w.optimum, &w.opt),
            classic: point(config.vehicle.design(w.ks_classic), &w.classic),
        })
        .collect();
    Ok(ParetoRun {
        model: weighted.model,
        method,
        genes: space,
        objectives,
        speeds,
    })
}

/// Every speed's genomes as one list of items, speed by speed.
fn items(base: Design, space: &[DesignGene], genomes: &[Vec<Vec<f64>>]) -> Vec<Item> {
    genomes
        .iter()
        .enumerate()
        .flat_map(|(speed, g)| {
            g.iter().map(move |x| Item {
                design: design_from(base, space, x),
                speed,
            })
        })
        .collect()
}

/// The search's front by its first objective, each objective pair once.
fn distinct_front(search: &Nsga2) -> Vec<Point> {
    let mut front = search.front();
    front.sort_by(by_first_objective);
    front.dedup_by(|a, b| a.fitness.objectives == b.fitness.objectives);
    front
}

/// Per model and speed: the front's size and its spans of J1 and J2, with the weighted optimum
/// and the classic design.
pub fn summary_lines(runs: &[ParetoRun]) -> Vec<String> {
    runs.iter()
        .flat_map(|r| {
            r.speeds.iter().map(move |s| {
                let (j1, j2) = (s.span(ParetoObjective::J1), s.span(ParetoObjective::J2));
                let at = |p: &FrontPoint| format!("J1 {:.2} N, J2 {:.2} N", p.summary.j1, p.summary.j2);
                format!(
                    "{} {} m/s: front of {} points ({} vs {}), J1 {:.2}..{:.2} N, J2 {:.2}..{:.2} N; weighted optimum {}; classic {}",
                    r.model.name(),
                    s.speed,
                    s.front.len(),
                    r.objectives[0].name(),
                    r.objectives[1].name(),
                    j1.0,
                    j1.1,
                    j2.0,
                    j2.1,
                    at(&s.weighted),
                    at(&s.classic)
                )
            })
        })
        .collect()
}
