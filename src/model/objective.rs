//! The objective (MODEL.md §4): per-trajectory metrics and their mean over road realisations.

use crate::error::{non_negative, Error, Result};
use crate::stats;
use serde::{Deserialize, Serialize};

/// What a study minimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Objective {
    /// The paper's J = 0.15 J1 + 0.85 J2.
    Mixed,
    /// Ride comfort alone (J1).
    Comfort,
    /// Road holding alone (J2).
    Tyre,
    /// The configured weights.
    Custom,
}

impl Objective {
    pub fn name(self) -> &'static str {
        match self {
            Objective::Mixed => "mixed",
            Objective::Comfort => "comfort",
            Objective::Tyre => "tyre",
            Objective::Custom => "custom",
        }
    }
}

/// What J1, the ride-comfort term, measures. Both are forces (N), so the weights w1, w2 keep
/// their meaning whichever is chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Comfort {
    /// The paper's RMS of m_s z̈_s.
    #[default]
    Raw,
    /// m_s a_w: the sprung mass times ISO 2631-1's Wk-weighted RMS acceleration.
    Wk,
}

impl Comfort {
    /// J1 under this measure, from the raw and the Wk-weighted RMS sprung-mass force (N).
    pub fn pick(self, raw: f64, weighted: f64) -> f64 {
        match self {
            Comfort::Raw => raw,
            Comfort::Wk => weighted,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Comfort::Raw => "raw",
            Comfort::Wk => "wk",
        }
    }
}

/// Weights of J = w1 J1 + w2 J2, and what J1 measures.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    /// w1, on ride comfort J1 (RMS sprung-mass force).
    pub comfort: f64,
    /// w2, on road holding J2 (RMS tyre dynamic load).
    pub road_holding: f64,
    /// What J1 is: the raw or the Wk-weighted sprung-mass force.
    pub comfort_measure: Comfort,
}

impl Default for Weights {
    /// The paper's mixed objective, w1 = 0.15, w2 = 0.85.
    fn default() -> Self {
        Weights {
            comfort: 0.15,
            road_holding: 0.85,
            comfort_measure: Comfort::Raw,
        }
    }
}

/// Largest weight of J: weights are relative, and J (forces of up to some 1e6 N) times a larger
/// one only comes nearer to overflowing.
pub const MAX_WEIGHT: f64 = 1e6;

impl Weights {
    pub fn validate(&self) -> Result<()> {
        for (name, w) in [
            ("weight w1", self.comfort),
            ("weight w2", self.road_holding),
        ] {
            non_negative(name, w, "")?;
            if w > MAX_WEIGHT {
                return Err(Error::invalid(
                    name,
                    format!("{w:e}"),
                    &format!("weights are relative: at most {MAX_WEIGHT:e} each (scale both down)"),
                ));
            }
        }
        if self.comfort + self.road_holding <= 0.0 {
            return Err(Error::invalid(
                "weights",
                format!("{},{}", self.comfort, self.road_holding),
                "at least one weight must be > 0",
            ));
        }
        Ok(())
    }

    pub fn combine(&self, j1: f64, j2: f64) -> f64 {
        self.comfort * j1 + self.road_holding * j2
    }

    /// J1 of one trajectory under [`Weights::comfort_measure`], N.
    pub fn j1(&self, m: &Metrics) -> f64 {
        self.comfort_measure.pick(m.j1, m.j1_wk)
    }

    /// J of one trajectory, N.
    pub fn of(&self, m: &Metrics) -> f64 {
        self.combine(self.j1(m), m.j2)
    }

    /// The standard error (%) of the improvement of `opt` over `classic` from the paired
    /// per-road differences J_classic,r - J_opt,r (both designs drive the same roads, so this is
    /// far smaller than the standard errors of the two Js); None with one road or when a road
    /// failed.
    pub fn paired_gain_stderr(&self, opt: &[Metrics], classic: &[Metrics]) -> Option<f64> {
        let j = |m: &[Metrics]| -> Vec<Option<f64>> {
            m.iter().map(|x| (!x.failed).then(|| self.of(x))).collect()
        };
        stats::paired_gain_stderr_j(&j(classic), &j(opt))
    }
}

