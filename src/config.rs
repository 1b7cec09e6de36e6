//! The resolved configuration of an evaluation or a study: what `--config study.toml` holds and
//! what the flags override. One struct, validated once, so every command sees the same values.

use crate::batch::Scenario;
use crate::error::{num, Error, Result};
use crate::model::constraints::Constraints;
use crate::model::damper::PaperBoucWen;
use crate::model::frequency::FreqSum;
use crate::model::half_car::Position;
pub use crate::model::objective::Method;
use crate::model::objective::ParetoObjective;
use crate::model::road::{read_phases, read_profile, Harmonics, PsdConvention};
use crate::model::semiactive::unread;
use crate::model::space::{DesignGene, VehicleDesign};
use crate::model::stability;
use crate::model::{
    BoucWen, ControlLaw, Design, HalfCar, HalfCarDesign, Model, Objective, Parameter, QuarterCar,
    RoadClass, RoadPsd, RoadSet, Spencer, VehicleKind, Weights,
};
use crate::optim::{BrentConfig, GaConfig, Nsga2Config, OptimizerKind};
use crate::sim::{Integrator, Precision};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

mod vehicle;
pub use vehicle::{half_car_example, AxleSettings, HalfCarSettings};
use vehicle::{half_car_table, is_default};

/// `control` as text: a law, a comma list of laws or `all`; written as a comma list.
pub mod laws_text {
    use super::ControlLaw;
    use serde::{Deserialize, Deserializer, Serializer};

    /// The laws of `text` (`passive,skyhook`, `all`) in the order given; a law named twice is
    /// refused (a list is a comparison, and each law runs once).
    pub fn parse(text: &str) -> crate::error::Result<Vec<ControlLaw>> {
        if text.trim() == "all" {
            return Ok(ControlLaw::ALL.to_vec());
        }
        let mut laws = Vec::new();
        for name in text.split(',').map(str::trim) {
            let law = ControlLaw::ALL
                .into_iter()
                .find(|l| l.name() == name)
                .ok_or_else(|| {
                    crate::error::Error::invalid(
                        "control",
                        name,
                        "use passive, skyhook, skyhook-continuous, groundhook, hybrid, a comma list of them, or all",
                    )
                })?;
            if laws.contains(&law) {
                return Err(crate::error::Error::invalid(
                    "control",
                    text,
                    &format!("names {name} twice: give each law once"),
                ));
            }
            laws.push(law);
        }
        Ok(laws)
    }

    /// `passive,skyhook`.
    pub fn names(laws: &[ControlLaw]) -> String {
        let names: Vec<&str> = laws.iter().map(|l| l.name()).collect();
        names.join(",")
    }

    pub fn serialize<S: Serializer>(laws: &[ControlLaw], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&names(laws))
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Text {
        One(String),
        List(Vec<String>),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<ControlLaw>, D::Error> {
        let text = match Text::deserialize(d)? {
            Text::One(t) => t,
            Text::List(l) => l.join(","),
        };
        parse(&text).map_err(serde::de::Error::custom)
    }
}

/// Vehicle speeds, m/s: `start:end[:step]` (step 5 m/s by default) or a comma list.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub struct Speeds {
    pub text: String,
    pub values: Vec<f64>,
}

impl Speeds {
    pub fn parse(text: &str) -> Result<Self> {
        let bad = |why: &str| Error::invalid("speeds", text, why);
        let num = |s: &str| -> Result<f64> {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .ok_or_else(|| bad(&format!("'{}' is not a speed > 0 in m/s", s.trim())))
        };
        let values = if text.contains(':') {
            let parts: Vec<&str> = text.split(':').collect();
            if parts.len() > 3 {
                return Err(bad("use start:end or start:end:step (m/s)"));
            }
            let (start, end) = (num(parts[0])?, num(parts[1])?);
            let step = if parts.len() == 3 {
                num(parts[2])?
            } else {
                5.0
            };
            if end < start {
                return Err(bad("end must not be below start"));
            }
            let count = ((end - start) / step + 1e-9).floor() + 1.0;
            if count > 10_000.0 {
                return Err(bad("more than 10000 speeds"));
            }
            let count = count as usize;
            (0..count).map(|i| start + i as f64 * step).collect()
        } else {
            text.split(',').map(num).collect::<Result<Vec<_>>>()?
        };
        for (i, &v) in values.iter().enumerate() {
            crate::model::check_speed_at_most(v).map_err(|why| bad(&why))?;
            if values[..i].contains(&v) {
                return Err(bad(&format!("names {v} m/s twice: give each speed once")));
            }
        }
        Ok(Speeds {
            text: text.to_string(),
            values,
        })
    }
}

impl TryFrom<String> for Speeds {
    type Error = Error;
    fn try_from(s: String) -> Result<Self> {
        Speeds::parse(&s)
    }
}

impl From<Speeds> for String {
    fn from(s: Speeds) -> String {
        s.text
    }
}

impl Speeds {
    /// Speeds given as numbers (m/s), each finite and > 0; the text is their comma list.
    pub fn from_values(values: &[f64]) -> Result<Self> {
        if values.is_empty() {
            return Err(Error::invalid(
                "speeds",
                "[]",
                "give at least one speed (m/s)",
            ));
        }
        Speeds::parse(&list(values))
    }

    /// The speeds at `indices`, as a comma list. Not an input: a schedule's slots repeat each
    /// speed once per road class, so a speed may come twice.
    pub fn subset(&self, indices: &[usize]) -> Result<Self> {
        if indices.is_empty() {
            return Speeds::from_values(&[]);
        }
        let values: Vec<f64> = indices.iter().map(|&i| self.values[i]).collect();
        Ok(Speeds {
            text: list(&values),
            values,
        })
    }
}

/// `10,20.5`.
fn list(values: &[f64]) -> String {
    let text: Vec<String> = values.iter().map(f64::to_string).collect();
    text.join(",")
}

