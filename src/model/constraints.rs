//! Limits a design must keep: rattle space (RMS and peak suspension travel) and tyre lift-off
//! (`--max-travel-rms`, `--max-travel-peak`, `--max-lift-off`, or `[constraints]`). A design's
//! violation is Σ max(0, g/limit − 1) over the limits set, told to the optimisers with its cost
//! as a [`Fitness`] (Deb's feasibility rules).
//!
//! In the time domain the measures are the measured ones (the peak is the largest |x| over all
//! realisations). In the frequency domain the response is Gaussian: lift-off is the Gaussian tail
//! of the tyre load beyond the static wheel load, and the peak travel is the level that |x|
//! exceeds 0.27 % of the time, [`GAUSSIAN_PEAK_SIGMAS`] standard deviations.

use super::objective::Method;
use crate::error::{positive, Error, Result};
use crate::model::objective::Summary;
use crate::optim::Fitness;
use serde::{Deserialize, Serialize};

/// Frequency domain: the peak travel is this many RMS travels (P(|x| > 3σ) = 0.27 % for a
/// Gaussian x).
pub const GAUSSIAN_PEAK_SIGMAS: f64 = 3.0;

/// A measure within this fraction of its limit (or beyond it) counts as an active constraint.
pub const ACTIVE_TOLERANCE: f64 = 1e-2;

/// What a limit bounds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Constraint {
    /// RMS suspension travel, m.
    TravelRms,
    /// Peak |x|, m.
    TravelPeak,
    /// Fraction of time the dynamic tyre load exceeds the static wheel load.
    LiftOff,
}

impl Constraint {
    pub fn name(self) -> &'static str {
        match self {
            Constraint::TravelRms => "travel_rms",
            Constraint::TravelPeak => "travel_peak",
            Constraint::LiftOff => "lift_off",
        }
    }

    /// The measure of `s` this limit bounds, as `method` computes it (see the module notes).
    pub fn measure(self, s: &Summary, method: Method) -> f64 {
        match (self, method) {
            (Constraint::TravelRms, _) => s.travel_rms,
            (Constraint::TravelPeak, Method::Time) => s.travel_peak,
            (Constraint::TravelPeak, Method::Freq) => GAUSSIAN_PEAK_SIGMAS * s.travel_rms,
            (Constraint::LiftOff, _) => s.lift_off_fraction,
        }
    }
}

/// The limits set; None: no limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Constraints {
    /// Largest RMS suspension travel, m.
    pub max_travel_rms: Option<f64>,
    /// Largest peak suspension travel (the rattle space), m.
    pub max_travel_peak: Option<f64>,
    /// Largest fraction of time with tyre lift-off, in (0, 1].
    pub max_lift_off: Option<f64>,
}

/// How a design stands against the limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Feasibility {
    pub feasible: bool,
    /// Σ max(0, g/limit − 1).
    pub violation: f64,
    /// The limits reached (within [`ACTIVE_TOLERANCE`]) or exceeded.
    pub active: Vec<Constraint>,
}

impl Feasibility {
    /// The active limits by name, `+`-joined ("" when none).
    pub fn active_names(&self) -> String {
        let names: Vec<&str> = self.active.iter().map(|c| c.name()).collect();
        names.join("+")
    }
}

impl Constraints {
    pub fn validate(&self) -> Result<()> {
        if let Some(m) = self.max_travel_rms {
            positive("max-travel-rms", m, "m")?;
        }
        if let Some(m) = self.max_travel_peak {
            positive("max-travel-peak", m, "m")?;
        }
        if let Some(f) = self.max_lift_off {
            if !(f > 0.0 && f <= 1.0) {
                return Err(Error::invalid(
                    "max-lift-off",
                    format!("{f:?}"),
                    "must be a fraction of time in (0, 1]",
                ));
            }
        }
        Ok(())
    }

