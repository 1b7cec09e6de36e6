//! Joins the results of a study's shards into the results of the whole study: the runs' speed
//! slots (speed × road class) and the fronts' speeds are put back in study order, and what depends on neighbouring
//! speeds (whether the schedule is resolved) is decided again over all of them.

use super::objective::AccuracyCheck;
use super::results::{ModelRun, ParetoRun, SpeedFront, SpeedOptimum};
use super::weighted::mark_resolved;
use crate::config::Config;
use crate::error::{num, Error, Result};
use crate::model::objective::Summary;
use crate::model::space::{DesignGene, VehicleDesign};
use crate::model::RoadClass;
use std::cmp::Ordering;

/// The whole study's runs from its shards' (`shards[k]` the runs shard k wrote), for `config`
/// (the study's, without a shard).
pub fn merge_runs(config: &Config, shards: &[Vec<ModelRun>]) -> Result<Vec<ModelRun>> {
    let mut merged = Vec::new();
    for model in config.study.models.list() {
        for (objective, _, _) in config.study.objectives(&config.weights) {
            let parts: Vec<&ModelRun> = shards
                .iter()
                .flatten()
                .filter(|r| r.model == model && r.objective == objective)
                .collect();
            let Some(first) = parts.first() else {
                continue;
            };
            let mut run = ModelRun {
                speeds: parts.iter().flat_map(|r| r.speeds.clone()).collect(),
                trajectories: parts.iter().map(|r| r.trajectories).sum(),
                accuracy: parts
                    .iter()
                    .fold(None, |a, r| AccuracyCheck::worst(a, r.accuracy.clone())),
                wall_s: parts.iter().map(|r| r.wall_s).fold(0.0, f64::max),
                ..(*first).clone()
            };
            for s in &run.speeds {
                plausible(&run.genes, s.speed, &s.opt, &s.optimum)?;
            }
            let slot = |s: &SpeedOptimum| (s.speed, s.class.unwrap_or(config.road.class));
            let speeds = std::mem::take(&mut run.speeds);
            run.speeds = in_slot_order(config, &run.label(), speeds, slot)?;
            mark_resolved(&mut run.speeds);
            merged.push(run);
        }
    }
    Ok(merged)
}

/// "20 m/s, class B": a slot as the messages name it.
fn slot_name(speed: f64, class: RoadClass) -> String {
    format!("{} m/s, class {class:?}", num(speed))
}

/// The whole study's fronts from its shards' (`shards[k]` the fronts shard k wrote), model by
/// model, each of the study's speeds once.
pub fn merge_fronts(config: &Config, shards: &[Vec<ParetoRun>]) -> Result<Vec<ParetoRun>> {
    let mut merged = Vec::new();
    for model in config.study.models.list() {
        let parts: Vec<&ParetoRun> = shards
            .iter()
            .flatten()
            .filter(|r| r.model == model)
            .collect();
        let Some(first) = parts.first() else {
            continue;
        };
        let speeds: Vec<SpeedFront> = parts.iter().flat_map(|r| r.speeds.clone()).collect();
        for s in &speeds {
            for p in s.front.iter().chain([&s.weighted, &s.classic]) {
                plausible(&first.genes, s.speed, &p.summary, &p.design)?;
            }
        }
        let label = format!("{} fronts", model.name());
        let slot = |s: &SpeedFront| (s.speed, config.road.class);
        merged.push(ParetoRun {
            speeds: in_slot_order(config, &label, speeds, slot)?,
            ..(*first).clone()
        });
    }
    Ok(merged)
}

/// The per-speed results of one run's shards in study order, each of the study's slots (speed
/// × class, as `slot_of` reads it) exactly once: a slot that is not the study's, held twice or
/// by no shard is refused.
fn in_slot_order<T>(
    config: &Config,
    label: &str,
    speeds: Vec<T>,
    slot_of: impl Fn(&T) -> (f64, RoadClass),
) -> Result<Vec<T>> {
    let slots = config.slots();
    let values = &config.speeds.values;
    let name = |&(i, c): &(usize, RoadClass)| slot_name(values[i], c);
    let refuse = |slot: String, why: &str| {
        Error::invalid(
            &format!("{label} slot"),
            slot,
            &format!("{why}: merge the shards of one study, each once"),
        )
    };
    let mut keyed = Vec::with_capacity(speeds.len());
    for s in speeds {
        let (speed, class) = slot_of(&s);
        let at = slots
            .iter()
            .position(|&(i, c)| values[i] == speed && c == class)
            .ok_or_else(|| refuse(slot_name(speed, class), "is not a slot of the study"))?;
        keyed.push((at, s));
    }
    keyed.sort_by_key(|(at, _)| *at);
    // Sorted, slot k is at k: a smaller position repeats a slot, a larger one skips slot k.
    for (k, (at, _)) in keyed.iter().enumerate() {
        match at.cmp(&k) {
            Ordering::Less => return Err(refuse(name(&slots[*at]), "is held twice by the shards")),
            Ordering::Greater => return Err(refuse(name(&slots[k]), "is held by no shard")),
            Ordering::Equal => {}
        }
    }
    if let Some(missing) = slots.get(keyed.len()) {
        return Err(refuse(name(missing), "is held by no shard"));
    }
    Ok(keyed.into_iter().map(|(_, s)| s).collect())
}

/// A shard's design at `speed` (m/s) as a study writes it: J, J1, J2 and the standard error
/// finite and >= 0, every optimised gene within its bounds; anything else is not a study's
/// result.
fn plausible(genes: &[DesignGene], speed: f64, o: &Summary, design: &VehicleDesign) -> Result<()> {
    let at = |what: &str| format!("shard {what} at {} m/s", num(speed));
    for (what, v) in [
        ("J", o.j),
        ("J1", o.j1),
        ("J2", o.j2),
        ("J_stderr", o.j_stderr),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::invalid(
                &at(what),
                v,
                "must be a finite number >= 0 N",
            ));
        }
    }
    for g in genes {
        let v = design.get(g);
        if !(g.low..=g.high).contains(&v) {
            return Err(Error::invalid(
                &at(&g.name()),
                v,
                &format!(
                    "must be within the gene's bounds [{}, {}]",
                    num(g.low),
                    num(g.high)
                ),
            ));
        }
    }
    Ok(())
}