impl Default for Speeds {
    fn default() -> Self {
        Speeds::parse("10:40").expect("default speeds parse")
    }
}

/// The road: which PSD, how many realisations, and where they come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoadConfig {
    /// PSD convention for `class`.
    pub psd: PsdConvention,
    pub class: RoadClass,
    /// A custom PSD (s0, omega0, n1, n2); replaces `psd` and `class` when given.
    pub custom: Option<RoadPsd>,
    pub harmonics: Harmonics,
    /// Measured length L, m.
    pub length: f64,
    /// Road driven before measuring, m.
    pub warmup: f64,
    /// Number of random realisations R.
    pub realisations: usize,
    pub seed: u64,
    /// CSV of phases, one realisation per row (sets R and the number of harmonics).
    pub phases_file: Option<PathBuf>,
    /// CSV of a measured profile x_m,z_m or t_s,x_m,z_m (one realisation).
    pub profile_file: Option<PathBuf>,
}

impl Default for RoadConfig {
    fn default() -> Self {
        RoadConfig {
            psd: PsdConvention::Paper,
            class: RoadClass::A,
            custom: None,
            harmonics: Harmonics::default(),
            length: 100.0,
            warmup: 0.0,
            realisations: 8,
            seed: 1,
            phases_file: None,
            profile_file: None,
        }
    }
}

impl RoadConfig {
    /// The displacement PSD in force.
    pub fn spectrum(&self) -> RoadPsd {
        self.spectrum_of(self.class)
    }

    /// Validates and builds the realisations.
    pub fn build(&self) -> Result<RoadSet> {
        let psd = self.spectrum();
        psd.validate()?;
        self.harmonics.validate()?;
        self.harmonics.check_road(&psd)?;
        match (&self.phases_file, &self.profile_file) {
            (Some(_), Some(_)) => Err(Error::invalid(
                "road",
                "--road-phases and --road-profile",
                "give one of them, not both",
            )),
            (Some(path), None) => {
                let phases = read_phases(path)?;
                let harmonics = Harmonics {
                    count: phases[0].len(),
                    ..self.harmonics
                };
                crate::model::road::check_phases_memory(phases.len(), harmonics.count)?;
                Ok(RoadSet::from_phases(&psd, &harmonics, phases))
            }
            (None, Some(path)) => Ok(RoadSet::measured(read_profile(path)?)),
            (None, None) => {
                if self.realisations == 0 || self.realisations > 1_000_000 {
                    return Err(Error::invalid(
                        "roads",
                        self.realisations,
                        "must be between 1 and 1000000 realisations",
                    ));
                }
                RoadSet::random(&psd, &self.harmonics, self.realisations, self.seed)
            }
        }
    }

    /// The PSD of `class`'s slots: the convention's at that class (a custom PSD has no class
    /// and stands for the one class of its study).
    pub fn spectrum_of(&self, class: RoadClass) -> RoadPsd {
        self.custom.unwrap_or_else(|| RoadPsd::new(self.psd, class))
    }

    /// The amplitude of a `class` road over one of `self.class` from the same phases:
    /// 2^(k - k0), exact in floating point, as S(Ω0) = 16e-6 × 4^k.
    pub fn amplitude_ratio(&self, class: RoadClass) -> f64 {
        2f64.powi(class as i32 - self.class as i32)
    }

    /// The harmonic grid the roads use (the phase file sets the count).
    pub fn harmonics_used(&self, roads: &RoadSet) -> Harmonics {
        roads.harmonics().unwrap_or(self.harmonics)
    }
}

/// Time integration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegrationConfig {
    pub integrator: Integrator,
    /// Largest step, s; default per integrator and control law (`Integrator::default_dt`).
    pub dt: Option<f64>,
    pub precision: Precision,
}

impl Default for IntegrationConfig {
    fn default() -> Self {
        IntegrationConfig {
            integrator: Integrator::ExactW,
            dt: None,
            precision: Precision::F32,
        }
    }
}

impl IntegrationConfig {
    /// The largest step for the damper that `law` commands (None: the fixed damper).
    pub fn dt_max(&self, law: Option<ControlLaw>) -> f64 {
        self.dt.unwrap_or_else(|| self.integrator.default_dt(law))
    }
}

/// Everything about the car, the damper, the roads and the integration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Which vehicle runs: the quarter car (`[vehicle]`, the default) or the half car
    /// (`[half_car]`). Not written at its default, nor is `[half_car]`: a quarter car's
    /// configuration reads as it did before the half car.
    #[serde(skip_serializing_if = "is_default")]
    pub vehicle_kind: VehicleKind,
    /// The quarter car, and the linear damping c that both kinds use where it is not a gene.
    pub vehicle: QuarterCar,
    /// The half car, written with a and b as positive distances (`vehicle::HalfCarSettings`).
    #[serde(with = "half_car_table", skip_serializing_if = "is_default")]
    pub half_car: HalfCar,
    /// Bouc-Wen parameters in SI units.
    pub damper: Option<BoucWen>,
    /// Bouc-Wen parameters in the paper's per-cm units (converted once, here).
    pub damper_paper: Option<PaperBoucWen>,
    /// The field-dependent damper the MR model uses under a control law, SI units.
    pub spencer: Spencer,
    /// The semi-active control laws of the MR model's Spencer damper: none, the paper's fixed
    /// damper; one; or several, compared on the same roads (the study's `laws` module). Read from a
    /// law, a comma list or `all` (or a TOML list), written as a comma list.
    #[serde(with = "laws_text", skip_serializing_if = "Vec::is_empty")]
    pub control: Vec<ControlLaw>,
    pub road: RoadConfig,
    pub integration: IntegrationConfig,
    /// Weights of J for `eval` and for a study's custom objective.
    pub weights: Weights,
    pub speeds: Speeds,
    pub search: SearchConfig,
    pub study: StudyConfig,
    /// Limits every optimum must keep (`[constraints]`).
    pub constraints: Constraints,
}

