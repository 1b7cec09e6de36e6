//! Flags shared by the commands that drive the car over roads; each overrides the config file.

use crate::config::{AxleSettings, Config, HalfCarSettings, Speeds};
use crate::error::{Error, Result};
use crate::model::half_car::{FRONT, REAR};
use crate::model::objective::Comfort;
use crate::model::road::{Harmonics, PsdConvention};
use crate::model::{RoadClass, RoadPsd, VehicleKind, Weights};
use crate::sim::{Integrator, Precision};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct PhysicsArgs {
    /// TOML configuration file (`suspgpu config --default` prints one); flags override it.
    #[arg(help_heading = "Setup", long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Speeds, m/s: start:end[:step] (step 5 by default) or a comma list.
    #[arg(help_heading = "Setup", long, allow_hyphen_values = true)]
    pub speeds: Option<String>,
    /// Road class (ISO 8608 ladder A..H: S(Ω0) = 16e-6 m³ × 4^k); `run` takes a list A,B,C
    /// (a schedule over speed × class, the roads of every class from the same phases).
    #[arg(help_heading = "Road", long, value_parser = parse_class, value_delimiter = ',')]
    pub class: Option<Vec<RoadClass>>,
    /// PSD convention the class refers to.
    #[arg(help_heading = "Road", long, value_enum)]
    pub psd: Option<PsdConvention>,
    /// Custom PSD: S(Ω0) in m³ (with --psd-omega0, --psd-n1, --psd-n2; unset ones from --psd).
    #[arg(
        help_heading = "Road",
        long,
        value_name = "M3",
        allow_hyphen_values = true
    )]
    pub psd_s0: Option<f64>,
    /// Custom PSD: reference spatial frequency Ω0, cycles/m.
    #[arg(
        help_heading = "Road",
        long,
        value_name = "CYCLES_PER_M",
        allow_hyphen_values = true
    )]
    pub psd_omega0: Option<f64>,
    /// Custom PSD: exponent below Ω0.
    #[arg(help_heading = "Road", long, allow_hyphen_values = true)]
    pub psd_n1: Option<f64>,
    /// Custom PSD: exponent above Ω0.
    #[arg(help_heading = "Road", long, allow_hyphen_values = true)]
    pub psd_n2: Option<f64>,
    /// Harmonic spacing ΔΩ, cycles/m.
    #[arg(
        help_heading = "Road",
        long,
        value_name = "CYCLES_PER_M",
        allow_hyphen_values = true
    )]
    pub d_omega: Option<f64>,
    /// Number of road harmonics N.
    #[arg(help_heading = "Road", long)]
    pub harmonics: Option<usize>,
    /// Number of road realisations R (common to every design), 1..=1000000; a batch's per-road
    /// metrics (72 B a trajectory) must fit 2 GiB, the roads' tables are taken in 512 MiB chunks.
    #[arg(help_heading = "Road", long)]
    pub roads: Option<usize>,
    /// Seed of the road phases (ChaCha8, portable).
    #[arg(help_heading = "Road", long)]
    pub seed: Option<u64>,
    /// CSV of road phases (radians), one realisation per row, one column per harmonic.
    #[arg(help_heading = "Road", long, value_name = "FILE")]
    pub road_phases: Option<PathBuf>,
    /// CSV of a measured road profile: x_m,z_m, or t_s,x_m,z_m as `road` writes (spacing up to 5 cm).
    #[arg(help_heading = "Road", long, value_name = "FILE")]
    pub road_profile: Option<PathBuf>,
    /// Measured road length, m.
    #[arg(
        help_heading = "Road",
        long,
        value_name = "M",
        allow_hyphen_values = true
    )]
    pub length: Option<f64>,
    /// Road driven before measuring starts, m.
    #[arg(
        help_heading = "Road",
        long,
        value_name = "M",
        allow_hyphen_values = true
    )]
    pub warmup: Option<f64>,
    /// Largest time step, s (default: 1e-3 for exact-w, 2.5e-5 for rk4).
    #[arg(
        help_heading = "Integration",
        long,
        value_name = "S",
        allow_hyphen_values = true
    )]
    pub dt: Option<f64>,
    /// Time integrator.
    #[arg(help_heading = "Integration", long, value_enum)]
    pub integrator: Option<Integrator>,
    /// Floating-point precision of the time-domain kernel.
    #[arg(help_heading = "Integration", long, value_enum)]
    pub precision: Option<Precision>,
    /// The vehicle: the quarter car (--sprung-mass, --unsprung-mass, --tyre-stiffness) or the
    /// half car in its pitch plane (the "Half car" flags, `[half_car]`).
    #[arg(help_heading = "Vehicle", long, value_enum, value_name = "KIND")]
    pub vehicle: Option<VehicleKind>,
    /// Sprung mass m_s, kg.
    #[arg(
        help_heading = "Vehicle",
        long,
        value_name = "KG",
        allow_hyphen_values = true
    )]
    pub sprung_mass: Option<f64>,
    /// Unsprung mass m_u, kg.
    #[arg(
        help_heading = "Vehicle",
        long,
        value_name = "KG",
        allow_hyphen_values = true
    )]
    pub unsprung_mass: Option<f64>,
    /// Tyre stiffness k_t, N/m.
    #[arg(
        help_heading = "Vehicle",
        long,
        value_name = "N_PER_M",
        allow_hyphen_values = true
    )]
    pub tyre_stiffness: Option<f64>,
    /// Linear damping c, N s/m (linear model; a study's fixed and classic value).
    #[arg(
        help_heading = "Vehicle",
        long = "c",
        visible_alias = "damping",
        value_name = "NS_PER_M",
        allow_hyphen_values = true
    )]
    pub damping: Option<f64>,
    #[command(flatten)]
    pub half_car: HalfCarArgs,
    #[command(flatten)]
    pub damper: DamperArgs,
    /// Semi-active control law of the MR model: Spencer et al.'s field-dependent damper
    /// (`[spencer]`) commanded by this law instead of the paper's fixed damper: passive,
    /// skyhook, skyhook-continuous, groundhook or hybrid. `run` takes a comma list or `all`:
    /// each law optimised on the same roads and compared with the best passive design.
    #[arg(help_heading = "MR damper", long, value_name = "LAW[,LAW...]", value_parser = control_arg)]
    pub control: Option<String>,
    /// Control period T_c of the semi-active controller, s: it samples the state and holds its
    /// command (`[spencer] control_period`, default 1e-3 s); a whole number of steps.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "S",
        allow_hyphen_values = true
    )]
    pub control_period: Option<f64>,
    /// Weights w1,w2 of J = w1 J1 + w2 J2.
    #[arg(
        help_heading = "Setup",
        long,
        value_name = "W1,W2",
        allow_hyphen_values = true
    , value_parser = weights_arg)]
    pub weights: Option<Weights>,
    /// What J1 measures: raw, the paper's RMS of m_s z̈_s; wk, m_s a_w with ISO 2631-1's
    /// Wk-weighted RMS acceleration a_w (both N, so the weights keep their meaning).
    #[arg(help_heading = "Setup", long, value_name = "MEASURE")]
    pub comfort: Option<Comfort>,
}

