//! Pareto fronts (`suspgpu run --objective pareto`): per model and speed, the designs of the
//! genome that trade two objectives off (`--pareto-objectives`, J1 and J2 by default), found by
//! NSGA-II with one batch per generation over all speeds (the study's executor: progress,
//! checkpoints and signals as for every search), under the study's constraints. Beside
//! each front: the paper's weighted optimum and the classic design of the weighted study that
//! runs first, on the same roads.

use super::executor::{Executor, Observer, Search, Stage, TwoObjectives};
use super::journal::Journal;
use super::objective::{BulkObjective, StudyItem, TimeDomain};
use super::results::{FrontPoint, ModelRun, ParetoRun, SpeedFront};
use super::weighted::frequency_domain;
use crate::batch::{Item, MetricSet, TABLE_MEMORY};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::eval::Evaluator;
use crate::model::objective::{Method, ParetoObjective, Summary};
use crate::model::space::{design_from, genes, DesignGene, VehicleDesign};
use crate::model::{Design, RoadSet, Weights};
use crate::optim::nsga2::{by_first_objective, Point};
use crate::optim::{Nsga2, ParetoFitness};
use std::sync::Arc;

/// The fronts of every model of `config` on `roads`, beside `weighted` (the mixed study's runs
/// of the same models, on the same roads), continuing from `journal`: its complete fronts are
/// taken as they are, and what its NSGA-IIs were told is replayed into the next model's.
pub fn run_fronts(
    config: &Config,
    roads: &Arc<RoadSet>,
    evaluator: &mut dyn Evaluator,
    weighted: &[ModelRun],
    observer: &mut dyn Observer,
    journal: &Journal,
) -> Result<Vec<ParetoRun>> {
    let runs = config
        .study
        .models
        .list()
        .into_iter()
        .filter_map(|model| weighted.iter().find(|r| r.model == model));
    let mut done = Vec::new();
    for (k, w) in runs.enumerate() {
        if let Some(fronts) = journal.fronts.get(k) {
            done.push(fronts.clone());
            continue;
        }
        let replay = match k == journal.fronts.len() {
            true => &journal.fronts_told[..],
            false => &[],
        };
        let ids = speed_ids(config, w)?;
        let sub = config.with_speeds(&ids)?;
        let fronts = match w.method {
            Method::Freq => {
                let classes = vec![config.road.class; ids.len()];
                let bulk = &mut frequency_domain(&sub, roads, &classes);
                fronts(config, w, &ids, bulk, observer, replay)?
            }
            Method::Time => {
                let prepared = sub
                    .scenario(w.model, roads.clone())?
                    .chunked(TABLE_MEMORY)?;
                let bulk = &mut TimeDomain::new(&mut *evaluator, &prepared);
                fronts(config, w, &ids, bulk, observer, replay)?
            }
        };
        observer.fronts_finished(&fronts)?;
        done.push(fronts);
    }
    Ok(done)
}

/// One NSGA-II per speed of `weighted` (index `speed_ids` in the study: speed i is seeded with
/// seed + i) over the model's genome, in lockstep, after replaying `replay` into them.
fn fronts(
    config: &Config,
    weighted: &ModelRun,
    speed_ids: &[usize],
    bulk: &mut dyn BulkObjective,
    observer: &mut dyn Observer,
    replay: &[Vec<Vec<ParetoFitness>>],
) -> Result<ParetoRun> {
    let space = config.genes(weighted.model)?;
    let base = config.vehicle_design(Design::default().ks);
    let [a, b] = config.study.pareto_objectives;
    let method = bulk.method();
    let mut executor = Executor {
        searches: speed_ids
            .iter()
            .map(|&i| -> Result<Search<Nsga2>> {
                let seed = config.search.seed + i as u64;
                Ok(Search {
                    optimiser: Box::new(Nsga2::seeded(&genes(&space), &config.search.nsga2, seed)?),
                    base,
                    space: space.clone(),
                })
            })
            .collect::<Result<_>>()?,
    };
    executor.replay(replay)?;
    bulk.replayed(replay.iter().flatten().map(Vec::len).sum());
    let scoring = TwoObjectives {
        objectives: [a, b],
        constraints: config.constraints,
        weights: Weights::default(),
    };
    let label = format!(
        "{} fronts {} vs {}",
        weighted.model.name(),
        a.name(),
        b.name()
    );
    observer.stage(
        Stage::Fronts,
        &label,
        Some(config.search.nsga2.generations + 1),
    );
    executor.run(bulk, &scoring, observer)?;
    observer.done();
    let fronts: Vec<Vec<Vec<f64>>> = executor
        .searches
        .iter()
        .map(|s| {
            distinct_front(&s.optimiser)
                .into_iter()
                .map(|p| p.genome)
                .collect()
        })
        .collect();
    let items = items(base, &space, &fronts);
    let summaries = bulk
        .evaluate(&items, &scoring.weights, MetricSet::All)?
        .summaries;
    let point = |design: VehicleDesign, summary: &Summary| FrontPoint {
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
            classic: point(config.vehicle_design(w.ks_classic), &w.classic),
        })
        .collect();
    Ok(ParetoRun {
        model: weighted.model,
        method,
        genes: space,
        objectives: [a, b],
        speeds,
    })
}

/// The index in the study of each speed of `run` (a shard's run has some of them).
fn speed_ids(config: &Config, run: &ModelRun) -> Result<Vec<usize>> {
    run.speeds
        .iter()
        .map(|s| {
            let at = config.speeds.values.iter().position(|&v| v == s.speed);
            at.ok_or_else(|| {
                Error::invalid(
                    "speed of a run",
                    s.speed,
                    "is not one of the study's speeds",
                )
            })
        })
        .collect()
}

/// Every speed's genomes as one list of items, speed by speed.
fn items(base: VehicleDesign, space: &[DesignGene], genomes: &[Vec<Vec<f64>>]) -> Vec<StudyItem> {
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