/// Which parameters the optimiser varies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Genome {
    /// k_s alone (the paper).
    Stiffness,
    /// k_s with the damping: c for the linear model, the damper force scale for the MR model.
    StiffnessDamping,
    /// k_s with the control law's gains (MR model under `--control`).
    StiffnessControl,
}

/// The optimiser and the design space.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SearchConfig {
    pub optimizer: OptimizerKind,
    pub genome: Genome,
    /// Bounds of k_s, N/m.
    pub ks_bounds: [f64; 2],
    /// Bounds of the linear damping c, N s/m.
    pub damping_bounds: [f64; 2],
    /// Bounds of the MR damper force scale.
    pub damper_scale_bounds: [f64; 2],
    /// Bounds of the passive law's voltage, V (within [0, v_max]).
    pub voltage_bounds: [f64; 2],
    /// Bounds of the continuous laws' gain, V s/m.
    pub control_gain_bounds: [f64; 2],
    /// Bounds of the hybrid law's blend σ (within [0, 1]).
    pub blend_bounds: [f64; 2],
    /// Seed of the optimiser (speed i uses seed + i).
    pub seed: u64,
    pub ga: GaConfig,
    pub brent: BrentConfig,
    /// NSGA-II settings of a Pareto study.
    pub nsga2: Nsga2Config,
    /// Bootstrap resamples of the realisations for the confidence interval of the optimum.
    pub bootstrap: usize,
    /// Stiffness values of the scan that the bootstrap re-optimises on (log-spaced in bounds).
    pub scan_points: usize,
    /// Refine the GA's best design per speed by Brent's method on each gene, on the same roads.
    pub polish: bool,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            optimizer: OptimizerKind::Ga,
            genome: Genome::Stiffness,
            ks_bounds: [4_000.0, 60_000.0],
            damping_bounds: [300.0, 6_000.0],
            damper_scale_bounds: [0.25, 4.0],
            voltage_bounds: [0.0, 2.25],
            control_gain_bounds: [0.0, 500.0],
            blend_bounds: [0.0, 1.0],
            seed: 1,
            // With common random numbers J is a smooth deterministic function of the genes: the
            // best J is within 1e-6 of its final value after at most 5 generations on the
            // default study, so 10 stalled generations and the Brent polish suffice, and designs
            // within 1e-4 of a gene's width are one design.
            ga: GaConfig {
                stall_generations: 10,
                resolution: 1e-4,
                ..GaConfig::default()
            },
            brent: BrentConfig::default(),
            nsga2: Nsga2Config::default(),
            bootstrap: 200,
            scan_points: 41,
            polish: true,
        }
    }
}

impl SearchConfig {
    /// The design parameters of `model`'s genome under the control law `control` with their
    /// bounds.
    pub fn genes(&self, model: Model, control: Option<ControlLaw>) -> Result<Vec<DesignGene>> {
        let mut genes = vec![DesignGene::new(Parameter::Stiffness, self.ks_bounds)?];
        match (self.genome, model, control) {
            (Genome::Stiffness, _, _) => {}
            (Genome::StiffnessDamping, Model::Linear, _) => {
                genes.push(DesignGene::new(Parameter::Damping, self.damping_bounds)?)
            }
            (Genome::StiffnessDamping, Model::Mr, _) => genes.push(DesignGene::new(
                Parameter::DamperScale,
                self.damper_scale_bounds,
            )?),
            (Genome::StiffnessControl, Model::Mr, Some(law)) => {
                for &p in law.gains() {
                    genes.push(DesignGene::new(p, self.control_bounds(p))?);
                }
            }
            (Genome::StiffnessControl, _, _) => {
                return Err(Error::invalid(
                    "genome",
                    "stiffness-control",
                    "needs the MR model under a control law: --model mr --control LAW",
                ))
            }
        }
        for (name, [low, high], range) in [
            ("voltage bounds", self.voltage_bounds, [0.0, f64::INFINITY]),
            (
                "control gain bounds",
                self.control_gain_bounds,
                [0.0, f64::INFINITY],
            ),
            ("blend bounds", self.blend_bounds, [0.0, 1.0]),
        ] {
            if !(low >= range[0] && high <= range[1] && low < high) {
                return Err(Error::invalid(
                    name,
                    format!("[{}, {}]", num(low), num(high)),
                    &format!(
                        "must be within [{}, {}] with min < max",
                        num(range[0]),
                        num(range[1])
                    ),
                ));
            }
        }
        let positive = |p: Parameter| {
            matches!(
                p,
                Parameter::Stiffness | Parameter::Damping | Parameter::DamperScale
            )
        };
        if let Some(g) = genes.iter().find(|g| positive(g.parameter) && g.low <= 0.0) {
            return Err(Error::invalid(
                &format!("{} bounds", g.parameter.name()),
                format!("[{}, {}]", num(g.low), num(g.high)),
                "must stay > 0 (stiffness, damping and damper scale)",
            ));
        }
        Ok(genes)
    }

    /// The bounds of a control gain.
    fn control_bounds(&self, p: Parameter) -> [f64; 2] {
        match p {
            Parameter::Voltage => self.voltage_bounds,
            Parameter::Blend => self.blend_bounds,
            _ => self.control_gain_bounds,
        }
    }

    pub fn validate(&self) -> Result<()> {
        // The control genome needs the law: `Config::validate` checks it.
        if self.genome != Genome::StiffnessControl {
            self.genes(Model::Linear, None)?;
            self.genes(Model::Mr, None)?;
        }
        self.ga.validate()?;
        self.brent.validate()?;
        self.nsga2.validate()?;
        if self.optimizer == OptimizerKind::Brent && self.genome != Genome::Stiffness {
            return Err(Error::invalid(
                "optimizer",
                "brent",
                "Brent optimises one gene: use --genome stiffness, or --optimizer ga",
            ));
        }
        if self.bootstrap > 100_000 {
            return Err(Error::invalid(
                "bootstrap",
                self.bootstrap,
                "must be at most 100000 resamples",
            ));
        }
        if self.scan_points < 5 || self.scan_points > 10_000 {
            return Err(Error::invalid(
                "scan_points",
                self.scan_points,
                "must be between 5 and 10000",
            ));
        }
        Ok(())
    }
}

