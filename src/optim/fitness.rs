//! What an optimiser is told about a genome: its cost and its total normalised constraint
//! violation, ranked by Deb's feasibility rules (Deb 2000): a feasible genome beats an
//! infeasible one, between infeasible genomes the smaller violation wins, between feasible ones
//! the lower cost. Without constraints every violation is 0 and the order is the costs'.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::cmp::Ordering;

/// A genome's cost and constraint violation (Σ max(0, g/limit − 1), 0 when feasible).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fitness {
    /// The objective to minimise; finite unless the evaluation failed.
    pub cost: f64,
    /// Total normalised violation, >= 0; +inf for a failed evaluation.
    pub violation: f64,
}

impl Fitness {
    /// A failed evaluation: worse than any design that was evaluated, feasible or not.
    pub const FAILED: Fitness = Fitness {
        cost: f64::INFINITY,
        violation: f64::INFINITY,
    };

    /// A non-finite cost (NaN included) is a failed evaluation; a NaN violation counts as +inf,
    /// so NaN never reaches a comparison.
    pub fn new(cost: f64, violation: f64) -> Self {
        if !cost.is_finite() {
            return Fitness::FAILED;
        }
        Fitness {
            cost,
            violation: if violation.is_nan() {
                f64::INFINITY
            } else {
                violation.max(0.0)
            },
        }
    }

    pub fn is_feasible(&self) -> bool {
        self.violation == 0.0
    }
}

/// An unconstrained cost.
impl From<f64> for Fitness {
    fn from(cost: f64) -> Self {
        Fitness::new(cost, 0.0)
    }
}

impl Eq for Fitness {}

impl PartialOrd for Fitness {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Deb's rules as a total order (less is better); ties in violation fall back on the cost.
impl Ord for Fitness {
    fn cmp(&self, other: &Self) -> Ordering {
        match (self.is_feasible(), other.is_feasible()) {
            (true, true) => self.cost.total_cmp(&other.cost),
            (true, false) => Ordering::Less,
            (false, true) => Ordering::Greater,
            (false, false) => self
                .violation
                .total_cmp(&other.violation)
                .then(self.cost.total_cmp(&other.cost)),
        }
    }
}

/// How the journal writes a fitness: `null` when failed, the plain cost when feasible (as an
/// unconstrained study always was), `{cost, violation}` otherwise.
#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum Written {
    Failed(Option<()>),
    Feasible(f64),
    Violating {
        cost: f64,
        #[serde(deserialize_with = "crate::serde_float::inf_if_null")]
        violation: f64,
    },
}

impl Serialize for Fitness {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let written = if *self == Fitness::FAILED {
            Written::Failed(None)
        } else if self.is_feasible() {
            Written::Feasible(self.cost)
        } else {
            Written::Violating {
                cost: self.cost,
                violation: self.violation,
            }
        };
        written.serialize(s)
    }
}

impl<'de> Deserialize<'de> for Fitness {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Ok(match Written::deserialize(d)? {
            Written::Failed(_) => Fitness::FAILED,
            Written::Feasible(cost) => Fitness::from(cost),
            Written::Violating { cost, violation } => Fitness::new(cost, violation),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feasibility_rules_rank_feasible_first_then_by_violation() {
        let feasible_high = Fitness::new(10.0, 0.0);
        let feasible_low = Fitness::new(1.0, 0.0);
        let slightly = Fitness::new(0.5, 0.01);
        let badly = Fitness::new(0.1, 2.0);
        let mut all = [
            Fitness::FAILED,
            badly,
            feasible_high,
            slightly,
            feasible_low,
        ];
        all.sort();
        assert_eq!(
            all,
            [
                feasible_low,
                feasible_high,
                slightly,
                badly,
                Fitness::FAILED
            ]
        );
        // Equal violation: the cost decides.
        assert!(Fitness::new(1.0, 0.5) < Fitness::new(2.0, 0.5));
    }

    #[test]
    fn nan_is_a_failure_never_a_comparison() {
        assert_eq!(Fitness::from(f64::NAN), Fitness::FAILED);
        assert_eq!(Fitness::new(1.0, f64::NAN).violation, f64::INFINITY);
        assert!(Fitness::new(1.0, f64::NAN) < Fitness::FAILED);
        assert_eq!(Fitness::from(f64::NEG_INFINITY), Fitness::FAILED);
    }

    #[test]
    fn round_trips_through_json_with_plain_costs_when_feasible() {
        let told = vec![
            Fitness::from(2.5),
            Fitness::FAILED,
            Fitness::new(3.0, 0.25),
            Fitness::new(3.0, f64::INFINITY),
        ];
        let text = serde_json::to_string(&told).unwrap();
        assert_eq!(
            text,
            r#"[2.5,null,{"cost":3.0,"violation":0.25},{"cost":3.0,"violation":null}]"#
        );
        let back: Vec<Fitness> = serde_json::from_str(&text).unwrap();
        assert_eq!(back, told);
    }
}
