//! The study's one entry point: [`plan`] checks and resolves everything a study needs, with
//! every refusal in one place, before anything runs; [`run`] runs the stages it names (the
//! weighted runs or the comparison of laws, then the fronts) and returns what they found. The
//! CLI, the Python package and the tests call these two and compose nothing.

use super::executor::{Both, Observer};
use super::journal::Journal;
use super::laws::{self, LawResults};
use super::pareto::run_fronts;
use super::results::ModelRun;
use super::results::ParetoRun;
use super::weighted::run_study;
use crate::config::{Config, Objectives};
use crate::error::{Error, Result};
use crate::eval::Evaluator;
use crate::model::{ControlLaw, RoadSet};
use std::sync::Arc;

/// A study checked and resolved: what [`run`] needs.
#[derive(Clone, Debug)]
pub struct Plan {
    pub config: Config,
    /// The road realisations every stage shares.
    pub roads: Arc<RoadSet>,
    /// The laws compared, the passive baseline first; empty for a single-law study.
    pub laws: Vec<ControlLaw>,
    /// The configuration the study reports its damper with: a comparison's passive baseline.
    pub baseline: Config,
}

/// Checks `config` as a study: its values, the settings it would not use, what a comparison of laws and the fronts can do,
/// every law's configuration, the step against the stability limit of every design the search
/// may visit, the roads, and the memory of its batches. Each refusal names the
/// value and what is allowed.
pub fn plan(config: &Config) -> Result<Plan> {
    config.validate()?;
    config.refuse_unused_in_study(&[])?;
    laws::check(config)?;
    let laws = laws::compared(config);
    if laws.is_empty() {
        config.check_search_steps()?;
    }
    for &law in &laws {
        let one = config.with_law(law);
        one.validate()?;
        one.check_search_steps()?;
    }
    let roads = Arc::new(config.road.build()?);
    let baseline = laws
        .first()
        .map_or_else(|| config.clone(), |&law| config.with_law(law));
    super::objective::memory_plan(&baseline, &roads)?;
    Ok(Plan {
        config: config.clone(),
        roads,
        laws,
        baseline,
    })
}

/// What a study found.
#[derive(Clone, Debug, Default)]
pub struct Outcome {
    /// Every model × objective run (law by law in a comparison), in study order.
    pub runs: Vec<ModelRun>,
    /// A comparison's optima, gains and force–velocity loops.
    pub laws: Option<LawResults>,
    /// The fronts of a Pareto study, model by model.
    pub fronts: Vec<ParetoRun>,
    /// What the study says about its own answer (see [`super::notes`]).
    pub notes: Vec<String>,
    /// The signal that stopped the study before its end: then `runs` and `fronts` are those
    /// complete, and the rest is empty.
    pub interrupted: Option<i32>,
}

/// Runs `plan` on `evaluator`, continuing from `journal` (empty for a new study). An
/// interrupt (an observer's [`Error::Interrupted`]) ends it with what is complete.
pub fn run(
    plan: &Plan,
    evaluator: &mut dyn Evaluator,
    observer: &mut dyn Observer,
    journal: &Journal,
) -> Result<Outcome> {
    let mut complete = Complete {
        runs: journal.runs.clone(),
        fronts: journal.fronts.clone(),
    };
    let mut outcome = match stages(plan, evaluator, &mut Both(&mut complete, observer), journal) {
        Ok(outcome) => outcome,
        Err(Error::Interrupted { signal }) => Outcome {
            runs: complete.runs,
            fronts: complete.fronts,
            interrupted: Some(signal),
            ..Outcome::default()
        },
        Err(e) => return Err(e),
    };
    let mut notes = super::notes(&outcome.runs, plan.roads.len());
    notes.append(&mut outcome.notes);
    outcome.notes = notes;
    Ok(outcome)
}

/// The weighted runs (or the laws), then the fronts.
fn stages(
    plan: &Plan,
    evaluator: &mut dyn Evaluator,
    observer: &mut dyn Observer,
    journal: &Journal,
) -> Result<Outcome> {
    let (config, roads) = (&plan.config, plan.roads.clone());
    let mut outcome = match plan.laws.is_empty() {
        true => Outcome {
            runs: run_study(config, roads, evaluator, observer, journal)?,
            ..Outcome::default()
        },
        false => {
            let study = laws::run_laws(config, roads, evaluator, observer, journal)?;
            Outcome {
                runs: study.runs,
                laws: Some(study.results),
                notes: study.notes,
                ..Outcome::default()
            }
        }
    };
    if config.study.objective == Objectives::Pareto {
        outcome.fronts = run_fronts(
            config,
            &plan.roads,
            evaluator,
            &outcome.runs,
            observer,
            journal,
        )?;
    }
    Ok(outcome)
}

/// Keeps what is complete, for an interrupted study's outcome.
struct Complete {
    runs: Vec<ModelRun>,
    fronts: Vec<ParetoRun>,
}

impl Observer for Complete {
    fn finished(&mut self, run: &ModelRun) -> Result<()> {
        self.runs.push(run.clone());
        Ok(())
    }

    fn fronts_finished(&mut self, fronts: &ParetoRun) -> Result<()> {
        self.fronts.push(fronts.clone());
        Ok(())
    }
}