/// Which models a study runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Models {
    Linear,
    Mr,
    Both,
}

impl Models {
    pub fn list(self) -> Vec<Model> {
        match self {
            Models::Linear => vec![Model::Linear],
            Models::Mr => vec![Model::Mr],
            Models::Both => vec![Model::Linear, Model::Mr],
        }
    }
}

/// Which objective(s) a study optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Objectives {
    /// The paper's J = 0.15 J1 + 0.85 J2.
    Mixed,
    /// Ride comfort alone (J1).
    Comfort,
    /// Road holding alone (J2).
    Tyre,
    /// Mixed, comfort and tyre in one run.
    All,
    /// The configured `weights`.
    Custom,
    /// Pareto fronts of two objectives (`--pareto-objectives`) by NSGA-II, beside the mixed
    /// optimum.
    Pareto,
}

/// The classic stiffness each objective is compared with, N/m (the paper's Table 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassicValues {
    pub mixed: f64,
    pub comfort: f64,
    pub tyre: f64,
    /// Classic value for a custom objective.
    pub custom: f64,
}

impl Default for ClassicValues {
    fn default() -> Self {
        ClassicValues {
            mixed: 16_000.0,
            comfort: 8_045.0,
            tyre: 15_836.0,
            custom: 16_000.0,
        }
    }
}

/// What a study runs and where it writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StudyConfig {
    pub models: Models,
    pub objective: Objectives,
    pub classic: ClassicValues,
    /// The linear model's evaluation in a study (the MR model is always time domain).
    pub linear_method: Method,
    pub freq_sum: FreqSum,
    /// Output folder; default a new folder under ./suspgpu-out/.
    pub out: Option<PathBuf>,
    /// Add realisations in rounds until the 95 % interval of k_s* is within ±this % of k_s* at
    /// every speed (time domain, stiffness genome, random roads).
    pub target_ci: Option<f64>,
    /// Most realisations the rounds of `target_ci` may reach.
    pub max_roads: usize,
    /// Generations of a search between two saves of checkpoint.json.
    pub checkpoint_every: usize,
    /// Run only this share of the study's units (`suspgpu merge` joins the shards).
    pub shard: Option<Shard>,
    /// The two objectives of a Pareto study's fronts.
    pub pareto_objectives: [ParetoObjective; 2],
    /// The road classes a schedule spans, the first being `road.class` (empty: that one
    /// alone). The roads are built at the first class; another class's slot reads them scaled
    /// by its amplitude ratio, so every class drives the same random phases.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub classes: Vec<RoadClass>,
}

/// Shard `index` of `count`: the units (model × objective × class × speed, in study order) whose
/// position modulo `count` is `index`. Independent units, so the shards' results are the
/// unsharded run's.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shard {
    /// 0-based.
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub fn new(index: usize, count: usize) -> Result<Self> {
        if count == 0 || index >= count {
            return Err(Error::invalid(
                "shard",
                format!("{index}/{count}"),
                "must be K/N with 0 <= K < N",
            ));
        }
        Ok(Shard { index, count })
    }

    /// `K/N`.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = || Error::invalid("shard", text, "must be K/N with 0 <= K < N, e.g. 0/4");
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        Shard::new(
            k.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        )
    }

    /// Of the `speeds` units from position `first`, the speed indices this shard runs.
    pub fn units(self, first: usize, speeds: usize) -> Vec<usize> {
        (0..speeds)
            .filter(|s| (first + s) % self.count == self.index)
            .collect()
    }
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            models: Models::Both,
            objective: Objectives::Mixed,
            classic: ClassicValues::default(),
            linear_method: Method::Freq,
            freq_sum: FreqSum::Continuous,
            out: None,
            target_ci: None,
            max_roads: 512,
            checkpoint_every: 5,
            shard: None,
            pareto_objectives: [ParetoObjective::J1, ParetoObjective::J2],
            classes: Vec::new(),
        }
    }
}

impl StudyConfig {
    /// (objective, weights, classic k_s) of each objective to run.
    pub fn objectives(&self, custom: &Weights) -> Vec<(Objective, Weights, f64)> {
        let c = &self.classic;
        // Every objective measures J1 as the configured weights do.
        let one = |w1: f64, w2: f64| Weights {
            comfort: w1,
            road_holding: w2,
            ..*custom
        };
        let paper = Weights {
            comfort_measure: custom.comfort_measure,
            ..Weights::default()
        };
        let mixed = (Objective::Mixed, paper, c.mixed);
        let comfort = (Objective::Comfort, one(1.0, 0.0), c.comfort);
        let tyre = (Objective::Tyre, one(0.0, 1.0), c.tyre);
        match self.objective {
            Objectives::Mixed => vec![mixed],
            Objectives::Comfort => vec![comfort],
            Objectives::Tyre => vec![tyre],
            Objectives::All => vec![mixed, comfort, tyre],
            Objectives::Custom => vec![(Objective::Custom, *custom, c.custom)],
            // The fronts come with the paper's weighted optimum.
            Objectives::Pareto => vec![mixed],
        }
    }

    /// How `model` is evaluated in a study.
    pub fn method(&self, model: Model) -> Method {
        match model {
            Model::Linear => self.linear_method,
            Model::Mr => Method::Time,
        }
    }
}

impl Config {
    /// The damper in SI units, from whichever table was given.
    pub fn damper(&self) -> Result<BoucWen> {
        match (&self.damper, &self.damper_paper) {
            (Some(_), Some(_)) => Err(Error::invalid(
                "damper",
                "[damper] and [damper_paper]",
                "give the damper once, in SI or in the paper's units",
            )),
            (Some(d), None) => Ok(d.clone()),
            (None, Some(p)) => Ok(BoucWen::from_paper_units(p)),
            (None, None) => Ok(BoucWen::default()),
        }
    }

