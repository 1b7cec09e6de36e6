//! The study: for every speed, the suspension parameters that minimise J, for each model and
//! objective, against the classic values, with a confidence interval of the optimum.
//!
//! Per model and objective: the [`Executor`] runs one optimiser per speed over a
//! [`BulkObjective`] (one batch per generation: population × speeds × realisations, the same
//! realisations for every candidate), then the optima and the classic design are evaluated on the
//! same roads, a scan of k_s feeds the bootstrap, the optima are re-run at half the step, and
//! [`crate::stats`] turns the per-road metrics into the results.

use super::executor::{Executor, Observer, Search, Stage, WeightedJ};
use super::journal::Journal;
use super::objective::{
    AccuracyCheck, BulkObjective, FrequencyDomain, PerRoad, StudyItem, TimeDomain,
};
use super::results::{ModelRun, SpeedOptimum};
use crate::batch::{Chunked, Item, MetricSet, Scenario, TABLE_MEMORY};
use crate::config::{describe_vehicle, Config, Genome, Method};
use crate::error::Result;
use crate::eval::Evaluator;
use crate::model::space::{genes, DesignGene, VehicleDesign};
use crate::model::{Design, Model, Objective, RoadClass, RoadSet, Vehicle, Weights};
use crate::optim::{Brent, BrentConfig, Fitness, Ga, Minimizer, OptimizerKind};
use crate::stats::{self, Interval};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;
use std::time::Instant;

/// Runs every model and objective of `config` on `roads` (shared by all of them; with a target
/// interval, the time-domain runs draw their own in rounds), continuing from `journal`: its
/// complete runs are taken as they are, and its costs are replayed into the next run. With
/// `config.study.shard`, only that shard's units (model × objective × class × speed) run: one
/// search per (speed, class) slot, all slots of a model and objective in one batch.
pub fn run_study(
    config: &Config,
    roads: Arc<RoadSet>,
    evaluator: &mut dyn Evaluator,
    observer: &mut dyn Observer,
    journal: &Journal,
) -> Result<Vec<ModelRun>> {
    let mut runs = Vec::new();
    let objectives = config.study.objectives(&config.weights);
    let slots = config.slots();
    let mut unit = 0;
    for model in config.study.models.list() {
        let method = config.study.method(model);
        let mut prepared: Option<(Vec<usize>, Chunked)> = None;
        for &(objective, weights, ks_classic) in &objectives {
            let ids = config
                .study
                .shard
                .map_or((0..slots.len()).collect(), |s| s.units(unit, slots.len()));
            unit += slots.len();
            if ids.is_empty() {
                continue;
            }
            if let Some(done) = journal.runs.get(runs.len()) {
                runs.push(done.clone());
                continue;
            }
            let sub = config.with_speeds(&ids.iter().map(|&i| slots[i].0).collect::<Vec<_>>())?;
            let goal = Goal {
                classes: ids.iter().map(|&i| slots[i].1).collect(),
                model,
                objective,
                weights,
                ks_classic,
                replay: match runs.len() == journal.runs.len() {
                    true => journal.told.clone(),
                    false => Vec::new(),
                },
                speed_ids: ids,
                stage: Stage::Search,
            };
            let run = match method {
                Method::Time if config.study.target_ci.is_some() => {
                    to_target(&sub, &goal, &mut *evaluator, observer)?
                }
                Method::Time => {
                    if prepared.as_ref().is_none_or(|(p, _)| *p != goal.speed_ids) {
                        let scenario = slot_scenario(&sub, &goal, roads.clone())?;
                        prepared = Some((goal.speed_ids.clone(), scenario.chunked(TABLE_MEMORY)?));
                    }
                    let (_, p) = prepared.as_ref().expect("prepared above");
                    optimise(
                        &sub,
                        &goal,
                        &mut TimeDomain::new(&mut *evaluator, p),
                        observer,
                    )?
                }
                Method::Freq => optimise(
                    &sub,
                    &goal,
                    &mut frequency_domain(&sub, &roads, &goal.classes),
                    observer,
                )?,
            };
            observer.finished(&run)?;
            runs.push(run);
        }
    }
    Ok(runs)
}

