//! Quarter-car parameters (MODEL.md §1).

use super::HalfCar;
use crate::error::{num, positive, Error, Result};
use serde::{Deserialize, Serialize};

/// Which suspension model a trajectory integrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// Linear spring and viscous damper (paper eq. 1-2).
    Linear,
    /// Linear spring in parallel with an MR damper (modified Bouc-Wen).
    Mr,
}

impl Model {
    pub fn name(self) -> &'static str {
        match self {
            Model::Linear => "linear",
            Model::Mr => "mr",
        }
    }
}

/// Which vehicle a run models: the quarter car (MODEL.md §1, the default) or the half car in
/// its pitch plane (§9).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum VehicleKind {
    #[default]
    QuarterCar,
    HalfCar,
}

impl VehicleKind {
    pub fn name(self) -> &'static str {
        match self {
            VehicleKind::QuarterCar => "quarter-car",
            VehicleKind::HalfCar => "half-car",
        }
    }

    /// Corners that meet the road: the quarter car's one, the half car's front and rear.
    pub fn corners(self) -> usize {
        match self {
            VehicleKind::QuarterCar => 1,
            VehicleKind::HalfCar => 2,
        }
    }
}

/// The fixed part of the vehicle a batch integrates; the kind decides how many corners its
/// designs have (one, or front and rear).
#[derive(Clone, Debug, PartialEq)]
pub enum Vehicle {
    QuarterCar(QuarterCar),
    HalfCar(HalfCar),
}

impl Vehicle {
    pub fn kind(&self) -> VehicleKind {
        match self {
            Vehicle::QuarterCar(_) => VehicleKind::QuarterCar,
            Vehicle::HalfCar(_) => VehicleKind::HalfCar,
        }
    }

    pub fn validate(&self) -> Result<()> {
        match self {
            Vehicle::QuarterCar(car) => car.validate(),
            Vehicle::HalfCar(car) => car.validate(),
        }
    }
}

/// The fixed part of the quarter car. SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuarterCar {
    /// Sprung (body) mass, kg.
    pub sprung_mass: f64,
    /// Unsprung (wheel) mass, kg.
    pub unsprung_mass: f64,
    /// Tyre stiffness, N/m (the paper's table writes N s/m; it is a stiffness).
    pub tyre_stiffness: f64,
    /// Linear damping c, N s/m: the linear model's damper wherever c is not a design gene
    /// (the study's fixed genes and classic design, a design table without a `c` column).
    pub damping: f64,
}

impl Default for QuarterCar {
    fn default() -> Self {
        QuarterCar {
            sprung_mass: 375.0,
            unsprung_mass: 60.0,
            tyre_stiffness: 200_000.0,
            damping: Design::default().damping,
        }
    }
}

impl QuarterCar {
    pub fn validate(&self) -> Result<()> {
        positive("sprung_mass", self.sprung_mass, "kg")?;
        positive("unsprung_mass", self.unsprung_mass, "kg")?;
        positive("tyre_stiffness", self.tyre_stiffness, "N/m")?;
        crate::error::non_negative("damping", self.damping, "N s/m")
    }

    /// The design with stiffness `ks`, this car's damping c and the published MR damper.
    pub fn design(&self, ks: f64) -> Design {
        Design {
            ks,
            damping: self.damping,
            ..Design::default()
        }
    }

    /// Static wheel load (m_s + m_u) g, N: a dynamic tyre load above it lifts the tyre off.
    pub fn static_wheel_load(&self) -> f64 {
        (self.sprung_mass + self.unsprung_mass) * super::GRAVITY
    }

    /// Ride frequency with suspension stiffness `ks` (N/m), Hz: the body's natural frequency
    /// on the suspension and tyre in series, (1/2π) sqrt(k_s k_t / ((k_s + k_t) m_s)).
    pub fn ride_frequency(&self, ks: f64) -> f64 {
        let series = ks * self.tyre_stiffness / (ks + self.tyre_stiffness);
        (series / self.sprung_mass).sqrt() / (2.0 * std::f64::consts::PI)
    }
}