    /// Validates everything that does not need the roads built.
    pub fn validate(&self) -> Result<()> {
        if self.control.len() > 1 {
            // Each law's own settings; `study::laws::check` refuses the shard of a comparison.
            let mut each = self.clone();
            each.study.shard = None;
            return self.control.iter().try_for_each(|&law| {
                Config {
                    control: vec![law],
                    ..each.clone()
                }
                .validate()
            });
        }
        self.vehicle.validate()?;
        if self.vehicle_kind == VehicleKind::HalfCar {
            self.half_car.validate()?;
        }
        self.damper()?.validate()?;
        self.weights.validate()?;
        self.search.validate()?;
        for model in self.study.models.list() {
            self.genes(model)?;
        }
        if let Some(law) = self.law()? {
            self.spencer.validate()?;
            if let Some(controller) = self.spencer.damper(law).semiactive {
                controller.period_steps(self.integration.dt_max(Some(law)))?;
            }
            // Only a search that varies the voltage reaches its bounds (not `eval`, say).
            let genes = self.genes(Model::Mr)?;
            let voltage = genes.iter().find(|g| g.parameter == Parameter::Voltage);
            if let Some(g) = voltage.filter(|g| g.high > self.spencer.v_max) {
                return Err(Error::invalid(
                    "voltage bounds",
                    g.high,
                    &format!("must stay within v_max = {} V", num(self.spencer.v_max)),
                ));
            }
        }
        self.refuse_unused_in_car(&[])?;
        let c = &self.study.classic;
        for (name, v) in [
            ("classic mixed", c.mixed),
            ("classic comfort", c.comfort),
            ("classic tyre", c.tyre),
            ("classic custom", c.custom),
        ] {
            crate::error::positive(name, v, "N/m")?;
        }
        self.validate_target()?;
        self.validate_constraints()?;
        self.validate_pareto()?;
        self.validate_classes()?;
        self.validate_shard()?;
        crate::error::positive("dt", self.integration.dt_max(None), "s")
    }

    /// Refuses a step past the stability limit anywhere a study's search may go: at every
    /// corner of the genes' bounds (the largest k_s and damping are the fastest modes, the
    /// weakest damping the fastest Bouc-Wen slip) of every model it integrates in time. Not part
    /// of [`Config::validate`]: the other commands never visit the search bounds.
    pub fn check_search_steps(&self) -> Result<()> {
        for model in self.study.models.list() {
            if self.study.method(model) == Method::Time {
                let corners = corners(
                    &self.genes(model)?,
                    self.vehicle_design(Design::default().ks),
                );
                self.check_vehicle_steps(model, &corners, "a corner of the search bounds")?;
            }
        }
        Ok(())
    }

    /// Refuses a step at or past classic RK4's stability limit (MODEL.md §8) for any of
    /// `designs` of `model` at any speed and road class (`source` says where the designs come
    /// from): the mechanical modes, and under `--integrator rk4` the MR damper's w on the road's
    /// PSD (a measured profile has no PSD: there the half-step check is the guard).
    pub fn check_steps(&self, model: Model, designs: &[Design], source: &str) -> Result<()> {
        let duration = |v: f64| self.road.length / v;
        let dt_max = self.integration.dt_max(self.law_of(model)?);
        let steps: Vec<(f64, f64)> = (self.speeds.values.iter())
            .map(|&v| {
                (
                    v,
                    duration(v) / crate::batch::grid_steps(duration(v), dt_max),
                )
            })
            .collect();
        self.check_steps_at(model, designs, &steps, source)
    }

    /// [`Config::check_steps`] for designs of either vehicle (all of one kind).
    pub fn check_vehicle_steps(
        &self,
        model: Model,
        designs: &[VehicleDesign],
        source: &str,
    ) -> Result<()> {
        let quarter: Vec<Design> = designs
            .iter()
            .filter_map(|d| d.quarter_car())
            .copied()
            .collect();
        let half: Vec<HalfCarDesign> = designs
            .iter()
            .filter_map(|d| d.half_car())
            .copied()
            .collect();
        self.check_steps(model, &quarter, source)?;
        self.check_half_car_steps(model, &half, source)
    }

    /// [`Config::check_steps`] for the half car's `designs`: each axle's as the corner's quarter
    /// car (exact at DI = 1; elsewhere the body couples the corners' modes, which this does not
    /// see), the error naming the axle.
    pub fn check_half_car_steps(
        &self,
        model: Model,
        designs: &[HalfCarDesign],
        source: &str,
    ) -> Result<()> {
        for design in designs {
            let corners = self.half_car.corners(design);
            for (i, corner) in corners.into_iter().enumerate() {
                let at_corner = Config {
                    vehicle: corner,
                    ..self.clone()
                };
                let name = crate::model::half_car::AXLE_NAMES[i];
                at_corner.check_steps(
                    model,
                    &[design.axles[i]],
                    &format!("{name} axle, {source}"),
                )?;
            }
        }
        Ok(())
    }