/// The linear model of `config` in the frequency domain, on the harmonic grid of `roads`, at
/// the speed slots of `config` whose road classes are `classes`.
pub fn frequency_domain<'a>(
    config: &'a Config,
    roads: &RoadSet,
    classes: &[RoadClass],
) -> FrequencyDomain<'a> {
    FrequencyDomain {
        vehicle: config.vehicle_model(),
        psd: classes
            .iter()
            .map(|&c| config.road.spectrum_of(c))
            .collect(),
        harmonics: config.road.harmonics_used(roads),
        form: config.study.freq_sum,
        speeds: &config.speeds.values,
    }
}

/// The time-domain scenario of `goal`'s slots: the roads scaled to each slot's class.
fn slot_scenario(config: &Config, goal: &Goal, roads: Arc<RoadSet>) -> Result<Scenario> {
    Ok(Scenario {
        road_scale: goal
            .classes
            .iter()
            .map(|&c| config.road.amplitude_ratio(c))
            .collect(),
        ..config.scenario(goal.model, roads)?
    })
}

/// `--target-ci`: the time-domain run in rounds, each with twice the realisations of the one
/// before (the earlier roads kept: common random numbers), for the speeds whose 95 % interval of
/// k_s* is not yet within ±target % of k_s*, until every speed meets it or `max_roads` is
/// reached. Each speed reports the realisations it ended with and whether it met the target.
fn to_target(
    config: &Config,
    goal: &Goal,
    evaluator: &mut dyn Evaluator,
    observer: &mut dyn Observer,
) -> Result<ModelRun> {
    let start = Instant::now();
    let target = config.study.target_ci.unwrap_or(f64::INFINITY);
    let max_roads = config.study.max_roads;
    let mut done: Vec<Option<SpeedOptimum>> = vec![None; goal.speed_ids.len()];
    // Positions within the run's speeds (`goal.speed_ids`) still short of the target.
    let mut pending: Vec<usize> = (0..goal.speed_ids.len()).collect();
    let mut round = config.clone();
    let mut last: Option<ModelRun> = None;
    let mut trajectories = 0;
    let mut accuracy: Option<AccuracyCheck> = None;
    while !pending.is_empty() {
        round.speeds = config.speeds.subset(&pending)?;
        let roads = Arc::new(round.road.build()?);
        let sub = Goal {
            speed_ids: pending.iter().map(|&p| goal.speed_ids[p]).collect(),
            classes: pending.iter().map(|&p| goal.classes[p]).collect(),
            stage: Stage::Round,
            replay: Vec::new(),
            ..goal.clone()
        };
        let prepared = slot_scenario(&round, &sub, roads)?.chunked(TABLE_MEMORY)?;
        let run = optimise(
            &round,
            &sub,
            &mut TimeDomain::new(&mut *evaluator, &prepared),
            observer,
        )?;
        trajectories += run.trajectories;
        accuracy = AccuracyCheck::worst(accuracy, run.accuracy.clone());
        let final_round = round.road.realisations >= max_roads;
        let mut unmet = Vec::new();
        for (&p, s) in pending.iter().zip(&run.speeds) {
            let met = (s.stiffness().iter())
                .all(|&(ks, ci)| ci.is_some_and(|ci| stats::within(ci, ks, target)));
            if met || final_round {
                done[p] = Some(SpeedOptimum {
                    target_met: Some(met),
                    ..s.clone()
                });
            } else {
                unmet.push(p);
            }
        }
        pending = unmet;
        round.road.realisations = (2 * round.road.realisations).min(max_roads);
        last = Some(run);
    }
    let last = last.expect("at least one speed, so one round");
    let mut speeds: Vec<SpeedOptimum> = done.into_iter().flatten().collect();
    mark_resolved(&mut speeds);
    Ok(ModelRun {
        speeds,
        trajectories,
        accuracy,
        wall_s: start.elapsed().as_secs_f64(),
        ..last
    })
}

/// Marks each speed's optimum as resolved by its interval or not (see [`stats::resolved`]),
/// against the neighbouring speeds of its own road class (the slots are class-major); the half
/// car's where both k_f* and k_r* are. A speed where roads failed is not resolved: its means
/// and interval leave those roads out.
pub fn mark_resolved(speeds: &mut [SpeedOptimum]) {
    for class in speeds.chunk_by_mut(|a, b| a.class == b.class) {
        let stiffness: Vec<_> = class.iter().map(SpeedOptimum::stiffness).collect();
        let corners = stiffness.first().map_or(0, Vec::len);
        let per_corner: Vec<Vec<Option<bool>>> = (0..corners)
            .map(|c| {
                let ks: Vec<f64> = stiffness.iter().map(|s| s[c].0).collect();
                let ci: Vec<Option<[f64; 2]>> = stiffness.iter().map(|s| s[c].1).collect();
                stats::resolved(&ks, &ci)
            })
            .collect();
        for (i, s) in class.iter_mut().enumerate() {
            let failed = s.opt.failed + s.classic.failed > 0;
            let each: Option<Vec<bool>> = per_corner.iter().map(|r| r[i]).collect();
            s.resolved = each.map(|r| r.iter().all(|&r| r) && !failed);
        }
    }
}