/// What one trajectory measured, over the measured part of the run (after any warm-up).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// RMS sprung-mass force m_s z̈_s, N (continuous-time RMS, trapezoid rule).
    pub j1: f64,
    /// RMS tyre dynamic load k_t (z_u - z_r), N.
    pub j2: f64,
    /// RMS of the Wk-weighted m_s z̈_s, N (= m_s a_w): J1 under [`Comfort::Wk`].
    #[serde(default)]
    pub j1_wk: f64,
    /// ISO 2631-1 a_w: RMS of the Wk-weighted z̈_s, m/s² (trapezoid rule, as J1).
    #[serde(default)]
    pub a_w: f64,
    /// RMS suspension travel x = z_s - z_u, m.
    pub travel_rms: f64,
    /// Peak |x|, m.
    pub travel_peak: f64,
    /// Fraction of time the dynamic tyre load k_t (z_u - z_r) exceeds the static wheel load
    /// (the tyre would leave the road).
    pub lift_off_fraction: f64,
    /// Steps integrated (warm-up included); checked against the expected count.
    pub steps: u64,
    /// True if the trajectory went non-finite or left physical bounds: never averaged in.
    pub failed: bool,
}

/// Mean over realisations of one design at one speed (paper eq. 6-8).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// w1 E[J1] + w2 E[J2], N.
    #[serde(rename = "J", deserialize_with = "crate::serde_float::inf_if_null")]
    pub j: f64,
    /// E[J1], N: of the raw or the weighted force, as the weights' comfort measure says.
    #[serde(rename = "J1", deserialize_with = "crate::serde_float::inf_if_null")]
    pub j1: f64,
    /// E[J2], N.
    #[serde(rename = "J2", deserialize_with = "crate::serde_float::inf_if_null")]
    pub j2: f64,
    /// Standard error of J over the realisations, N (0 with one realisation).
    #[serde(rename = "J_stderr")]
    pub j_stderr: f64,
    /// E[a_w], ISO 2631-1's weighted RMS acceleration, m/s².
    #[serde(default, deserialize_with = "crate::serde_float::inf_if_null")]
    pub a_w: f64,
    /// Mean RMS suspension travel, m.
    pub travel_rms: f64,
    /// Largest |x| over all realisations, m.
    pub travel_peak: f64,
    /// Mean lift-off fraction.
    pub lift_off_fraction: f64,
    /// Realisations that failed (excluded from the means).
    pub failed: usize,
    /// The half car's body and axles (None: the quarter car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<BodySummary>,
}

/// One axle's share of a half car's summary.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AxleSummary {
    /// RMS body acceleration above the axle as a force, m_i RMS(z̈_bi), N: the corner's J1 term.
    pub body_force_rms: f64,
    /// RMS tyre dynamic load, N: the corner's J2 term.
    pub tyre_load_rms: f64,
    /// RMS suspension travel, m.
    pub travel_rms: f64,
    /// Peak travel, m: the largest |x| over the roads (time domain), or the travel exceeded
    /// 0.27 % of the time, the Gaussian peak factor × the RMS (frequency domain).
    pub travel_peak: f64,
    /// Fraction of time the tyre load exceeds the corner's static wheel load (the frequency
    /// domain's Gaussian estimate).
    pub lift_off_fraction: f64,
}

/// What a half car's [`Summary`] holds beyond the car's terms: the half car's summary less
/// the car's terms.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodySummary {
    /// RMS heave acceleration of G, m/s².
    pub heave_rms: f64,
    /// RMS pitch acceleration, rad/s².
    pub pitch_rms: f64,
    /// Front and rear axle.
    pub axles: [AxleSummary; 2],
}