/// The half car's body and wheels (`--vehicle half-car`), each over the config's `[half_car]`.
#[derive(Debug, Clone, Default, Args)]
pub struct HalfCarArgs {
    #[arg(help_heading = "Half car", long, value_name = "KG", allow_hyphen_values = true,
          help = with_default("Body mass m_b (this side of the car), kg", d().half_car.body_mass))]
    pub body_mass: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "KG_M2", allow_hyphen_values = true,
          help = with_default("Body pitch inertia I_p about its centre of mass G, kg m²", d().half_car.pitch_inertia))]
    pub pitch_inertia: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "M", allow_hyphen_values = true,
          help = with_default("a: from G forward to the front axle, m, > 0", d().half_car.a()))]
    pub front_distance: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "M", allow_hyphen_values = true,
          help = with_default("b: from G back to the rear axle, m, > 0", d().half_car.b()))]
    pub rear_distance: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "M", allow_hyphen_values = true,
          help = with_default("Seat position from G, m, positive ahead: where a_w is measured", d().half_car.seat_offset))]
    pub seat_offset: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "KG", allow_hyphen_values = true,
          help = with_default("Front unsprung (wheel) mass, kg", d().half_car.axles[FRONT].unsprung_mass))]
    pub front_unsprung_mass: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "KG", allow_hyphen_values = true,
          help = with_default("Rear unsprung (wheel) mass, kg", d().half_car.axles[REAR].unsprung_mass))]
    pub rear_unsprung_mass: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "N_PER_M", allow_hyphen_values = true,
          help = with_default("Front tyre stiffness, N/m", d().half_car.axles[FRONT].tyre_stiffness))]
    pub front_tyre_stiffness: Option<f64>,
    #[arg(help_heading = "Half car", long, value_name = "N_PER_M", allow_hyphen_values = true,
          help = with_default("Rear tyre stiffness, N/m", d().half_car.axles[REAR].tyre_stiffness))]
    pub rear_tyre_stiffness: Option<f64>,
}