/// The designed (optimised) parameters of one candidate suspension.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// Suspension stiffness k_s, N/m.
    pub ks: f64,
    /// Linear damping c, N s/m (linear model only).
    pub damping: f64,
    /// Factor on the MR damper's α, c0 and c1 (MR model only; 1 = the published damper).
    pub damper_scale: f64,
    /// Command voltage v of the passive control law, V (a Spencer damper only).
    pub voltage: f64,
    /// Gain G of the continuous laws, V s/m: volts per m/s of the demand velocity.
    pub control_gain: f64,
    /// Blend σ of the hybrid law: 1 is skyhook, 0 groundhook.
    pub blend: f64,
}

impl Default for Design {
    fn default() -> Self {
        Design {
            ks: 16_000.0,
            damping: 1_425.0,
            damper_scale: 1.0,
            voltage: 0.0,
            control_gain: 50.0,
            blend: 0.5,
        }
    }
}

impl Design {
    pub fn validate(&self) -> Result<()> {
        positive("ks", self.ks, "N/m")?;
        crate::error::non_negative("c", self.damping, "N s/m")?;
        positive("damper_scale", self.damper_scale, "(dimensionless)")?;
        crate::error::non_negative("voltage", self.voltage, "V")?;
        crate::error::non_negative("control_gain", self.control_gain, "V s/m")?;
        if !(0.0..=1.0).contains(&self.blend) {
            return Err(Error::invalid("blend", self.blend, "must be in [0, 1]"));
        }
        Ok(())
    }

    /// A design with another stiffness.
    pub fn with_ks(self, ks: f64) -> Self {
        Design { ks, ..self }
    }

    /// The value of one design parameter.
    pub fn get(&self, p: Parameter) -> f64 {
        match p {
            Parameter::Stiffness => self.ks,
            Parameter::Damping => self.damping,
            Parameter::DamperScale => self.damper_scale,
            Parameter::Voltage => self.voltage,
            Parameter::ControlGain => self.control_gain,
            Parameter::Blend => self.blend,
        }
    }

    /// This design with one parameter changed.
    pub fn with(mut self, p: Parameter, value: f64) -> Self {
        *match p {
            Parameter::Stiffness => &mut self.ks,
            Parameter::Damping => &mut self.damping,
            Parameter::DamperScale => &mut self.damper_scale,
            Parameter::Voltage => &mut self.voltage,
            Parameter::ControlGain => &mut self.control_gain,
            Parameter::Blend => &mut self.blend,
        } = value;
        self
    }
}

/// A parameter of [`Design`] that an optimiser may vary (a gene).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Parameter {
    /// Suspension stiffness k_s, N/m.
    #[serde(rename = "ks")]
    Stiffness,
    /// Linear damping c, N s/m.
    #[serde(rename = "c")]
    Damping,
    /// Factor on the MR damper's α, c0 and c1.
    #[serde(rename = "damper_scale")]
    DamperScale,
    /// Command voltage of the passive control law, V.
    #[serde(rename = "voltage")]
    Voltage,
    /// Gain of the continuous control laws, V s/m.
    #[serde(rename = "control_gain")]
    ControlGain,
    /// Blend σ of the hybrid law.
    #[serde(rename = "blend")]
    Blend,
}

impl Parameter {
    pub const ALL: [Parameter; 6] = [
        Parameter::Stiffness,
        Parameter::Damping,
        Parameter::DamperScale,
        Parameter::Voltage,
        Parameter::ControlGain,
        Parameter::Blend,
    ];

    /// Short name, as in the configuration and results.json.
    pub fn name(self) -> &'static str {
        match self {
            Parameter::Stiffness => "ks",
            Parameter::Damping => "c",
            Parameter::DamperScale => "damper_scale",
            Parameter::Voltage => "voltage",
            Parameter::ControlGain => "control_gain",
            Parameter::Blend => "blend",
        }
    }

    /// Column name with its unit, the same in every CSV file.
    pub fn column(self) -> &'static str {
        match self {
            Parameter::Stiffness => "ks_n_per_m",
            Parameter::Damping => "c_ns_per_m",
            Parameter::DamperScale => "damper_scale",
            Parameter::Voltage => "voltage_v",
            Parameter::ControlGain => "control_gain_v_s_per_m",
            Parameter::Blend => "blend",
        }
    }
}

/// Rejects a stiffness range that is empty or not positive.
pub fn check_bounds(name: &str, low: f64, high: f64) -> Result<()> {
    if !(low.is_finite() && high.is_finite() && low < high) {
        return Err(Error::invalid(
            name,
            format!("[{}, {}]", num(low), num(high)),
            "needs finite bounds with min < max",
        ));
    }
    Ok(())
}
