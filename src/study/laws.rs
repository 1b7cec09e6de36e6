//! Control laws compared on the same roads (`--control passive,skyhook,hybrid`): one study per
//! law ([`run_study`] with that law's genome, `stiffness-control`), all on the same road
//! realisations with the same GA seeds (common random numbers), against the best passive design
//! (the passive law, its voltage a gene: the baseline, added where not listed). Per speed and law:
//! the optimum, the 95 % bootstrap interval of every optimum gene, and the gain over the best
//! passive design with its paired standard error over the roads.

use super::executor::{Observer, Stage};
use super::journal::Journal;
use super::objective::{BulkObjective, StudyItem, TimeDomain};
use super::results::ModelRun;
use super::weighted::{run_study, scan_table};
use crate::batch::{Item, MetricSet, Scenario, TABLE_MEMORY};
use crate::config::{laws_text, Config, Genome, Models, Objectives};
use crate::error::{Error, Result};
use crate::eval::Evaluator;
use crate::model::objective::Summary;
use crate::model::space::DesignGene;
use crate::model::{ControlLaw, Design, Model, Objective, Parameter, RoadSet, VehicleKind};
use crate::stats::{self, log_scan};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Seconds of road the force–velocity loop shows (the last of the run).
pub const LOOP_WINDOW: f64 = 2.0;

/// The 95 % bootstrap interval of one optimum gene.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GeneInterval {
    pub parameter: Parameter,
    /// In the gene's unit; None with fewer than two roads or no resamples.
    pub ci: Option<[f64; 2]>,
}

/// The best design of one law at one speed, against the best passive design there.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LawOptimum {
    pub law: ControlLaw,
    pub objective: Objective,
    /// m/s.
    pub speed: f64,
    pub optimum: Design,
    /// Every gene the law optimised, in genome order.
    pub genes: Vec<GeneInterval>,
    pub opt: Summary,
    /// (J_passive − J_law) / J_passive, % (0 for the passive law itself).
    #[serde(deserialize_with = "crate::serde_float::nan_if_null")]
    pub gain_pct: f64,
    /// Standard error of the gain, %, from the per-road differences of the two optima on the
    /// same roads; None with one road or a failed road.
    pub gain_stderr_pct: Option<f64>,
}

/// One damper's force against its stroke velocity along the road.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceLoop {
    pub law: ControlLaw,
    pub design: Design,
    /// ẋ = ż_s − ż_u at each node, m/s.
    pub stroke_velocity: Vec<f64>,
    /// The damper force F at each node, N (m_s z̈_s = −(k_s x + F)).
    pub force: Vec<f64>,
}

/// The force–velocity loops of the best law's optimum and of the best passive design, on one
/// road at one speed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceVelocity {
    /// m/s.
    pub speed: f64,
    /// The road realisation.
    pub road: usize,
    /// The loops cover the run's last `window` seconds, s.
    pub window: f64,
    /// The best passive design, then the best other law's optimum.
    pub loops: Vec<ForceLoop>,
}

/// What a comparison of laws concludes (results.json's `laws`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LawResults {
    /// Per law, objective and speed, in the order of the study's runs.
    pub optima: Vec<LawOptimum>,
    pub force_velocity: Option<ForceVelocity>,
}

/// What a comparison of laws produced.
#[derive(Clone, Debug)]
pub struct LawStudy {
    /// Every law's runs, law by law (the passive baseline first).
    pub runs: Vec<ModelRun>,
    pub results: LawResults,
    /// What the comparison says about itself (the baseline added).
    pub notes: Vec<String>,
}

/// The laws a configuration compares, the passive baseline first; empty where it names fewer
/// than two (a single-law study).
pub fn compared(config: &Config) -> Vec<ControlLaw> {
    if config.control.len() < 2 {
        return Vec::new();
    }
    std::iter::once(ControlLaw::Passive)
        .chain(
            config
                .control
                .iter()
                .copied()
                .filter(|&l| l != ControlLaw::Passive),
        )
        .collect()
}

