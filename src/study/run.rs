//! The study: for every speed, the suspension parameters that minimise J, for each model and
//! objective, against the classic values, with a confidence interval of the optimum.
//!
//! One optimiser per speed, all in lockstep: each generation's asks of every speed form ONE
//! batch for the evaluator (population × speeds × realisations). The same realisations serve
//! every candidate for the whole run (common random numbers).

use super::single::{check_accuracy, frequency_domain_summary, AccuracyCheck};
use crate::batch::{Item, Prepared};
use crate::config::{Config, Genome, LinearMethod};
use crate::error::Result;
use crate::eval::Evaluator;
use crate::model::objective::Summary;
use crate::model::road::Harmonics;
use crate::model::{Design, Metrics, Model, RoadPsd, RoadSet, Weights};
use crate::optim::{AskTell, Brent, Ga, Gene, GenerationRecord, OptimizerKind};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// The optimum at one speed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpeedOptimum {
    /// m/s.
    pub speed: f64,
    /// The optimal design (genes not optimised keep their defaults).
    pub optimum: Design,
    pub opt: Summary,
    /// The classic stiffness (N/m) and its result on the same roads.
    pub ks_classic: f64,
    pub classic: Summary,
    /// (J_classic - J_opt) / J_classic, %.
    pub improvement_pct: f64,
    /// Standard error of the improvement, %, from the paired per-road differences (both designs
    /// drive the same roads, so this is far smaller than the standard errors of the two Js).
    pub improvement_stderr_pct: Option<f64>,
    /// 95 % bootstrap interval of the optimal k_s over the realisations, N/m (time domain,
    /// stiffness genome).
    pub ks_ci: Option<[f64; 2]>,
    /// Optimum of the bootstrap's scan of the full mean (a check on the optimiser), N/m.
    pub ks_scan: Option<f64>,
    /// Whether the interval is narrower than the change of the optimum to the neighbouring
    /// speeds (None without an interval or with one speed).
    pub resolved: Option<bool>,
    /// Designs whose cost the optimiser asked for at this speed.
    pub evaluations: usize,
    pub generations: usize,
    pub history: Vec<GenerationRecord>,
}

/// One model under one objective.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelRun {
    pub model: Model,
    pub objective: String,
    pub weights: Weights,
    /// "time" or "freq".
    pub method: String,
    pub genes: Vec<Gene>,
    pub speeds: Vec<SpeedOptimum>,
    /// Trajectories integrated (time domain), including the bootstrap scan and the check.
    pub trajectories: u64,
    /// The optima re-run at half the step (time domain): the estimated integration error.
    pub accuracy: Option<AccuracyCheck>,
    pub wall_s: f64,
}

/// How J of a batch of items is computed.
enum Domain<'a> {
    Time {
        evaluator: &'a mut dyn Evaluator,
        prepared: &'a Prepared,
    },
    Freq {
        config: &'a Config,
        psd: RoadPsd,
        harmonics: Harmonics,
    },
}