    /// The limits set, with what they bound.
    pub fn limits(&self) -> Vec<(Constraint, f64)> {
        [
            (Constraint::TravelRms, self.max_travel_rms),
            (Constraint::TravelPeak, self.max_travel_peak),
            (Constraint::LiftOff, self.max_lift_off),
        ]
        .into_iter()
        .filter_map(|(c, limit)| limit.map(|l| (c, l)))
        .collect()
    }

    pub fn is_empty(&self) -> bool {
        self.limits().is_empty()
    }

    /// Σ max(0, g/limit − 1) of `s`; 0 without limits.
    pub fn violation(&self, s: &Summary, method: Method) -> f64 {
        self.limits()
            .into_iter()
            .map(|(c, limit)| (c.measure(s, method) / limit - 1.0).max(0.0))
            .sum()
    }

    /// What the optimisers are told of `s`: J and the violation, or a failure if any
    /// realisation failed (J over a subset of the roads would not compare with the others').
    pub fn fitness(&self, s: &Summary, method: Method) -> Fitness {
        if s.failed > 0 {
            Fitness::FAILED
        } else {
            Fitness::new(s.j, self.violation(s, method))
        }
    }

    /// How `s` stands against the limits; None without limits.
    pub fn assess(&self, s: &Summary, method: Method) -> Option<Feasibility> {
        if self.is_empty() {
            return None;
        }
        let violation = self.violation(s, method);
        Some(Feasibility {
            feasible: violation == 0.0 && s.failed == 0,
            violation,
            active: self
                .limits()
                .into_iter()
                .filter(|&(c, limit)| c.measure(s, method) >= (1.0 - ACTIVE_TOLERANCE) * limit)
                .map(|(c, _)| c)
                .collect(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary(travel_rms: f64, travel_peak: f64, lift_off_fraction: f64) -> Summary {
        Summary {
            j: 100.0,
            travel_rms,
            travel_peak,
            lift_off_fraction,
            ..Summary::default()
        }
    }

    #[test]
    fn violation_sums_the_normalised_excess_of_each_limit() {
        let c = Constraints {
            max_travel_rms: Some(0.01),
            max_travel_peak: Some(0.05),
            max_lift_off: Some(0.1),
        };
        let s = summary(0.015, 0.04, 0.2);
        let want = (0.015 / 0.01 - 1.0) + 0.0 + (0.2 / 0.1 - 1.0);
        assert!((c.violation(&s, Method::Time) - want).abs() < 1e-12);
        // The frequency domain's peak is 3 σ = 0.045 m: within the limit and not near it.
        let f = c.assess(&s, Method::Freq).unwrap();
        assert!(!f.feasible);
        assert_eq!(f.active, [Constraint::TravelRms, Constraint::LiftOff]);
        let at_limit = summary(0.01 * (1.0 - 0.5 * ACTIVE_TOLERANCE), 0.0, 0.0);
        let f = c.assess(&at_limit, Method::Time).unwrap();
        assert!(f.feasible && f.active == [Constraint::TravelRms]);
        assert_eq!(f.active_names(), "travel_rms");
    }

    #[test]
    fn no_limits_tell_the_plain_cost_and_assess_nothing() {
        let c = Constraints::default();
        let s = summary(1.0, 1.0, 1.0);
        assert_eq!(c.fitness(&s, Method::Time), Fitness::from(100.0));
        assert_eq!(c.assess(&s, Method::Time), None);
        let failed = Summary { failed: 1, ..s };
        assert_eq!(c.fitness(&failed, Method::Time), Fitness::FAILED);
    }

    #[test]
    fn limits_are_validated() {
        let bad = [
            Constraints {
                max_travel_rms: Some(0.0),
                ..Constraints::default()
            },
            Constraints {
                max_travel_peak: Some(f64::NAN),
                ..Constraints::default()
            },
            Constraints {
                max_lift_off: Some(1.5),
                ..Constraints::default()
            },
        ];
        for c in bad {
            assert!(c.validate().is_err(), "{c:?}");
        }
        let ok = Constraints {
            max_lift_off: Some(1.0),
            ..Constraints::default()
        };
        assert!(ok.validate().is_ok());
    }
}