/// What one run minimises and compares against.
#[derive(Clone)]
struct Goal {
    model: Model,
    objective: Objective,
    weights: Weights,
    /// N/m.
    ks_classic: f64,
    /// Index of each of the config's speed slots in the whole study's (seeds the GA of that
    /// slot and its bootstrap stream).
    speed_ids: Vec<usize>,
    /// The road class of each of the config's speed slots.
    classes: Vec<RoadClass>,
    /// What the optimisers' stage is ([`Stage::Search`] or a [`Stage::Round`]).
    stage: Stage,
    /// What the optimisers were told in earlier generations, replayed before searching (a
    /// resumed run).
    replay: Vec<Vec<Vec<Fitness>>>,
}

/// One search per speed over the whole design space, as configured (speed i seeds the GA with
/// seed + i).
fn searches(
    config: &Config,
    space: &[DesignGene],
    speed_ids: &[usize],
) -> Result<Vec<Search<dyn Minimizer>>> {
    let genes = genes(space);
    let search = &config.search;
    speed_ids
        .iter()
        .map(|&i| -> Result<Search<dyn Minimizer>> {
            let optimiser: Box<dyn Minimizer> = match search.optimizer {
                OptimizerKind::Ga => {
                    Box::new(Ga::seeded(&genes, &search.ga, search.seed + i as u64)?)
                }
                OptimizerKind::Brent => Box::new(Brent::new(&genes, &search.brent)?),
            };
            Ok(Search {
                optimiser,
                base: config.vehicle_design(Design::default().ks),
                space: space.to_vec(),
            })
        })
        .collect()
}

/// Half-width of the polish's bracket around the GA's best, as a fraction of the gene's width.
const POLISH_BRACKET: f64 = 0.02;

/// The GA's best design and fitness per speed, refined on the same roads: for each gene in turn,
/// one Brent search per speed (all speeds in one batch per step) in a bracket of
/// ±[`POLISH_BRACKET`] of the gene's width around the best, the other genes fixed, to the GA's
/// resolution. A result replaces the best only where its fitness is better (feasible and lower,
/// or less violating where the best is infeasible), so the polish never leaves the feasible
/// set. Returns the designs asked per speed.
fn polish(
    config: &Config,
    space: &[DesignGene],
    best: &mut [(VehicleDesign, Fitness)],
    bulk: &mut dyn BulkObjective,
    weights: &Weights,
    observer: &mut dyn Observer,
) -> Result<Vec<usize>> {
    let mut evaluations = vec![0; best.len()];
    for gene in space {
        let brent = BrentConfig {
            xtol: (config.search.ga.resolution > 0.0)
                .then_some(config.search.ga.resolution * (gene.high - gene.low)),
            ..config.search.brent.clone()
        };
        let mut executor = Executor {
            searches: best
                .iter()
                .map(|(design, _)| -> Result<Search<dyn Minimizer>> {
                    let bracket = gene.around(design.get(gene), POLISH_BRACKET)?;
                    Ok(Search {
                        optimiser: Box::new(Brent::new(&[bracket.gene()], &brent)?),
                        base: *design,
                        space: vec![bracket],
                    })
                })
                .collect::<Result<_>>()?,
        };
        observer.stage(
            Stage::Polish,
            &format!("polish of {}", gene.name()),
            Some(brent.max_iterations + 1),
        );
        let scoring = WeightedJ {
            weights: *weights,
            constraints: config.constraints,
        };
        executor.run(bulk, &scoring, observer)?;
        observer.done();
        for ((b, s), n) in best
            .iter_mut()
            .zip(&executor.searches)
            .zip(&mut evaluations)
        {
            let polished = s.best();
            if polished.1 < b.1 {
                *b = polished;
            }
            *n += s.optimiser.evaluations();
        }
    }
    Ok(evaluations)
}

/// The most generations (or iterations) a run can take.
fn generation_limit(config: &Config) -> usize {
    match config.search.optimizer {
        OptimizerKind::Ga => config.search.ga.generations + 1,
        OptimizerKind::Brent => config.search.brent.max_iterations + 1,
    }
}