impl Summary {
    /// Means over the realisations that did not fail. J is NaN-free: with every realisation
    /// failed it is +inf, so an optimiser never prefers a failed design.
    pub fn of(metrics: &[Metrics], weights: &Weights) -> Self {
        let ok: Vec<&Metrics> = metrics.iter().filter(|m| !m.failed).collect();
        let failed = metrics.len() - ok.len();
        if ok.is_empty() {
            return Summary {
                j: f64::INFINITY,
                j1: f64::INFINITY,
                j2: f64::INFINITY,
                a_w: f64::INFINITY,
                failed,
                ..Summary::default()
            };
        }
        let field = |f: fn(&Metrics) -> f64| ok.iter().map(|m| f(m)).collect::<Vec<f64>>();
        let j_road: Vec<f64> = ok.iter().map(|m| weights.of(m)).collect();
        let j1_road: Vec<f64> = ok.iter().map(|m| weights.j1(m)).collect();
        Summary {
            j: stats::mean(&j_road),
            j1: stats::mean(&j1_road),
            j2: stats::mean(&field(|m| m.j2)),
            a_w: stats::mean(&field(|m| m.a_w)),
            j_stderr: stats::standard_error(&j_road),
            travel_rms: stats::mean(&field(|m| m.travel_rms)),
            travel_peak: ok.iter().map(|m| m.travel_peak).fold(0.0, f64::max),
            lift_off_fraction: stats::mean(&field(|m| m.lift_off_fraction)),
            failed,
            body: None,
        }
    }
}

impl Summary {
    /// Self, unless every road failed (J is then +inf): that is an error naming `what` (the
    /// design and speed), never a row of inf.
    pub fn require(&self, what: impl FnOnce() -> String) -> Result<&Self> {
        if self.j.is_finite() {
            return Ok(self);
        }
        Err(Error::NoResult(format!(
            "every road ({}) failed for {}: the trajectories went non-finite or the suspension travel passed {} m; try a smoother road (--class, --psd-s0), a smaller --dt or another design",
            self.failed,
            what(),
            TRAVEL_LIMIT
        )))
    }
}

/// Suspension travel beyond which a trajectory is reported as failed, m: no road vehicle's
/// suspension strokes a metre, so such a result is a numerical failure, not physics.
pub const TRAVEL_LIMIT: f64 = 1.0;

/// How a design's J is computed: over road realisations in time, or from the road PSD.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Integrate trajectories over the road realisations.
    Time,
    /// From the road PSD (linear model only).
    Freq,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Time => "time",
            Method::Freq => "freq",
        }
    }
}

/// What a front trades off; each minimised. (ISO 2631 a_w joins as one more arm.)
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum ParetoObjective {
    /// Ride comfort: RMS sprung-mass force, N.
    #[value(name = "J1")]
    J1,
    /// Road holding: RMS tyre dynamic load, N.
    #[value(name = "J2")]
    J2,
    /// RMS suspension travel, m.
    #[value(name = "travel_rms")]
    #[serde(rename = "travel_rms")]
    TravelRms,
    /// ISO 2631-1 frequency-weighted RMS body acceleration a_w, m/s².
    #[value(name = "a_w")]
    #[serde(rename = "a_w")]
    AW,
}

impl ParetoObjective {
    pub fn name(self) -> &'static str {
        match self {
            ParetoObjective::J1 => "J1",
            ParetoObjective::J2 => "J2",
            ParetoObjective::TravelRms => "travel_rms",
            ParetoObjective::AW => "a_w",
        }
    }

    /// Its column in pareto.csv, with the unit.
    pub fn column(self) -> &'static str {
        match self {
            ParetoObjective::J1 => "J1_n",
            ParetoObjective::J2 => "J2_n",
            ParetoObjective::TravelRms => "travel_rms_m",
            ParetoObjective::AW => "a_w_m_s2",
        }
    }

    /// Whether its value needs the Wk-weighted metrics from a batch.
    pub fn weighted(self) -> bool {
        matches!(self, ParetoObjective::AW)
    }

    pub fn value(self, s: &Summary) -> f64 {
        match self {
            ParetoObjective::J1 => s.j1,
            ParetoObjective::J2 => s.j2,
            ParetoObjective::TravelRms => s.travel_rms,
            ParetoObjective::AW => s.a_w,
        }
    }
}