/// Refuses what a comparison of laws cannot do; Ok for a single-law study.
pub fn check(config: &Config) -> Result<()> {
    if config.control.len() < 2 {
        return Ok(());
    }
    let laws = laws_text::names(&config.control);
    let refuse = |what: &str| Err(Error::invalid("control", &laws, what));
    if config.study.models != Models::Mr {
        return refuse("several laws need --model mr: the linear model has no damper to control");
    }
    if config.study.objective == Objectives::Pareto {
        return refuse("several laws cannot be compared on Pareto fronts: use a weighted objective (mixed, comfort, tyre, all, --weights)");
    }
    if config.search.genome == Genome::StiffnessDamping {
        return refuse("several laws optimise each law's genome (stiffness-control): drop --genome stiffness-damping");
    }
    if config.classes().len() > 1 {
        return refuse("several laws run on one road class: give one --class");
    }
    if config.study.shard.is_some() {
        return refuse("a comparison of laws does not run in shards: drop --shard");
    }
    if config.vehicle_kind == VehicleKind::HalfCar {
        return refuse(
            "a comparison of laws runs on the quarter car: one --control LAW runs the half car",
        );
    }
    if config.study.target_ci.is_some() {
        return refuse(
            "--target-ci needs the stiffness genome's k_s interval: give --roads instead",
        );
    }
    Ok(())
}

/// Runs every law of `config` (see [`compared`]) on `roads`, continuing from `journal` (its
/// runs are law by law), then the gene intervals, the gains and the force–velocity loops.
pub fn run_laws(
    config: &Config,
    roads: Arc<RoadSet>,
    evaluator: &mut dyn Evaluator,
    observer: &mut dyn Observer,
    journal: &Journal,
) -> Result<LawStudy> {
    check(config)?;
    let laws = compared(config);
    let per_law = config.study.objectives(&config.weights).len();
    let mut runs = Vec::new();
    let mut optima = Vec::new();
    for (i, &law) in laws.iter().enumerate() {
        let one = config.with_law(law);
        let done = run_study(
            &one,
            roads.clone(),
            evaluator,
            observer,
            &law_journal(journal, i, per_law),
        )?;
        for (k, run) in done.iter().enumerate() {
            let intervals = gene_intervals(&one, roads.clone(), run, evaluator, observer)?;
            let passive = runs.get(k).unwrap_or(run);
            optima.extend(law_optima(law, run, passive, intervals)?);
        }
        runs.extend(done);
    }
    let mut notes = Vec::new();
    if !config.control.contains(&ControlLaw::Passive) {
        notes.push("the passive law (its voltage a gene) is the baseline of the gains: added to the laws compared".to_string());
    }
    notes.push(format!(
        "each law optimises its genome (k_s and its gains, stiffness-control) on the same {} road realisations; the gain over the best passive design has its paired standard error over those roads",
        roads.len()
    ));
    let force_velocity = force_velocity(config, roads, &runs, &optima)?;
    Ok(LawStudy {
        runs,
        results: LawResults {
            optima,
            force_velocity,
        },
        notes,
    })
}

/// The part of `journal` that law `i` (of `per_law` runs each) has done.
fn law_journal(journal: &Journal, i: usize, per_law: usize) -> Journal {
    let done = journal.runs.len();
    let (first, end) = ((i * per_law).min(done), ((i + 1) * per_law).min(done));
    Journal {
        runs: journal.runs[first..end].to_vec(),
        // The generations recorded belong to the run in progress, the one after the last done.
        told: match (i * per_law..(i + 1) * per_law).contains(&done) {
            true => journal.told.clone(),
            false => Vec::new(),
        },
        ..Journal::default()
    }
}

/// Per speed of `run` (law `law`): its optimum against `passive`'s (the same objective's run of
/// the passive law, on the same roads).
fn law_optima(
    law: ControlLaw,
    run: &ModelRun,
    passive: &ModelRun,
    intervals: Vec<Vec<GeneInterval>>,
) -> Result<Vec<LawOptimum>> {
    run.speeds
        .iter()
        .zip(&passive.speeds)
        .zip(intervals)
        .map(|((s, p), genes)| {
            Ok(LawOptimum {
                law,
                objective: run.objective,
                speed: s.speed,
                optimum: *s.optimum.quarter_car().ok_or_else(|| {
                    Error::invalid(
                        "vehicle",
                        "half-car",
                        "a comparison of laws runs on the quarter car",
                    )
                })?,
                genes,
                opt: s.opt.clone(),
                gain_pct: stats::improvement_pct(p.opt.j, s.opt.j),
                gain_stderr_pct: stats::paired_gain_stderr_j(&p.opt_j_per_road, &s.opt_j_per_road),
            })
        })
        .collect()
}