    /// [`Config::check_steps`] at the (speed m/s, step s) pairs `steps`.
    pub fn check_steps_at(
        &self,
        model: Model,
        designs: &[Design],
        steps: &[(f64, f64)],
        source: &str,
    ) -> Result<()> {
        let damper = match model {
            Model::Linear => self.damper()?,
            Model::Mr => self.mr_damper()?,
        };
        let stiff_w = model == Model::Mr
            && self.integration.integrator == Integrator::Rk4
            && self.road.profile_file.is_none();
        let harmonics = &self.road.harmonics;
        for d in designs {
            let what = |v: f64| format!("{} at {v} m/s ({source})", describe(model, d));
            let mechanical = stability::fastest(stability::mechanical_modes(
                &self.vehicle,
                model,
                &damper,
                d,
            ));
            // A NaN step (a NaN length, a speed too slow to finish) is refused with its cause
            // by the scenario's checks.
            for &(v, dt) in steps.iter().filter(|(_, dt)| !dt.is_nan()) {
                stability::check_step(dt, &mechanical, &what(v))?;
                if stiff_w {
                    for class in self.classes() {
                        let psd = self.road.spectrum_of(class);
                        let w = stability::slip_mode(&self.vehicle, &damper, d, &psd, harmonics, v);
                        stability::check_step(dt, &w, &what(v))?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Refuses a setting of `settings` that this configuration does not use: one that `given`
    /// names (a flag on the command line) or that differs from its default (as a file sets it).
    /// A setting that does nothing would be recorded as if it had run.
    pub(crate) fn refuse_unused(&self, settings: &[Setting], given: &[&str]) -> Result<()> {
        for s in settings {
            let Some(why) = (s.unused)(self) else {
                continue;
            };
            if given.contains(&s.flag) || (s.set)(self) {
                return Err(Error::invalid(s.flag, (s.value)(self), &why));
            }
        }
        Ok(())
    }

    /// Refuses a study setting this study does not use (`given`: the flags on the command
    /// line): `study_settings` lists them.
    pub fn refuse_unused_in_study(&self, given: &[&str]) -> Result<()> {
        self.refuse_unused(&study_settings(), given)
    }

    /// Refuses a setting of the car every command reads that this configuration does not use
    /// (`given`: the flags on the command line): `car_settings` lists them, and every value of
    /// the vehicle kind that does not run.
    pub fn refuse_unused_in_car(&self, given: &[&str]) -> Result<()> {
        self.refuse_unused(&car_settings(), given)?;
        vehicle::refuse_other_kind(self.vehicle_kind, &self.vehicle, &self.half_car, given)
    }

    /// Every shard has work: with more shards than the study has units, some would have none
    /// and no merge could join them.
    fn validate_shard(&self) -> Result<()> {
        let Some(shard) = self.study.shard else {
            return Ok(());
        };
        let units = self.study.models.list().len()
            * self.study.objectives(&self.weights).len()
            * self.slots().len();
        if shard.count <= units {
            return Ok(());
        }
        Err(Error::invalid(
            "shard",
            format!("{}/{}", shard.index, shard.count),
            &format!(
                "the study has {units} units (model × objective × class × speed): give at most {units} shards"
            ),
        ))
    }

    /// The road classes of the schedule, the roads' own class first.
    pub fn classes(&self) -> Vec<RoadClass> {
        match self.study.classes.is_empty() {
            true => vec![self.road.class],
            false => self.study.classes.clone(),
        }
    }

    /// The schedule's slots in study order, class-major: (speed index, class). With one class
    /// slot i is speed i, as in a study without classes (the same seeds).
    pub fn slots(&self) -> Vec<(usize, RoadClass)> {
        self.classes()
            .into_iter()
            .flat_map(|c| (0..self.speeds.values.len()).map(move |s| (s, c)))
            .collect()
    }

    /// Several classes scale the ladder's PSD of random or phase-file roads: they mean nothing
    /// for a custom PSD or a measured profile, and the rounds and fronts run one class.
    fn validate_classes(&self) -> Result<()> {
        let classes = &self.study.classes;
        if classes.is_empty() {
            return Ok(());
        }
        let names: Vec<String> = classes.iter().map(|c| format!("{c:?}")).collect();
        let list = names.join(",");
        let bad = |why: &str| Err(Error::invalid("class", &list, why));
        if classes.first() != Some(&self.road.class) {
            return bad("the first class of the list must be the road's class (road.class)");
        }
        if (1..classes.len()).any(|i| classes[..i].contains(&classes[i])) {
            return bad("names a class twice");
        }
        if self.road.custom.is_some() {
            return bad("several classes scale the ISO 8608 ladder: not with a custom PSD (--psd-s0 and the like)");
        }
        if self.road.profile_file.is_some() {
            return bad("a measured profile (--road-profile) has no class: give one class or none");
        }
        if self.study.target_ci.is_some() {
            return bad("--target-ci runs one class: run the classes one at a time");
        }
        if self.study.objective == Objectives::Pareto {
            return bad("--objective pareto runs one class: run the classes one at a time");
        }
        Ok(())
    }

    /// Only a study spans several classes: the other commands refuse a list.
    pub fn one_class(&self) -> Result<()> {
        match self.study.classes.len() > 1 {
            true => Err(Error::invalid(
                "class",
                format!("{} classes", self.study.classes.len()),
                "only `suspgpu run` spans several road classes: give one",
            )),
            false => Ok(()),
        }
    }

    /// A front needs two different objectives.
    fn validate_pareto(&self) -> Result<()> {
        let [a, b] = self.study.pareto_objectives;
        if a == b {
            return Err(Error::invalid(
                "pareto-objectives",
                format!("{},{}", a.name(), b.name()),
                "must be two different objectives",
            ));
        }
        Ok(())
    }

    /// Brent's search sees only the cost, so it cannot keep a limit: constraints need the GA.
    fn validate_constraints(&self) -> Result<()> {
        self.constraints.validate()?;
        if self.search.optimizer == OptimizerKind::Brent && !self.constraints.is_empty() {
            return Err(Error::invalid(
                "optimizer",
                "brent",
                "cannot keep --max-travel-rms, --max-travel-peak or --max-lift-off (it searches on the cost alone): use --optimizer ga",
            ));
        }
        Ok(())
    }

    /// `target_ci` needs what it adds rounds of: random roads, an interval (stiffness genome,
    /// bootstrap resamples) and room to grow within `max_roads`.
    fn validate_target(&self) -> Result<()> {
        let Some(pct) = self.study.target_ci else {
            return Ok(());
        };
        if !(pct > 0.0 && pct <= 100.0) {
            return Err(Error::invalid("target-ci", pct, "must be in (0, 100] %"));
        }
        let why = if self.search.genome != Genome::Stiffness {
            Some("the interval exists for the stiffness genome only: use --genome stiffness")
        } else if self.search.bootstrap == 0 {
            Some("needs bootstrap resamples: use --bootstrap 200 or more")
        } else if self.road.phases_file.is_some() || self.road.profile_file.is_some() {
            Some("adds random realisations: not with --road-phases or --road-profile")
        } else {
            None
        };
        if let Some(why) = why {
            return Err(Error::invalid("target-ci", pct, why));
        }
        let r = self.road.realisations;
        if self.study.max_roads < r || self.study.max_roads > 1_000_000 {
            return Err(Error::invalid(
                "max-roads",
                self.study.max_roads,
                &format!("must be between --roads ({r}) and 1000000"),
            ));
        }
        Ok(())
    }

    /// This configuration at the speeds `ids` (indices into its speeds).
    pub fn with_speeds(&self, ids: &[usize]) -> Result<Config> {
        Ok(Config {
            speeds: self.speeds.subset(ids)?,
            ..self.clone()
        })
    }

    /// The design parameters `model`'s genome varies, with their bounds.
    /// The half car's at each axle, k_f, k_r first, each gene's front beside its rear.
    pub fn genes(&self, model: Model) -> Result<Vec<DesignGene>> {
        let genes = self.search.genes(model, self.law_of(model)?)?;
        Ok(match self.vehicle_kind {
            VehicleKind::QuarterCar => genes,
            VehicleKind::HalfCar => genes
                .into_iter()
                .flat_map(|g| Position::BOTH.map(|a| g.at(a)))
                .collect(),
        })
    }

    /// The design of this configuration's vehicle with suspension stiffness `ks` (N/m) and the
    /// car's damping at every corner: the base a study's genes replace, and its classic design.
    pub fn vehicle_design(&self, ks: f64) -> VehicleDesign {
        let corner = self.vehicle.design(ks);
        match self.vehicle_kind {
            VehicleKind::QuarterCar => VehicleDesign::QuarterCar(corner),
            VehicleKind::HalfCar => VehicleDesign::HalfCar(HalfCarDesign { axles: [corner; 2] }),
        }
    }

    /// The control law `model` runs under: the MR model's [`Config::law`]; the linear model has
    /// none.
    pub fn law_of(&self, model: Model) -> Result<Option<ControlLaw>> {
        match model {
            Model::Mr => self.law(),
            Model::Linear => Ok(None),
        }
    }

    /// The control law one simulation runs (None: the fixed damper). Several laws are a
    /// comparison, run law by law through [`Config::with_law`]: asking one simulation for them
    /// is an error.
    pub fn law(&self) -> Result<Option<ControlLaw>> {
        match self.control.as_slice() {
            [] => Ok(None),
            [law] => Ok(Some(*law)),
            many => Err(Error::invalid(
                "control",
                laws_text::names(many),
                "one simulation runs one law: several are compared by `suspgpu run` only",
            )),
        }
    }

    /// This configuration under the one law `law`, its gains optimised with k_s
    /// (`stiffness-control`).
    pub fn with_law(&self, law: ControlLaw) -> Config {
        let mut one = self.clone();
        one.control = vec![law];
        one.search.genome = Genome::StiffnessControl;
        one
    }

    /// Why `model` under this configuration's law would not run design parameter `p` at
    /// `value` (None where it runs as given): a parameter it does not read, or a voltage past
    /// v_max, which the law would clip.
    pub fn unrun(&self, model: Model, p: Parameter, value: f64) -> Result<Option<String>> {
        let law = self.law_of(model)?;
        if let Some(why) = unread(model, law, p) {
            return Ok(Some(why));
        }
        let v_max = self.spencer.v_max;
        Ok((p == Parameter::Voltage && value > v_max).then(|| {
            format!(
                "must be at most v_max = {} V (the law clips it)",
                num(v_max)
            )
        }))
    }

    /// The design parameters `model` under this configuration's law reads, k_s first: the
    /// genes a design table's results carry.
    pub fn genes_read(&self, model: Model) -> Result<Vec<Parameter>> {
        let law = self.law_of(model)?;
        Ok((Parameter::ALL.into_iter())
            .filter(|&p| unread(model, law, p).is_none())
            .collect())
    }

    /// [`Config::unrun`] as the error that names the parameter by its flag (`c`, `damper-scale`,
    /// ...): for a design parameter given on the command line or as a keyword.
    pub fn refuse_unrun(&self, model: Model, p: Parameter, value: f64) -> Result<()> {
        match self.unrun(model, p, value)? {
            Some(why) => Err(Error::invalid(&p.name().replace('_', "-"), value, &why)),
            None => Ok(()),
        }
    }

    /// The MR model's damper: Spencer's under the control law, else the fixed one.
    pub fn mr_damper(&self) -> Result<BoucWen> {
        match self.law()? {
            Some(law) => Ok(self.spencer.damper(law)),
            None => self.damper(),
        }
    }

    /// The vehicle `vehicle_kind` names, with its settings.
    pub fn vehicle_model(&self) -> crate::model::Vehicle {
        match self.vehicle_kind {
            VehicleKind::QuarterCar => crate::model::Vehicle::QuarterCar(self.vehicle.clone()),
            VehicleKind::HalfCar => crate::model::Vehicle::HalfCar(self.half_car.clone()),
        }
    }

    /// The time-domain scenario of `model` on `roads`.
    pub fn scenario(&self, model: Model, roads: Arc<RoadSet>) -> Result<Scenario> {
        Ok(Scenario {
            model,
            vehicle: self.vehicle_model(),
            damper: match model {
                Model::Linear => self.damper()?,
                Model::Mr => self.mr_damper()?,
            },
            speeds: self.speeds.values.clone(),
            roads,
            length: self.road.length,
            warmup: self.road.warmup,
            integrator: self.integration.integrator,
            dt_max: self.integration.dt_max(self.law_of(model)?),
            road_scale: Vec::new(),
        })
    }
}

/// A setting that does something only in some configurations.
pub(crate) struct Setting {
    /// The flag that gives it, as the error names it.
    flag: &'static str,
    /// The value the error shows.
    value: fn(&Config) -> String,
    /// Whether it differs from its default.
    set: fn(&Config) -> bool,
    /// Why it does nothing in this configuration (None: it is used).
    unused: fn(&Config) -> Option<String>,
}

/// The damper settings every command reads: the Spencer damper's exist for a control law.
fn car_settings() -> [Setting; 2] {
    let no_law = |c: &Config| {
        c.control.is_empty().then(|| {
            "[spencer] sets the damper a control law commands: give --control LAW, or drop it"
                .to_string()
        })
    };
    [
        Setting {
            flag: "control-period",
            value: |c| num(c.spencer.control_period).to_string(),
            set: |c| c.spencer.control_period != Spencer::default().control_period,
            unused: no_law,
        },
        Setting {
            flag: "spencer",
            value: |_| "(a [spencer] value)".into(),
            set: |c| {
                let d = Spencer::default();
                let period = d.control_period;
                Spencer {
                    control_period: period,
                    ..c.spencer.clone()
                } != d
            },
            unused: no_law,
        },
    ]
}

/// The study settings that only some studies use.
fn study_settings() -> [Setting; 7] {
    [
        Setting {
            flag: "weights",
            value: |c| format!("{},{}", num(c.weights.comfort), num(c.weights.road_holding)),
            set: |c| {
                let (w, paper) = (c.weights, Weights::default());
                (w.comfort, w.road_holding) != (paper.comfort, paper.road_holding)
            },
            unused: |c| {
                let own = match c.study.objective {
                    Objectives::Custom => return None,
                    Objectives::Comfort => "1,0",
                    Objectives::Tyre => "0,1",
                    _ => "the paper's 0.15,0.85",
                };
                Some(format!(
                    "w1,w2 weigh the custom objective (which --weights alone implies), and --objective {} runs its own ({own}): drop one of them",
                    name(c.study.objective)
                ))
            },
        },
        Setting {
            flag: "control",
            value: |c| laws_text::names(&c.control),
            set: |c| !c.control.is_empty(),
            unused: |c| {
                (c.study.models == Models::Linear).then(|| {
                    "a control law commands the MR model's damper, and --model linear has none: use --model mr or both".to_string()
                })
            },
        },
        Setting {
            flag: "c",
            value: |c| num(c.vehicle.damping).to_string(),
            set: |c| c.vehicle.damping != QuarterCar::default().damping,
            unused: |c| {
                (c.study.models == Models::Mr)
                    .then(|| unread(Model::Mr, None, Parameter::Damping))
                    .flatten()
            },
        },
        Setting {
            flag: "max-roads",
            value: |c| c.study.max_roads.to_string(),
            set: |c| c.study.max_roads != StudyConfig::default().max_roads,
            unused: |c| {
                c.study.target_ci.is_none().then(|| {
                    "is the most roads the rounds of --target-ci reach; without --target-ci the study runs --roads".to_string()
                })
            },
        },
        Setting {
            flag: "pareto-objectives",
            value: |c| c.study.pareto_objectives.map(|o| o.name()).join(","),
            set: |c| c.study.pareto_objectives != StudyConfig::default().pareto_objectives,
            unused: |c| {
                (c.study.objective != Objectives::Pareto).then(|| {
                    format!(
                        "are the axes of --objective pareto's fronts, and --objective {} draws none",
                        name(c.study.objective)
                    )
                })
            },
        },
        Setting {
            flag: "linear-method",
            value: |c| c.study.linear_method.name().to_string(),
            set: |c| c.study.linear_method != StudyConfig::default().linear_method,
            unused: |c| {
                (c.study.models == Models::Mr).then(|| {
                    "is the linear model's evaluation, and --model mr runs the MR model alone (always in the time domain)".to_string()
                })
            },
        },
        Setting {
            flag: "no-polish",
            value: |_| "(polish = false)".into(),
            set: |c| !c.search.polish,
            unused: |c| {
                (c.search.optimizer == OptimizerKind::Brent).then(|| {
                    "the polish refines the GA's best by Brent's method, and --optimizer brent is Brent's method already".to_string()
                })
            },
        },
    ]
}

/// A choice's name as the command line spells it.
pub(crate) fn name(v: impl clap::ValueEnum) -> String {
    v.to_possible_value()
        .map_or(String::new(), |p| p.get_name().to_string())
}

/// The design's genes as a message names them: k_s with c (linear) or the damper scale (MR).
pub fn describe(model: Model, d: &Design) -> String {
    match model {
        Model::Linear => format!("the design k_s = {:e} N/m, c = {:e} N s/m", d.ks, d.damping),
        Model::Mr => format!(
            "the design k_s = {:e} N/m, damper scale {:e}",
            d.ks, d.damper_scale
        ),
    }
}

/// [`describe`] for either vehicle: the half car's genes per axle, front/rear.
pub fn describe_vehicle(model: Model, d: &VehicleDesign) -> String {
    match d {
        VehicleDesign::QuarterCar(d) => describe(model, d),
        VehicleDesign::HalfCar(h) => {
            let [f, r] = h.axles;
            match model {
                Model::Linear => format!(
                    "the design k_f/k_r = {:e}/{:e} N/m, c_f/c_r = {:e}/{:e} N s/m",
                    f.ks, r.ks, f.damping, r.damping
                ),
                Model::Mr => format!(
                    "the design k_f/k_r = {:e}/{:e} N/m, damper scale {:e}/{:e} (front/rear)",
                    f.ks, r.ks, f.damper_scale, r.damper_scale
                ),
            }
        }
    }
}

/// Every corner of the box `genes` spans, from `base`: 2^genes designs.
fn corners(genes: &[DesignGene], base: VehicleDesign) -> Vec<VehicleDesign> {
    genes.iter().fold(vec![base], |designs, g| {
        designs
            .iter()
            .flat_map(|d| [g.low, g.high].map(|x| d.with(g, x)))
            .collect()
    })
}
