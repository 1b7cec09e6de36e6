//! Joins the results of a study's shards into the results of the whole study: the runs' speed
//! slots (speed × road class) are put back in study order, and what depends on neighbouring
//! speeds (whether the schedule is resolved) is decided again over all of them.

use super::objective::AccuracyCheck;
use super::results::{ModelRun, SpeedOptimum};
use super::weighted::mark_resolved;
use crate::config::Config;
use crate::error::{Error, Result};

/// The whole study's runs from its shards' (`shards[k]` the runs shard k wrote), for `config`
/// (the study's, without a shard).
pub fn merge_runs(config: &Config, shards: &[Vec<ModelRun>]) -> Result<Vec<ModelRun>> {
    let speeds = &config.speeds.values;
    let slots = config.slots();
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
            let position = |s: &SpeedOptimum| {
                let class = s.class.unwrap_or(config.road.class);
                slots
                    .iter()
                    .position(|&(i, c)| speeds[i] == s.speed && c == class)
            };
            if let Some(s) = run.speeds.iter().find(|s| position(s).is_none()) {
                return Err(Error::invalid(
                    "shard speed",
                    format!(
                        "{} m/s, class {:?}",
                        s.speed,
                        s.class.unwrap_or(config.road.class)
                    ),
                    "is not a speed slot of the study",
                ));
            }
            run.speeds.sort_by_key(|s| position(s));
            if run.speeds.len() != slots.len() {
                return Err(Error::invalid(
                    &format!("{} speeds", run.label()),
                    run.speeds.len(),
                    &format!(
                        "the shards must hold each of the study's {} speed slots (speed × class) once",
                        slots.len()
                    ),
                ));
            }
            mark_resolved(&mut run.speeds);
            merged.push(run);
        }
    }
    Ok(merged)
}