impl HalfCarArgs {
    /// The flags as settings over the config's half car.
    fn settings(&self) -> HalfCarSettings {
        let axle = |unsprung_mass, tyre_stiffness| AxleSettings {
            unsprung_mass,
            tyre_stiffness,
        };
        HalfCarSettings {
            body_mass: self.body_mass,
            pitch_inertia: self.pitch_inertia,
            a: self.front_distance,
            b: self.rear_distance,
            seat_offset: self.seat_offset,
            front: axle(self.front_unsprung_mass, self.front_tyre_stiffness),
            rear: axle(self.rear_unsprung_mass, self.rear_tyre_stiffness),
        }
    }
}

/// The MR damper's modified Bouc-Wen parameters in SI units, each over the config's damper.
#[derive(Debug, Clone, Default, Args)]
pub struct DamperArgs {
    /// MR damper α, N/m.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "N_PER_M",
        allow_hyphen_values = true
    )]
    pub damper_alpha: Option<f64>,
    /// MR damper c0 (viscous damping at large velocity), N s/m.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "NS_PER_M",
        allow_hyphen_values = true
    )]
    pub damper_c0: Option<f64>,
    /// MR damper k0 (stiffness at large velocity), N/m.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "N_PER_M",
        allow_hyphen_values = true
    )]
    pub damper_k0: Option<f64>,
    /// MR damper c1 (viscous damping at low velocity), N s/m.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "NS_PER_M",
        allow_hyphen_values = true
    )]
    pub damper_c1: Option<f64>,
    /// MR damper k1 (accumulator stiffness), N/m.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "N_PER_M",
        allow_hyphen_values = true
    )]
    pub damper_k1: Option<f64>,
    /// MR damper γ, m^-2.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "PER_M2",
        allow_hyphen_values = true
    )]
    pub damper_gamma: Option<f64>,
    /// MR damper β, m^-2.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "PER_M2",
        allow_hyphen_values = true
    )]
    pub damper_beta: Option<f64>,
    /// MR damper A (dimensionless).
    #[arg(help_heading = "MR damper", long, allow_hyphen_values = true)]
    pub damper_a: Option<f64>,
    /// MR damper n (dimensionless; the integrators implement 2).
    #[arg(help_heading = "MR damper", long, allow_hyphen_values = true)]
    pub damper_n: Option<f64>,
    /// MR damper x0 (initial accumulator displacement), m.
    #[arg(
        help_heading = "MR damper",
        long,
        value_name = "M",
        allow_hyphen_values = true
    )]
    pub damper_x0: Option<f64>,
}

