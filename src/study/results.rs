//! What a study found, per model and objective ([`ModelRun`]) and speed ([`SpeedOptimum`]), and
//! the fronts of a Pareto study ([`ParetoRun`]): the types the executor reports, the journal
//! records and the outputs read.

use super::objective::AccuracyCheck;
use crate::config::Method;
use crate::model::constraints::{Constraints, Feasibility};
use crate::model::objective::{ParetoObjective, Summary};
use crate::model::space::{DesignGene, VehicleDesign};
use crate::model::{ControlLaw, Model, Objective, RoadClass, Weights};
use crate::optim::GenerationRecord;
use serde::{Deserialize, Serialize};

/// The optimum at one speed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpeedOptimum {
    /// m/s.
    pub speed: f64,
    /// The road class of this slot in a study over several classes (None: the study's one
    /// class, `road.class`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<RoadClass>,
    /// The optimal design (genes not optimised keep their defaults).
    pub optimum: VehicleDesign,
    pub opt: Summary,
    /// J (N) of the optimum on each road (time domain; empty in the frequency domain; None
    /// where the road failed).
    #[serde(default)]
    pub opt_j_per_road: Vec<Option<f64>>,
    /// The classic stiffness (N/m) and its result on the same roads.
    pub ks_classic: f64,
    pub classic: Summary,
    /// J (N) of the classic design on each road (time domain).
    #[serde(default)]
    pub classic_j_per_road: Vec<Option<f64>>,
    /// (J_classic - J_opt) / J_classic, %.
    #[serde(deserialize_with = "crate::serde_float::nan_if_null")]
    pub improvement_pct: f64,
    /// Standard error of the improvement, %, from the paired per-road differences.
    pub improvement_stderr_pct: Option<f64>,
    /// 95 % bootstrap interval of the optimal k_s over the realisations, N/m (time domain,
    /// stiffness genome, two roads or more).
    pub ks_ci: Option<[f64; 2]>,
    /// Optimum of the bootstrap's scan of the full mean (a check on the optimiser), N/m.
    pub ks_scan: Option<f64>,
    /// The half car's [`SpeedOptimum::ks_ci`]: the 95 % intervals of k_f* and k_r*, N/m, front
    /// then rear, from one bootstrap over the scanned grid of both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axle_ks_ci: Option<[[f64; 2]; 2]>,
    /// The half car's [`SpeedOptimum::ks_scan`], N/m, front then rear.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axle_ks_scan: Option<[f64; 2]>,
    /// The half car's ride frequencies at the optimum, Hz, front then rear (each corner's body
    /// mass on its spring and tyre in series).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ride_frequencies_hz: Option<[f64; 2]>,
    /// Whether the interval is narrower than the change of the optimum to the neighbouring
    /// speeds (None without an interval or with one speed).
    pub resolved: Option<bool>,
    /// Road realisations behind the optimum (0 in the frequency domain).
    #[serde(default)]
    pub realisations: usize,
    /// With `--target-ci`: whether the interval of k_s* came within the target.
    #[serde(default)]
    pub target_met: Option<bool>,
    /// How the optimum stands against the constraints (None without constraints). Where no
    /// design is feasible the optimum is the least-violating design found.
    #[serde(default)]
    pub feasibility: Option<Feasibility>,
    /// Designs whose cost was asked for at this speed (the GA's and the polish's).
    pub evaluations: usize,
    pub generations: usize,
    pub history: Vec<GenerationRecord>,
}

impl SpeedOptimum {
    /// Each corner's optimal k_s (N/m) with its 95 % interval where there is one: the quarter
    /// car's one, or the half car's front then rear.
    pub fn stiffness(&self) -> Vec<(f64, Option<[f64; 2]>)> {
        let ks = self.optimum.corners().iter().map(|d| d.ks);
        match self.optimum {
            VehicleDesign::QuarterCar(_) => ks.zip([self.ks_ci]).collect(),
            VehicleDesign::HalfCar(_) => {
                let ci = self.axle_ks_ci.map_or([None; 2], |c| c.map(Some));
                ks.zip(ci).collect()
            }
        }
    }
}

/// One model under one objective.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelRun {
    pub model: Model,
    /// The MR model's control law (None: the fixed damper, or the linear model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub law: Option<ControlLaw>,
    pub objective: Objective,
    pub weights: Weights,
    pub method: Method,
    pub genes: Vec<DesignGene>,
    pub speeds: Vec<SpeedOptimum>,
    /// The limits the optima were held to.
    #[serde(default)]
    pub constraints: Constraints,
    /// Trajectories integrated (time domain), including the bootstrap scan and the check.
    pub trajectories: u64,
    /// The optima re-run at half the step (time domain): the estimated integration error.
    pub accuracy: Option<AccuracyCheck>,
    pub wall_s: f64,
}

impl ModelRun {
    /// "mr mixed" and the like; "mr skyhook mixed" under a control law; "mr mixed, class B"
    /// for one class of several.
    pub fn label(&self) -> String {
        let law = self.law.map_or(String::new(), |l| format!(" {}", l.name()));
        let name = format!("{}{law} {}", self.model.name(), self.objective.name());
        match self.class() {
            Some(c) => format!("{name}, class {c:?}"),
            None => name,
        }
    }

    /// The road class every slot of this run shares, in a study over several classes.
    pub fn class(&self) -> Option<RoadClass> {
        let first = self.speeds.first()?.class?;
        self.speeds
            .iter()
            .all(|s| s.class == Some(first))
            .then_some(first)
    }

    /// This run as one run per road class (itself where it has one): what is said per speed
    /// (notes, curves) is said per class.
    pub fn by_class(&self) -> Vec<ModelRun> {
        self.speeds
            .chunk_by(|a, b| a.class == b.class)
            .map(|slots| ModelRun {
                speeds: slots.to_vec(),
                ..self.clone()
            })
            .collect()
    }
}

/// A design beside a front, with its results on the study's roads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrontPoint {
    pub design: VehicleDesign,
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
