//! The resolved configuration of an evaluation or a study: what `--config study.toml` holds and
//! what the flags override. One struct, validated once, so every command sees the same values.

use crate::batch::Scenario;
use crate::error::{Error, Result};
use crate::model::damper::PaperBoucWen;
use crate::model::road::{read_phases, read_profile, Harmonics, PsdConvention};
use crate::model::{BoucWen, Model, QuarterCar, RoadClass, RoadPsd, RoadSet, Weights};
use crate::sim::{Integrator, Precision};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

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
            let count = ((end - start) / step + 1e-9).floor() as usize + 1;
            if count > 10_000 {
                return Err(bad("more than 10000 speeds"));
            }
            (0..count).map(|i| start + i as f64 * step).collect()
        } else {
            text.split(',').map(num).collect::<Result<Vec<_>>>()?
        };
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
    /// CSV of a measured profile x_m,z_m (one realisation).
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
        self.custom
            .unwrap_or_else(|| RoadPsd::new(self.psd, self.class))
    }

    /// Validates and builds the realisations.
    pub fn build(&self) -> Result<RoadSet> {
        let psd = self.spectrum();
        psd.validate()?;
        self.harmonics.validate()?;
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

    /// The harmonic grid the roads use (the phase file sets the count).
    pub fn harmonics_used(&self, roads: &RoadSet) -> Harmonics {
        Harmonics {
            count: roads.phases.first().map_or(self.harmonics.count, Vec::len),
            ..self.harmonics
        }
    }
}

/// Time integration settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IntegrationConfig {
    pub integrator: Integrator,
    /// Largest step, s; default per integrator (`Integrator::default_dt`).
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
    pub fn dt_max(&self) -> f64 {
        self.dt.unwrap_or_else(|| self.integrator.default_dt())
    }
}

/// Everything about the car, the damper, the roads and the integration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub vehicle: QuarterCar,
    /// Bouc-Wen parameters in SI units.
    pub damper: Option<BoucWen>,
    /// Bouc-Wen parameters in the paper's per-cm units (converted once, here).
    pub damper_paper: Option<PaperBoucWen>,
    pub road: RoadConfig,
    pub integration: IntegrationConfig,
    pub weights: Weights,
    pub speeds: Speeds,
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
        self.vehicle.validate()?;
        self.damper()?.validate()?;
        self.weights.validate()?;
        crate::error::positive("dt", self.integration.dt_max(), "s")
    }

    /// The time-domain scenario of `model` on `roads`.
    pub fn scenario(&self, model: Model, roads: Arc<RoadSet>) -> Result<Scenario> {
        Ok(Scenario {
            model,
            car: self.vehicle.clone(),
            damper: self.damper()?,
            speeds: self.speeds.values.clone(),
            roads,
            length: self.road.length,
            warmup: self.road.warmup,
            integrator: self.integration.integrator,
            dt_max: self.integration.dt_max(),
        })
    }
}