impl Domain<'_> {
    /// The optima re-run at half the step (time domain only).
    fn accuracy(&mut self, items: &[Item]) -> Result<Option<AccuracyCheck>> {
        match self {
            Domain::Time {
                evaluator,
                prepared,
            } => Ok(Some(check_accuracy(
                &mut **evaluator,
                prepared,
                items,
                items.len(),
            )?)),
            Domain::Freq { .. } => Ok(None),
        }
    }

    fn name(&self) -> &'static str {
        match self {
            Domain::Time { .. } => "time",
            Domain::Freq { .. } => "freq",
        }
    }

    /// Per-realisation metrics (time domain), indexed item * roads + road.
    fn metrics(&mut self, items: &[Item]) -> Result<Option<Vec<Metrics>>> {
        match self {
            Domain::Time {
                evaluator,
                prepared,
            } => Ok(Some(evaluator.evaluate(prepared, items)?)),
            Domain::Freq { .. } => Ok(None),
        }
    }

    fn summaries(
        &mut self,
        items: &[Item],
        weights: &Weights,
        speeds: &[f64],
    ) -> Result<(Vec<Summary>, Option<Vec<Metrics>>)> {
        match self.metrics(items)? {
            Some(m) => {
                let roads = m.len() / items.len().max(1);
                let summaries = m
                    .chunks(roads.max(1))
                    .map(|c| Summary::of(c, weights))
                    .collect();
                Ok((summaries, Some(m)))
            }
            None => {
                let Domain::Freq {
                    config,
                    psd,
                    harmonics,
                } = self
                else {
                    unreachable!("metrics() returns None only in the frequency domain")
                };
                let form = config.study.freq_sum;
                Ok((
                    items
                        .iter()
                        .map(|it| {
                            frequency_domain_summary(
                                &config.vehicle,
                                &it.design,
                                psd,
                                harmonics,
                                speeds[it.speed],
                                form,
                                weights,
                            )
                        })
                        .collect(),
                    None,
                ))
            }
        }
    }
}

/// The optimiser's cost: J, or +inf if any realisation failed (J over a subset of the roads
/// would not compare with the others').
fn cost(s: &Summary) -> f64 {
    if s.failed > 0 {
        f64::INFINITY
    } else {
        s.j
    }
}

/// The slot of gene `name` in a design.
fn gene_slot<'a>(d: &'a mut Design, name: &str) -> &'a mut f64 {
    match name {
        "ks" => &mut d.ks,
        "c" => &mut d.damping,
        "damper_scale" => &mut d.damper_scale,
        other => unreachable!("unknown gene {other}"),
    }
}

/// The value of gene `name` in a design.
pub fn gene_value(d: &Design, name: &str) -> f64 {
    let mut copy = *d;
    *gene_slot(&mut copy, name)
}

/// The design of genome `x`; genes not in the genome keep their values in `base`.
pub fn design_of(base: Design, genes: &[Gene], x: &[f64]) -> Design {
    let mut d = base;
    for (g, &v) in genes.iter().zip(x) {
        *gene_slot(&mut d, &g.name) = v;
    }
    d
}

/// Progress on stderr: one line, rewritten.
pub trait Progress {
    fn generation(&mut self, label: &str, generation: usize, limit: usize, best: &[f64]);
    fn done(&mut self);
}

/// No progress output.
pub struct Quiet;

impl Progress for Quiet {
    fn generation(&mut self, _: &str, _: usize, _: usize, _: &[f64]) {}
    fn done(&mut self) {}
}

/// Progress lines on a terminal, with an ETA from the elapsed time per generation.
pub struct Terminal {
    start: Instant,
}

impl Terminal {
    pub fn new() -> Self {
        Terminal {
            start: Instant::now(),
        }
    }
}

impl Default for Terminal {
    fn default() -> Self {
        Self::new()
    }
}

impl Progress for Terminal {
    fn generation(&mut self, label: &str, generation: usize, limit: usize, best: &[f64]) {
        let elapsed = self.start.elapsed().as_secs_f64();
        let eta = elapsed / generation.max(1) as f64 * limit.saturating_sub(generation) as f64;
        let lo = best.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = best.iter().copied().fold(0.0, f64::max);
        eprint!(
            "\r\x1b[K[{label}] generation {generation}/{limit}, best J over speeds {lo:.2}..{hi:.2} N, ETA {eta:.0} s"
        );
    }
    fn done(&mut self) {
        eprintln!();
        self.start = Instant::now();
    }
}