impl DamperArgs {
    /// Applies the flags over the config's damper; the result is stored in SI (`[damper]`).
    fn apply(&self, cfg: &mut Config) -> Result<()> {
        let mut d = cfg.damper()?;
        let flags = [
            (&mut d.alpha, self.damper_alpha),
            (&mut d.c0, self.damper_c0),
            (&mut d.k0, self.damper_k0),
            (&mut d.c1, self.damper_c1),
            (&mut d.k1, self.damper_k1),
            (&mut d.gamma, self.damper_gamma),
            (&mut d.beta, self.damper_beta),
            (&mut d.a, self.damper_a),
            (&mut d.n, self.damper_n),
            (&mut d.x0, self.damper_x0),
        ];
        if flags.iter().all(|(_, v)| v.is_none()) {
            return Ok(());
        }
        for (slot, value) in flags {
            set(slot, value);
        }
        cfg.damper = Some(d);
        cfg.damper_paper = None;
        Ok(())
    }
}

/// `--weights w1,w2`.
fn weights_arg(s: &str) -> std::result::Result<Weights, String> {
    parse_weights(s).map_err(|e| e.to_string())
}

/// `--control LAW[,LAW...]` or `all`, checked as the command line is read.
fn control_arg(s: &str) -> std::result::Result<String, String> {
    crate::config::laws_text::parse(s)
        .map(|_| s.to_string())
        .map_err(|e| e.to_string())
}

fn parse_class(s: &str) -> std::result::Result<RoadClass, String> {
    RoadClass::parse(s).map_err(|e| e.to_string())
}

/// Parses `w1,w2`.
pub fn parse_weights(text: &str) -> Result<Weights> {
    let parts: Vec<&str> = text.split(',').collect();
    let bad = || Error::invalid("weights", text, "two numbers w1,w2 >= 0, e.g. 0.15,0.85");
    if parts.len() != 2 {
        return Err(bad());
    }
    let w = |s: &str| s.trim().parse::<f64>().map_err(|_| bad());
    let weights = Weights {
        comfort: w(parts[0])?,
        road_holding: w(parts[1])?,
        ..Weights::default()
    };
    weights.validate()?;
    Ok(weights)
}

/// Reads a TOML file into `T`, naming the file in any error.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> Result<T> {
    let text = crate::error::read_bounded(path, crate::error::MAX_SMALL_INPUT_BYTES)?;
    toml::from_str(&text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        line: e
            .span()
            .map_or(1, |s| text[..s.start].matches('\n').count() + 1),
        message: e.message().to_string(),
    })
}

/// The configuration file (or the defaults) with the flags applied, of one road class.
pub fn load_config(args: &PhysicsArgs) -> Result<Config> {
    let cfg = load_study_config(args)?;
    cfg.one_class()?;
    Ok(cfg)
}

/// The configuration file (or the defaults) with the flags applied: a study's, which may span
/// several road classes.
pub fn load_study_config(args: &PhysicsArgs) -> Result<Config> {
    let mut cfg: Config = match &args.config {
        Some(path) => read_toml(path)?,
        None => Default::default(),
    };
    args.apply(&mut cfg)?;
    Ok(cfg)
}