/// The smallest value a scale-like gene's scan reaches, as a fraction of its upper bound: the
/// voltage and the control gain span 0 to their bound, and their optima sit near 0 (the best
/// passive voltage about 0.01 V of 2.25 V, the hybrid gain about 1.5 V s/m of 500), which an
/// even scan of their bounds could not resolve.
const SCALE_SCAN_FLOOR: f64 = 1e-4;

/// Whether a gene is scanned log-spaced: k_s as the study's bootstrap scans it, and the
/// scale-like gains (voltage, control gain) from [`SCALE_SCAN_FLOOR`] of their bound; the
/// blend, a fraction, evenly.
fn log_spaced(gene: &DesignGene) -> bool {
    gene.parameter != Parameter::Blend
}

/// Where a gene is scanned (see [`log_spaced`]).
fn scan(gene: &DesignGene, points: usize) -> Vec<f64> {
    if log_spaced(gene) {
        log_scan(
            gene.low.max(SCALE_SCAN_FLOOR * gene.high),
            gene.high,
            points,
        )
    } else {
        (0..points)
            .map(|i| gene.low + (gene.high - gene.low) * i as f64 / (points - 1) as f64)
            .collect()
    }
}

/// The scan as [`stats::bootstrap`] reads it, and back: it refines the best point by a
/// parabola in the log of its abscissa, so an evenly spaced gene enters as e^t,
/// t = (x − low) / (high − low) (the parabola is then one in x).
fn to_axis(gene: &DesignGene, x: f64) -> f64 {
    if log_spaced(gene) {
        x
    } else {
        ((x - gene.low) / (gene.high - gene.low)).exp()
    }
}

fn from_axis(gene: &DesignGene, a: f64) -> f64 {
    if log_spaced(gene) {
        a
    } else {
        gene.low + a.ln() * (gene.high - gene.low)
    }
}

/// Per speed of `run` and gene: the 95 % bootstrap interval of the optimum gene, from one scan
/// of the gene over its bounds per road with the other genes at the optimum (the study's k_s
/// bootstrap, [`stats::bootstrap`], for every gene).
fn gene_intervals(
    config: &Config,
    roads: Arc<RoadSet>,
    run: &ModelRun,
    evaluator: &mut dyn Evaluator,
    observer: &mut dyn Observer,
) -> Result<Vec<Vec<GeneInterval>>> {
    let points = config.search.scan_points;
    let scans: Vec<Vec<f64>> = run.genes.iter().map(|g| scan(g, points)).collect();
    let items: Vec<StudyItem> = run
        .speeds
        .iter()
        .enumerate()
        .flat_map(|(speed, s)| {
            run.genes.iter().zip(&scans).flat_map(move |(g, xs)| {
                xs.iter().map(move |&x| Item {
                    design: s.optimum.with(g, x),
                    speed,
                })
            })
        })
        .collect();
    observer.stage(
        Stage::Bootstrap,
        &format!("{}: gene scans", run.label()),
        None,
    );
    let prepared = law_scenario(config, roads)?.chunked(TABLE_MEMORY)?;
    let per_road = TimeDomain::new(evaluator, &prepared)
        .evaluate(&items, &run.weights, MetricSet::read_by(&run.weights))?
        .per_road;
    observer.done();
    let genes = run.genes.len();
    Ok((0..run.speeds.len())
        .map(|s| {
            run.genes
                .iter()
                .enumerate()
                .map(|(g, gene)| {
                    let ci = per_road.as_ref().and_then(|p| {
                        let j = scan_table(p, (s * genes + g) * points, points, &run.weights);
                        let axis: Vec<f64> = scans[g].iter().map(|&x| to_axis(gene, x)).collect();
                        // One stream per speed and gene: an interval does not depend on what
                        // ran beside it.
                        let mut rng = ChaCha8Rng::seed_from_u64(config.search.seed ^ 0x1a55_b007);
                        rng.set_stream((s * genes + g) as u64);
                        stats::bootstrap(&axis, &j, config.search.bootstrap, &mut rng)
                            .map(|i| i.ci.map(|a| from_axis(gene, a)))
                    });
                    GeneInterval {
                        parameter: gene.parameter,
                        ci,
                    }
                })
                .collect()
        })
        .collect())
}