fn optimise(
    config: &Config,
    goal: &Goal,
    bulk: &mut dyn BulkObjective,
    observer: &mut dyn Observer,
) -> Result<ModelRun> {
    let start = Instant::now();
    let label = format!("{} {}", goal.model.name(), goal.objective.name());
    let speeds = &config.speeds.values;
    let space = config.genes(goal.model)?;
    let mut executor = Executor {
        searches: searches(config, &space, &goal.speed_ids)?,
    };
    executor.replay(&goal.replay)?;
    bulk.replayed(goal.replay.iter().flatten().map(Vec::len).sum());
    observer.stage(goal.stage, &label, Some(generation_limit(config)));
    let scoring = WeightedJ {
        weights: goal.weights,
        constraints: config.constraints,
    };
    executor.run(bulk, &scoring, observer)?;
    observer.done();
    let mut best: Vec<(VehicleDesign, Fitness)> =
        executor.searches.iter().map(Search::best).collect();
    let polish_evaluations = match config.search.polish {
        true if config.search.optimizer == OptimizerKind::Ga => {
            polish(config, &space, &mut best, bulk, &goal.weights, observer)?
        }
        _ => vec![0; speeds.len()],
    };

    // The optimum and the classic design of each speed, on the same roads.
    let optima: Vec<VehicleDesign> = best.iter().map(|b| b.0).collect();
    let classic = config.vehicle_design(goal.ks_classic);
    let pairs: Vec<StudyItem> = (0..speeds.len())
        .flat_map(|speed| [optima[speed], classic].map(|design| Item { design, speed }))
        .collect();
    let scores = bulk.evaluate(&pairs, &goal.weights, MetricSet::All)?;
    for (item, summary) in pairs.iter().zip(&scores.summaries) {
        let v = speeds[item.speed];
        summary.require(|| {
            format!(
                "{} at {v} m/s ({label})",
                describe_vehicle(goal.model, &item.design)
            )
        })?;
    }
    let method = bulk.method();
    let time_domain = method == Method::Time;
    let intervals = if time_domain && config.search.genome == Genome::Stiffness {
        observer.stage(Stage::Bootstrap, &format!("{label}: bootstrap scan"), None);
        let ci = bootstrap(config, &space, &goal.weights, &goal.speed_ids, bulk)?;
        observer.done();
        ci
    } else {
        vec![None; speeds.len()]
    };
    let ride_frequencies = |design: &VehicleDesign| match (&config.vehicle_model(), design) {
        (Vehicle::HalfCar(car), VehicleDesign::HalfCar(d)) => Some(car.ride_frequencies(d)),
        _ => None,
    };
    let per_road_j = |i: usize| -> Vec<Option<f64>> {
        scores.per_road.as_ref().map_or(Vec::new(), |p| {
            p.item(i)
                .iter()
                .map(|m| (!m.failed).then(|| goal.weights.of(m)))
                .collect()
        })
    };
    let mut out: Vec<SpeedOptimum> = (0..speeds.len())
        .map(|s| {
            let (opt, cl) = (
                scores.summaries[2 * s].clone(),
                scores.summaries[2 * s + 1].clone(),
            );
            let o = &executor.searches[s].optimiser;
            let feasibility = config.constraints.assess(&opt, method);
            SpeedOptimum {
                speed: speeds[s],
                class: (!config.study.classes.is_empty()).then_some(goal.classes[s]),
                optimum: optima[s],
                improvement_pct: stats::improvement_pct(cl.j, opt.j),
                improvement_stderr_pct: scores.per_road.as_ref().and_then(|p| {
                    goal.weights
                        .paired_gain_stderr(p.item(2 * s), p.item(2 * s + 1))
                }),
                opt,
                opt_j_per_road: per_road_j(2 * s),
                ks_classic: goal.ks_classic,
                classic: cl,
                classic_j_per_road: per_road_j(2 * s + 1),
                ks_ci: intervals[s].and_then(|c| c.corner().map(|c| c.ci)),
                ks_scan: intervals[s].and_then(|c| c.corner().map(|c| c.scan)),
                axle_ks_ci: intervals[s].and_then(|c| c.axles().map(|c| c.ci)),
                axle_ks_scan: intervals[s].and_then(|c| c.axles().map(|c| c.scan)),
                ride_frequencies_hz: ride_frequencies(&optima[s]),
                resolved: None,
                realisations: scores.per_road.as_ref().map_or(0, |p| p.roads),
                target_met: None,
                feasibility,
                evaluations: o.evaluations() + polish_evaluations[s],
                generations: o.generation(),
                history: o.history().to_vec(),
            }
        })
        .collect();
    mark_resolved(&mut out);
    let at_optima: Vec<StudyItem> = (0..speeds.len())
        .map(|speed| Item {
            design: optima[speed],
            speed,
        })
        .collect();
    let accuracy = if time_domain {
        observer.stage(
            Stage::HalfStepCheck,
            &format!("{label}: half-step check"),
            None,
        );
        let check = bulk.half_step_check(&at_optima)?;
        observer.done();
        check
    } else {
        None
    };
    Ok(ModelRun {
        model: goal.model,
        law: config.law_of(goal.model)?,
        objective: goal.objective,
        weights: goal.weights,
        method: bulk.method(),
        genes: space,
        speeds: out,
        constraints: config.constraints,
        trajectories: bulk.trajectories(),
        accuracy,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// A speed's bootstrap interval of the optimal stiffness: the quarter car's k_s, or the half
/// car's k_f and k_r.
#[derive(Clone, Copy, Debug)]
enum StiffnessInterval {
    Corner(Interval),
    Axles(stats::GridInterval),
}

impl StiffnessInterval {
    fn corner(self) -> Option<Interval> {
        match self {
            StiffnessInterval::Corner(i) => Some(i),
            StiffnessInterval::Axles(_) => None,
        }
    }

    fn axles(self) -> Option<stats::GridInterval> {
        match self {
            StiffnessInterval::Axles(i) => Some(i),
            StiffnessInterval::Corner(_) => None,
        }
    }
}

/// Per speed: the bootstrap interval of the optimal stiffness, from one scan of J per road:
/// of k_s (log-spaced in the gene's bounds), or of the half car's grid over k_f × k_r (the
/// stiffness genome's two genes, each as many points).
fn bootstrap(
    config: &Config,
    space: &[DesignGene],
    weights: &Weights,
    speed_ids: &[usize],
    bulk: &mut dyn BulkObjective,
) -> Result<Vec<Option<StiffnessInterval>>> {
    let speeds = config.speeds.values.len();
    let scan = |g: &DesignGene| stats::log_scan(g.low, g.high, config.search.scan_points);
    let axes: Vec<Vec<f64>> = space.iter().map(scan).collect();
    let base = config.vehicle_design(Design::default().ks);
    let points: Vec<VehicleDesign> =
        axes.iter()
            .zip(space)
            .fold(vec![base], |designs, (axis, g)| {
                (designs.iter())
                    .flat_map(|d| axis.iter().map(move |&k| d.with(g, k)))
                    .collect()
            });
    let items: Vec<StudyItem> = (0..speeds)
        .flat_map(|speed| points.iter().map(move |&design| Item { design, speed }))
        .collect();
    let set = MetricSet::read_by(weights);
    let Some(per_road) = bulk.evaluate(&items, weights, set)?.per_road else {
        return Ok(vec![None; speeds]);
    };
    Ok((0..speeds)
        .map(|s| {
            let j = scan_table(&per_road, s * points.len(), points.len(), weights);
            // One random stream per speed of the study: an interval does not depend on which
            // speeds ran beside it (a shard, a round).
            let mut rng = ChaCha8Rng::seed_from_u64(config.search.seed ^ 0x5eed_b007);
            rng.set_stream(speed_ids[s] as u64);
            let resamples = config.search.bootstrap;
            match axes.as_slice() {
                [ks] => {
                    stats::bootstrap(ks, &j, resamples, &mut rng).map(StiffnessInterval::Corner)
                }
                [kf, kr] => stats::bootstrap_grid(kf, kr, &j, resamples, &mut rng)
                    .map(StiffnessInterval::Axles),
                _ => None,
            }
        })
        .collect())
}

/// `j[k][r]`: J of scan point k on road r for the `n` items from `first`; a failed road makes
/// that point +inf.
pub(crate) fn scan_table(
    per_road: &PerRoad,
    first: usize,
    n: usize,
    weights: &Weights,
) -> Vec<Vec<f64>> {
    (first..first + n)
        .map(|i| {
            per_road
                .item(i)
                .iter()
                .map(|m| {
                    if m.failed {
                        f64::INFINITY
                    } else {
                        weights.of(m)
                    }
                })
                .collect()
        })
        .collect()
}
