//! What makes a Bouc-Wen damper semi-active (MODEL.md §12): the control law that chooses the
//! command voltage, and the field's slopes, coil lag, voltage range and control period that a
//! [`super::BoucWen`] carries in its `semiactive` field. Spencer's published values are in
//! [`super::spencer`].

use super::vehicle::{Model, Parameter};
use crate::error::{non_negative, positive, Error, Result};
use serde::{Deserialize, Serialize};

/// How the command voltage v is chosen from the state (where the controller samples, never per
/// step).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ControlLaw {
    /// A constant voltage (a design gene): the passive MR damper at one field.
    Passive,
    /// On-off skyhook: v_max when ż_s (ż_s − ż_u) > 0, else 0.
    Skyhook,
    /// Continuous skyhook: v = min(G |ż_s|, v_max) when ż_s (ż_s − ż_u) > 0, else 0.
    SkyhookContinuous,
    /// On-off groundhook: v_max when −ż_u (ż_s − ż_u) > 0, else 0.
    Groundhook,
    /// Continuous hybrid: the demand velocity d = σ ż_s − (1 − σ) ż_u, v = min(G |d|, v_max)
    /// when d (ż_s − ż_u) > 0, else 0.
    Hybrid,
}

impl ControlLaw {
    pub fn name(self) -> &'static str {
        match self {
            ControlLaw::Passive => "passive",
            ControlLaw::Skyhook => "skyhook",
            ControlLaw::SkyhookContinuous => "skyhook-continuous",
            ControlLaw::Groundhook => "groundhook",
            ControlLaw::Hybrid => "hybrid",
        }
    }

    /// The design parameters the law reads: the genes `--genome stiffness-control` adds to k_s.
    pub fn gains(self) -> &'static [Parameter] {
        match self {
            ControlLaw::Passive => &[Parameter::Voltage],
            ControlLaw::Skyhook | ControlLaw::Groundhook => &[],
            ControlLaw::SkyhookContinuous => &[Parameter::ControlGain],
            ControlLaw::Hybrid => &[Parameter::ControlGain, Parameter::Blend],
        }
    }

    /// Every law, in the order of the WGSL `LAW` constant (1-based there; 0 is the fixed damper).
    pub const ALL: [ControlLaw; 5] = [
        ControlLaw::Passive,
        ControlLaw::Skyhook,
        ControlLaw::SkyhookContinuous,
        ControlLaw::Groundhook,
        ControlLaw::Hybrid,
    ];
}

/// Why `model` under `law` (None: the fixed damper) does not read design parameter `p`, or None
/// where it does: a value it does not read would be reported as if it had run.
pub fn unread(model: Model, law: Option<ControlLaw>, p: Parameter) -> Option<String> {
    let gains = law.map_or(&[][..], ControlLaw::gains);
    match (model, p) {
        (_, Parameter::Stiffness)
        | (Model::Linear, Parameter::Damping)
        | (Model::Mr, Parameter::DamperScale) => None,
        (Model::Mr, Parameter::Damping) => Some(
            "the MR model's damping is the damper's (scale it with damper_scale); c applies to the linear model".into(),
        ),
        (Model::Linear, Parameter::DamperScale) => {
            Some("scales the MR damper; the linear model's damping is c".into())
        }
        (Model::Linear, _) => Some(format!(
            "is a setting of the {} law, and the linear model has no control law: use --model mr --control LAW",
            readers(p)
        )),
        (Model::Mr, _) if gains.contains(&p) => None,
        (Model::Mr, _) => Some(format!(
            "is a setting of the {} law, and {}",
            readers(p),
            match law {
                None => "the MR model has none without --control".to_string(),
                Some(l) => format!("{} reads {}", l.name(), names(l.gains())),
            }
        )),
    }
}

/// The laws that read `p`: `skyhook-continuous or hybrid`.
fn readers(p: Parameter) -> String {
    let laws: Vec<&str> = (ControlLaw::ALL.iter())
        .filter(|l| l.gains().contains(&p))
        .map(|l| l.name())
        .collect();
    laws.join(" or ")
}

/// `control_gain and blend`, or `no setting`.
fn names(params: &[Parameter]) -> String {
    match params.is_empty() {
        true => "no setting".into(),
        false => params
            .iter()
            .map(|p| p.name())
            .collect::<Vec<_>>()
            .join(" and "),
    }
}

/// What the field adds to a [`BoucWen`] damper whose α, c0, c1 are the zero-field values αa,
/// c0a, c1a: the slopes, the coil lag, the voltage range and the law that commands it. SI.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Semiactive {
    pub law: ControlLaw,
    /// αb, N/(m V).
    pub alpha_b: f64,
    /// c0b, N s/(m V).
    pub c0_b: f64,
    /// c1b, N s/(m V).
    pub c1_b: f64,
    /// Coil rate η, 1/s.
    pub eta: f64,
    /// Largest command voltage v_max, V.
    pub v_max: f64,
    /// Control period T_c, s: the digital controller samples the state and holds its command
    /// until the next sample (zero-order hold).
    pub control_period: f64,
}

/// Longest control period, s: a controller slower than 1 Hz does not control a suspension.
const MAX_CONTROL_PERIOD: f64 = 1.0;

/// How close T_c / dt_max must be to a whole number, relative.
const PERIOD_STEPS_TOLERANCE: f64 = 1e-6;

impl Semiactive {
    pub fn validate(&self) -> Result<()> {
        non_negative("spencer alpha_b", self.alpha_b, "N/(m V)")?;
        non_negative("spencer c0_b", self.c0_b, "N s/(m V)")?;
        non_negative("spencer c1_b", self.c1_b, "N s/(m V)")?;
        positive("spencer eta", self.eta, "1/s")?;
        positive("spencer v_max", self.v_max, "V")?;
        positive("control period", self.control_period, "s")?;
        if self.control_period > MAX_CONTROL_PERIOD {
            return Err(Error::invalid(
                "control period",
                format!("{:e} s", self.control_period),
                &format!("must be at most {MAX_CONTROL_PERIOD} s"),
            ));
        }
        Ok(())
    }

    /// Steps m of the largest step `dt_max` (s) per control period: the controller samples
    /// every m steps, so a grid step dt <= dt_max samples every m dt. Refused unless T_c is a
    /// whole number of steps, so that the samples fall on step boundaries.
    pub fn period_steps(&self, dt_max: f64) -> Result<u64> {
        self.validate()?;
        let ratio = self.control_period / dt_max;
        let m = ratio.round();
        // Written so that a NaN or infinite ratio is refused too.
        if !(m >= 1.0 && (ratio - m).abs() <= PERIOD_STEPS_TOLERANCE * m) {
            return Err(Error::invalid(
                "control period",
                format!("{:e} s", self.control_period),
                &format!("must be a whole number of steps of {dt_max:e} s"),
            ));
        }
        Ok(m as u64)
    }
}