/// The MR scenario of a single-law `config` on `roads`, scaled to its one road class.
pub fn law_scenario(config: &Config, roads: Arc<RoadSet>) -> Result<Scenario> {
    let scale = config.road.amplitude_ratio(config.classes()[0]);
    Ok(Scenario {
        road_scale: vec![scale; config.speeds.values.len()],
        ..config.scenario(Model::Mr, roads)?
    })
}

/// The loops at the middle speed on road 0, first objective: the best passive design and the
/// optimum of the best other law there (lowest J*). None without speeds.
fn force_velocity(
    config: &Config,
    roads: Arc<RoadSet>,
    runs: &[ModelRun],
    optima: &[LawOptimum],
) -> Result<Option<ForceVelocity>> {
    let speeds = &config.speeds.values;
    let Some(&speed) = speeds.get(speeds.len() / 2) else {
        return Ok(None);
    };
    let objective = runs.first().map(|r| r.objective);
    let at = |law: ControlLaw| {
        optima
            .iter()
            .find(|o| o.law == law && o.speed == speed && Some(o.objective) == objective)
    };
    let best_other = optima
        .iter()
        .filter(|o| {
            o.law != ControlLaw::Passive && o.speed == speed && Some(o.objective) == objective
        })
        .min_by(|a, b| a.opt.j.total_cmp(&b.opt.j));
    let (Some(passive), Some(other)) = (at(ControlLaw::Passive), best_other) else {
        return Ok(None);
    };
    let slot = speeds.len() / 2;
    let loops = [passive, other]
        .into_iter()
        .map(|o| -> Result<ForceLoop> {
            let one = config.with_speeds(&[slot])?.with_law(o.law);
            let nodes = law_scenario(&one, roads.clone())?.trace(&o.optimum, 0, 0, LOOP_WINDOW)?;
            Ok(ForceLoop {
                law: o.law,
                design: o.optimum,
                stroke_velocity: nodes.iter().map(|n| n.stroke_velocity()).collect(),
                force: nodes.iter().map(|n| n.force).collect(),
            })
        })
        .collect::<Result<_>>()?;
    Ok(Some(ForceVelocity {
        speed,
        road: 0,
        window: LOOP_WINDOW,
        loops,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gains' scans resolve optima near 0: the hybrid gain's about 1.5 V s/m of bounds
    /// [0, 500] lies between scan points less than 30 % apart (an even 41-point scan puts its
    /// first point after 0 at 12.5 V s/m); the blend, a fraction, is scanned evenly; every scan
    /// stays within the bounds and maps to the bootstrap's axis and back.
    #[test]
    fn gain_scans_resolve_optima_near_zero() {
        let gain = DesignGene::new(Parameter::ControlGain, [0.0, 500.0]).unwrap();
        let xs = scan(&gain, 41);
        assert!(xs[0] > 0.0 && xs[0] <= 0.1 && *xs.last().unwrap() == 500.0);
        let above = xs.iter().position(|&x| x > 1.5).unwrap();
        assert!(
            xs[above] / xs[above - 1] < 1.3,
            "{:?}",
            &xs[above - 1..=above]
        );
        let blend = DesignGene::new(Parameter::Blend, [0.0, 1.0]).unwrap();
        let bs = scan(&blend, 41);
        assert_eq!((bs[0], bs[40]), (0.0, 1.0));
        assert!((bs[1] - 0.025).abs() < 1e-15);
        for (g, scan) in [(&gain, &xs), (&blend, &bs)] {
            for &x in scan.iter() {
                assert!(x >= g.low && x <= g.high);
                let back = from_axis(g, to_axis(g, x));
                assert!((back - x).abs() <= 1e-12 * g.high, "{x} -> {back}");
            }
        }
    }
}
