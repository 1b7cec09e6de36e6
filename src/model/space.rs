//! The design space of a study: which [`Parameter`]s of a [`Design`] the optimiser varies, and
//! within which bounds.

use crate::error::Result;
use crate::model::{Design, Parameter};
use crate::optim::Gene;
use serde::{Deserialize, Serialize};

/// A design parameter with its search bounds, in its physical unit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignGene {
    #[serde(rename = "name")]
    pub parameter: Parameter,
    pub low: f64,
    pub high: f64,
}

impl DesignGene {
    /// Checks the bounds as an optimiser's gene would.
    pub fn new(parameter: Parameter, [low, high]: [f64; 2]) -> Result<Self> {
        let g = DesignGene {
            parameter,
            low,
            high,
        };
        g.gene().validate()?;
        Ok(g)
    }

    /// The optimiser's view: bounds and a label.
    pub fn gene(&self) -> Gene {
        Gene {
            name: self.parameter.name().to_string(),
            low: self.low,
            high: self.high,
        }
    }

    /// This gene's bracket of ±`half_width` × its width around `centre`, within its bounds.
    pub fn around(&self, centre: f64, half_width: f64) -> Result<Self> {
        let half = half_width * (self.high - self.low);
        DesignGene::new(
            self.parameter,
            [
                (centre - half).max(self.low),
                (centre + half).min(self.high),
            ],
        )
    }

    /// Whether `value` sits on a bound (to 1e-6 of it).
    pub fn on_bound(&self, value: f64) -> bool {
        (value - self.low).abs() < 1e-6 * self.low || (value - self.high).abs() < 1e-6 * self.high
    }
}

/// The optimiser's genes of a design space.
pub fn genes(space: &[DesignGene]) -> Vec<Gene> {
    space.iter().map(DesignGene::gene).collect()
}

/// The design of genome `x` on `base`: parameters outside the space keep their base values.
pub fn design_from(base: Design, space: &[DesignGene], x: &[f64]) -> Design {
    space
        .iter()
        .zip(x)
        .fold(base, |d, (g, &v)| d.with(g.parameter, v))
}
