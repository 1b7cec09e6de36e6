//! The objective (MODEL.md §4): per-trajectory metrics and their mean over road realisations.

use crate::error::{non_negative, Error, Result};
use serde::{Deserialize, Serialize};

/// Weights of J = w1 J1 + w2 J2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Weights {
    /// w1, on ride comfort J1 (RMS sprung-mass force).
    pub comfort: f64,
    /// w2, on road holding J2 (RMS tyre dynamic load).
    pub road_holding: f64,
}

impl Default for Weights {
    /// The paper's mixed objective, w1 = 0.15, w2 = 0.85.
    fn default() -> Self {
        Weights {
            comfort: 0.15,
            road_holding: 0.85,
        }
    }
}

impl Weights {
    pub fn validate(&self) -> Result<()> {
        non_negative("weight w1", self.comfort, "")?;
        non_negative("weight w2", self.road_holding, "")?;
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
}

/// What one trajectory measured, over the measured part of the run (after any warm-up).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// RMS sprung-mass force m_s z̈_s, N (continuous-time RMS, trapezoid rule).
    pub j1: f64,
    /// RMS tyre dynamic load k_t (z_u - z_r), N.
    pub j2: f64,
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
    #[serde(rename = "J")]
    pub j: f64,
    /// E[J1], N.
    #[serde(rename = "J1")]
    pub j1: f64,
    /// E[J2], N.
    #[serde(rename = "J2")]
    pub j2: f64,
    /// Standard error of J over the realisations, N (0 with one realisation).
    #[serde(rename = "J_stderr")]
    pub j_stderr: f64,
    /// Mean RMS suspension travel, m.
    pub travel_rms: f64,
    /// Largest |x| over all realisations, m.
    pub travel_peak: f64,
    /// Mean lift-off fraction.
    pub lift_off_fraction: f64,
    /// Realisations that failed (excluded from the means).
    pub failed: usize,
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
                failed,
                ..Summary::default()
            };
        }
        let n = ok.len() as f64;
        let mean = |f: &dyn Fn(&Metrics) -> f64| ok.iter().map(|m| f(m)).sum::<f64>() / n;
        let j = mean(&|m| weights.combine(m.j1, m.j2));
        let var = if ok.len() > 1 {
            ok.iter()
                .map(|m| (weights.combine(m.j1, m.j2) - j).powi(2))
                .sum::<f64>()
                / (n - 1.0)
        } else {
            0.0
        };
        Summary {
            j,
            j1: mean(&|m| m.j1),
            j2: mean(&|m| m.j2),
            j_stderr: (var / n).sqrt(),
            travel_rms: mean(&|m| m.travel_rms),
            travel_peak: ok.iter().map(|m| m.travel_peak).fold(0.0, f64::max),
            lift_off_fraction: mean(&|m| m.lift_off_fraction),
            failed,
        }
    }
}