impl PhysicsArgs {
    /// Applies the flags over `cfg`.
    pub fn apply(&self, cfg: &mut Config) -> Result<()> {
        if let Some(s) = &self.speeds {
            cfg.speeds = Speeds::parse(s)?;
        }
        if let Some(list) = &self.class {
            cfg.road.class = list[0];
            cfg.study.classes = match list.len() {
                1 => Vec::new(),
                _ => list.clone(),
            };
        }
        let road = &mut cfg.road;
        if let Some(p) = self.psd {
            road.psd = p;
        }
        if self.psd_s0.is_some()
            || self.psd_omega0.is_some()
            || self.psd_n1.is_some()
            || self.psd_n2.is_some()
        {
            let base = road.spectrum();
            road.custom = Some(RoadPsd {
                s0: self.psd_s0.unwrap_or(base.s0),
                omega0: self.psd_omega0.unwrap_or(base.omega0),
                n1: self.psd_n1.unwrap_or(base.n1),
                n2: self.psd_n2.unwrap_or(base.n2),
            });
        }
        road.harmonics = Harmonics {
            d_omega: self.d_omega.unwrap_or(road.harmonics.d_omega),
            count: self.harmonics.unwrap_or(road.harmonics.count),
        };
        set(&mut road.realisations, self.roads);
        set(&mut road.seed, self.seed);
        set(&mut road.length, self.length);
        set(&mut road.warmup, self.warmup);
        if self.road_phases.is_some() {
            road.phases_file = self.road_phases.clone();
        }
        if self.road_profile.is_some() {
            road.profile_file = self.road_profile.clone();
        }
        let integ = &mut cfg.integration;
        if self.dt.is_some() {
            integ.dt = self.dt;
        }
        set(&mut integ.integrator, self.integrator);
        set(&mut integ.precision, self.precision);
        set(&mut cfg.vehicle_kind, self.vehicle);
        let half_car = self.half_car.settings();
        half_car.apply(&mut cfg.half_car);
        set(&mut cfg.vehicle.sprung_mass, self.sprung_mass);
        set(&mut cfg.vehicle.unsprung_mass, self.unsprung_mass);
        set(&mut cfg.vehicle.tyre_stiffness, self.tyre_stiffness);
        set(&mut cfg.vehicle.damping, self.damping);
        self.damper.apply(cfg)?;
        if let Some(laws) = &self.control {
            cfg.control = crate::config::laws_text::parse(laws)?;
        }
        set(&mut cfg.spencer.control_period, self.control_period);
        cfg.refuse_unused_in_car(&self.car_flags_given(&half_car))?;
        if let Some(w) = self.weights {
            cfg.weights.comfort = w.comfort;
            cfg.weights.road_holding = w.road_holding;
        }
        set(&mut cfg.weights.comfort_measure, self.comfort);
        cfg.validate()
    }
}

impl PhysicsArgs {
    /// The flags given of the settings only some cars use, as
    /// [`Config::refuse_unused_in_car`] names them (`half_car`: this command line's half-car
    /// flags).
    fn car_flags_given(&self, half_car: &HalfCarSettings) -> Vec<&'static str> {
        let own = [
            ("sprung-mass", self.sprung_mass),
            ("unsprung-mass", self.unsprung_mass),
            ("tyre-stiffness", self.tyre_stiffness),
            ("control-period", self.control_period),
        ];
        let half_car = half_car.values().map(|v| (v.flag, v.value));
        (own.into_iter().chain(half_car))
            .filter_map(|(flag, value)| value.map(|_| flag))
            .collect()
    }
}

/// The configuration's defaults, which the help shows.
pub(super) fn d() -> Config {
    Config::default()
}

/// `text [default: value]`, the value from the configuration's defaults.
pub(super) fn with_default(text: &str, value: impl std::fmt::Display) -> String {
    format!("{text} [default: {value}]")
}

fn set<T>(slot: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *slot = v;
    }
}

/// Which evaluator runs the time-domain batches.
#[derive(Debug, Clone, Args)]
pub struct BackendArgs {
    /// auto: a hardware GPU, else a software one (lavapipe), else the CPU; also SUSPGPU_BACKEND.
    #[arg(help_heading = "Backend", long, value_enum)]
    pub backend: Option<crate::eval::select::Backend>,
    /// Use the GPU adapter whose name contains this (case-insensitive).
    #[arg(help_heading = "Backend", long, value_name = "SUBSTRING")]
    pub adapter: Option<String>,
}

impl BackendArgs {
    /// Opens the evaluator; the line says which backend runs and why.
    pub fn open(&self, precision: Precision) -> Result<(Box<dyn crate::eval::Evaluator>, String)> {
        let backend = crate::eval::select::Backend::resolve(self.backend)?;
        crate::eval::select::open(backend, self.adapter.as_deref(), precision)
    }
}