/// Runs every model and objective of `config` on `roads` (shared by all of them).
pub fn run_study(
    config: &Config,
    roads: Arc<RoadSet>,
    evaluator: &mut dyn Evaluator,
    progress: &mut dyn Progress,
) -> Result<Vec<ModelRun>> {
    let mut runs = Vec::new();
    for model in config.study.models.list() {
        let time_domain = model == Model::Mr || config.study.linear_method == LinearMethod::Time;
        let prepared = if time_domain {
            Some(config.scenario(model, roads.clone())?.prepare()?)
        } else {
            None
        };
        for (name, weights, classic) in config.study.objectives(&config.weights) {
            let mut domain = match &prepared {
                Some(p) => Domain::Time {
                    evaluator: &mut *evaluator,
                    prepared: p,
                },
                None => Domain::Freq {
                    config,
                    psd: config.road.spectrum(),
                    harmonics: config.road.harmonics_used(&roads),
                },
            };
            let label = format!("{} {name}", model.name());
            runs.push(optimise(
                config,
                model,
                name,
                weights,
                classic,
                &mut domain,
                &label,
                progress,
            )?);
        }
    }
    Ok(runs)
}

#[allow(clippy::too_many_arguments)]
fn optimise(
    config: &Config,
    model: Model,
    objective: &str,
    weights: Weights,
    ks_classic: f64,
    domain: &mut Domain,
    label: &str,
    progress: &mut dyn Progress,
) -> Result<ModelRun> {
    let start = Instant::now();
    let speeds = &config.speeds.values;
    let genes = config.search.genes(model)?;
    let base = config.vehicle.design(Design::default().ks);
    let mut opts: Vec<Box<dyn AskTell>> = (0..speeds.len())
        .map(|i| -> Result<Box<dyn AskTell>> {
            Ok(match config.search.optimizer {
                OptimizerKind::Ga => Box::new(Ga::seeded(
                    &genes,
                    &config.search.ga,
                    config.search.seed + i as u64,
                )?),
                OptimizerKind::Brent => Box::new(Brent::new(&genes, &config.search.brent)?),
            })
        })
        .collect::<Result<_>>()?;
    let mut trajectories = 0;
    let limit = match config.search.optimizer {
        OptimizerKind::Ga => config.search.ga.generations + 1,
        OptimizerKind::Brent => config.search.brent.max_iterations + 1,
    };
    while opts.iter().any(|o| !o.is_done()) {
        // Every speed's asks in one batch.
        let asks: Vec<Vec<Vec<f64>>> = opts
            .iter_mut()
            .map(|o| if o.is_done() { Vec::new() } else { o.ask() })
            .collect();
        let items: Vec<Item> = asks
            .iter()
            .enumerate()
            .flat_map(|(speed, a)| a.iter().map(move |x| (speed, x)))
            .map(|(speed, x)| Item {
                design: design_of(base, &genes, x),
                speed,
            })
            .collect();
        let (summaries, metrics) = if items.is_empty() {
            (Vec::new(), None)
        } else {
            domain.summaries(&items, &weights, speeds)?
        };
        trajectories += metrics.map_or(0, |m| m.len() as u64);
        let mut k = 0;
        for (o, a) in opts.iter_mut().zip(&asks) {
            if o.is_done() {
                continue;
            }
            let costs: Vec<f64> = summaries[k..k + a.len()].iter().map(cost).collect();
            k += a.len();
            o.tell(&costs)?;
        }
        let best: Vec<f64> = opts.iter().map(|o| o.best().1).collect();
        let generation = opts.iter().map(|o| o.generation()).max().unwrap_or(0);
        progress.generation(label, generation, limit, &best);
    }
    progress.done();

    // The optimum and the classic value of each speed, on the same roads.
    let optima: Vec<Design> = opts
        .iter()
        .map(|o| design_of(base, &genes, &o.best().0))
        .collect();
    let classic = config.vehicle.design(ks_classic);
    let items: Vec<Item> = (0..speeds.len())
        .flat_map(|speed| {
            [
                Item {
                    design: optima[speed],
                    speed,
                },
                Item {
                    design: classic,
                    speed,
                },
            ]
        })
        .collect();
    let (summaries, metrics) = domain.summaries(&items, &weights, speeds)?;
    let gain_se = paired_gain_stderr(metrics.as_deref(), speeds.len(), &weights);
    trajectories += metrics.map_or(0, |m| m.len() as u64);
    let ci = if config.search.genome == Genome::Stiffness {
        bootstrap(config, &genes[0], &weights, domain, &mut trajectories)?
    } else {
        vec![None; speeds.len()]
    };
    let mut out: Vec<SpeedOptimum> = (0..speeds.len())
        .map(|s| {
            let (opt, cl) = (summaries[2 * s].clone(), summaries[2 * s + 1].clone());
            SpeedOptimum {
                speed: speeds[s],
                optimum: optima[s],
                improvement_pct: (cl.j - opt.j) / cl.j * 100.0,
                improvement_stderr_pct: gain_se[s],
                opt,
                ks_classic,
                classic: cl,
                ks_ci: ci[s].map(|c| c.ci),
                ks_scan: ci[s].map(|c| c.scan),
                resolved: None,
                evaluations: opts[s].evaluations(),
                generations: opts[s].generation(),
                history: opts[s].history().to_vec(),
            }
        })
        .collect();
    mark_resolved(&mut out);
    let at_optima: Vec<Item> = (0..speeds.len())
        .map(|speed| Item {
            design: optima[speed],
            speed,
        })
        .collect();
    let accuracy = domain.accuracy(&at_optima)?;
    trajectories += accuracy.as_ref().map_or(0, |a| 2 * a.trajectories as u64);
    Ok(ModelRun {
        model,
        objective: objective.to_string(),
        weights,
        method: domain.name().to_string(),
        genes,
        speeds: out,
        trajectories,
        accuracy,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Per speed, the standard error (%) of the improvement from the paired per-road differences
/// J_classic,r - J_opt,r, for `metrics` laid out [speed][opt, classic][road]; None in the
/// frequency domain, with one road, or when a road failed.
fn paired_gain_stderr(metrics: Option<&[Metrics]>, speeds: usize, w: &Weights) -> Vec<Option<f64>> {
    let Some(m) = metrics else {
        return vec![None; speeds];
    };
    let roads = m.len() / (2 * speeds).max(1);
    (0..speeds)
        .map(|s| {
            let opt = &m[(2 * s) * roads..(2 * s + 1) * roads];
            let classic = &m[(2 * s + 1) * roads..(2 * s + 2) * roads];
            if roads < 2 || opt.iter().chain(classic).any(|x| x.failed) {
                return None;
            }
            let j = |x: &Metrics| w.combine(x.j1, x.j2);
            let d: Vec<f64> = opt.iter().zip(classic).map(|(o, c)| j(c) - j(o)).collect();
            let n = roads as f64;
            let mean = d.iter().sum::<f64>() / n;
            let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let j_classic = classic.iter().map(j).sum::<f64>() / n;
            Some((var / n).sqrt() / j_classic * 100.0)
        })
        .collect()
}

/// An interval resolves the schedule when it is narrower than the smallest change of the optimum
/// to a neighbouring speed.
fn mark_resolved(speeds: &mut [SpeedOptimum]) {
    let ks: Vec<f64> = speeds.iter().map(|s| s.optimum.ks).collect();
    for i in 0..speeds.len() {
        let steps: Vec<f64> = [i.checked_sub(1), Some(i + 1).filter(|&j| j < ks.len())]
            .into_iter()
            .flatten()
            .map(|j| (ks[j] - ks[i]).abs())
            .collect();
        if let (Some(ci), false) = (speeds[i].ks_ci, steps.is_empty()) {
            let change = steps.iter().copied().fold(f64::INFINITY, f64::min);
            speeds[i].resolved = Some(ci[1] - ci[0] < change);
        }
    }
}

/// Optimal k_s of a J curve sampled at `ks` (log-spaced): the best sample, refined by the
/// vertex of the parabola in log k_s through it and its neighbours.
pub fn curve_minimum(ks: &[f64], j: &[f64]) -> f64 {
    let i = (0..j.len())
        .min_by(|&a, &b| j[a].total_cmp(&j[b]))
        .expect("non-empty scan");
    if i == 0 || i + 1 == j.len() {
        return ks[i];
    }
    let (x0, x1, x2) = (ks[i - 1].ln(), ks[i].ln(), ks[i + 1].ln());
    let (y0, y1, y2) = (j[i - 1], j[i], j[i + 1]);
    let denom = (x0 - x1) * (x0 - x2) * (x1 - x2);
    let a = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / denom;
    let b = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / denom;
    if a <= 0.0 {
        return ks[i];
    }
    (-b / (2.0 * a)).clamp(x0, x2).exp()
}

/// The bootstrap's answer at one speed: the scan optimum of the mean and the 95 % interval.
#[derive(Clone, Copy, Debug)]
struct Interval {
    scan: f64,
    ci: [f64; 2],
}

/// Per speed: the scan optimum of the mean and the 95 % bootstrap interval of the optimal k_s,
/// re-optimising each resample of the realisations on one scan of J(k_s) per road (so the
/// resamples cost no integration). None in the frequency domain (no realisations).
fn bootstrap(
    config: &Config,
    gene: &Gene,
    weights: &Weights,
    domain: &mut Domain,
    trajectories: &mut u64,
) -> Result<Vec<Option<Interval>>> {
    let speeds = config.speeds.values.len();
    let n = config.search.scan_points;
    let ks: Vec<f64> = (0..n)
        .map(|i| gene.low * (gene.high / gene.low).powf(i as f64 / (n - 1) as f64))
        .collect();
    let items: Vec<Item> = (0..speeds)
        .flat_map(|speed| {
            ks.iter().map(move |&k| Item {
                design: config.vehicle.design(k),
                speed,
            })
        })
        .collect();
    let Some(metrics) = domain.metrics(&items)? else {
        return Ok(vec![None; speeds]);
    };
    *trajectories += metrics.len() as u64;
    let roads = metrics.len() / items.len();
    let mut rng = ChaCha8Rng::seed_from_u64(config.search.seed ^ 0x5eed_b007);
    Ok((0..speeds)
        .map(|s| {
            // j[k][r]: J of stiffness k on road r (a failed road makes that stiffness +inf).
            let j: Vec<Vec<f64>> = (0..n)
                .map(|k| {
                    metrics[(s * n + k) * roads..(s * n + k + 1) * roads]
                        .iter()
                        .map(|m| {
                            if m.failed {
                                f64::INFINITY
                            } else {
                                weights.combine(m.j1, m.j2)
                            }
                        })
                        .collect()
                })
                .collect();
            let mean_curve = |pick: &[usize]| -> Vec<f64> {
                j.iter()
                    .map(|row| pick.iter().map(|&r| row[r]).sum::<f64>() / pick.len() as f64)
                    .collect()
            };
            let all: Vec<usize> = (0..roads).collect();
            let scan = curve_minimum(&ks, &mean_curve(&all));
            let mut optima: Vec<f64> = (0..config.search.bootstrap)
                .map(|_| {
                    let pick: Vec<usize> = (0..roads)
                        .map(|_| (rng.next_u64() % roads as u64) as usize)
                        .collect();
                    curve_minimum(&ks, &mean_curve(&pick))
                })
                .collect();
            optima.sort_by(f64::total_cmp);
            if optima.is_empty() {
                return None;
            }
            let q = |p: f64| {
                optima[((p * (optima.len() - 1) as f64).round() as usize).min(optima.len() - 1)]
            };
            Some(Interval {
                scan,
                ci: [q(0.025), q(0.975)],
            })
        })
        .collect())
}
