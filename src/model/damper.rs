//! The MR damper: modified Bouc-Wen model of Spencer et al. (1997), MODEL.md §2.
//!
//! Inside the program every parameter is SI. The paper publishes them per cm; [`BoucWen::from_paper_units`]
//! converts once, at the edge.

use super::semiactive::Semiactive;
use crate::error::{non_negative, positive, Error, Result};
use serde::{Deserialize, Serialize};

/// Modified Bouc-Wen parameters, SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoucWen {
    /// α, N/m.
    pub alpha: f64,
    /// c0, N s/m (viscous damping at large velocity).
    pub c0: f64,
    /// k0, N/m (stiffness at large velocity).
    pub k0: f64,
    /// c1, N s/m (viscous damping at low velocity).
    pub c1: f64,
    /// k1, N/m (accumulator stiffness).
    pub k1: f64,
    /// γ, m^-2.
    pub gamma: f64,
    /// β, m^-2.
    pub beta: f64,
    /// A, dimensionless.
    pub a: f64,
    /// n, dimensionless; the integrators implement n = 2.
    pub n: f64,
    /// x0, m: initial accumulator displacement (a static preload k1 x0 only).
    pub x0: f64,
    /// The field dependence and control law of a Spencer damper (then α, c0, c1 are its
    /// zero-field values); None for the paper's fixed damper. Set from `[spencer]` and
    /// `--control`, never read from `[damper]`.
    #[serde(skip)]
    pub semiactive: Option<Semiactive>,
}

impl Default for BoucWen {
    fn default() -> Self {
        BoucWen::from_paper_units(&PaperBoucWen::default())
    }
}

/// Bouc-Wen parameters in the paper's units (N/cm, N s/cm, cm^-2, cm).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PaperBoucWen {
    /// α, N/cm.
    pub alpha: f64,
    /// c0, N s/cm.
    pub c0: f64,
    /// k0, N/cm.
    pub k0: f64,
    /// c1, N s/cm.
    pub c1: f64,
    /// k1, N/cm.
    pub k1: f64,
    /// γ, cm^-2.
    pub gamma: f64,
    /// β, cm^-2.
    pub beta: f64,
    /// A, dimensionless.
    pub a: f64,
    /// n, dimensionless.
    pub n: f64,
    /// x0, cm.
    pub x0: f64,
}

impl Default for PaperBoucWen {
    fn default() -> Self {
        PaperBoucWen {
            alpha: 963.0,
            c0: 53.0,
            k0: 14.0,
            c1: 930.0,
            k1: 5.4,
            gamma: 200.0,
            beta: 200.0,
            a: 207.0,
            n: 2.0,
            x0: 18.9,
        }
    }
}

impl BoucWen {
    /// Converts the paper's per-cm parameters to SI (1 cm = 0.01 m).
    pub fn from_paper_units(p: &PaperBoucWen) -> Self {
        BoucWen {
            alpha: p.alpha * 100.0,
            c0: p.c0 * 100.0,
            k0: p.k0 * 100.0,
            c1: p.c1 * 100.0,
            k1: p.k1 * 100.0,
            gamma: p.gamma * 1e4,
            beta: p.beta * 1e4,
            a: p.a,
            n: p.n,
            x0: p.x0 * 0.01,
            semiactive: None,
        }
    }

    pub fn validate(&self) -> Result<()> {
        non_negative("damper alpha", self.alpha, "N/m")?;
        positive("damper c0", self.c0, "N s/m")?;
        non_negative("damper k0", self.k0, "N/m")?;
        positive("damper c1", self.c1, "N s/m")?;
        non_negative("damper k1", self.k1, "N/m")?;
        non_negative("damper gamma", self.gamma, "m^-2")?;
        non_negative("damper beta", self.beta, "m^-2")?;
        positive("damper A", self.a, "(dimensionless)")?;
        if self.n != 2.0 {
            return Err(Error::invalid(
                "damper n",
                self.n,
                "the integrators implement n = 2 only (w|w|^(n-1) = w|w|)",
            ));
        }
        if !self.x0.is_finite() {
            return Err(Error::invalid("damper x0", self.x0, "must be finite (m)"));
        }
        self.semiactive
            .as_ref()
            .map_or(Ok(()), Semiactive::validate)
    }

    /// Checks what the exact w update needs: β + γ > 0 and β >= γ (so that w stays bounded
    /// by a tanh, never a tan, whichever way the damper slides).
    pub fn validate_exact_w(&self) -> Result<()> {
        if self.beta + self.gamma <= 0.0 || self.beta < self.gamma {
            return Err(Error::invalid(
                "damper beta",
                self.beta,
                &format!(
                    "the exact-w integrator needs beta >= gamma = {} and beta + gamma > 0; use --integrator rk4",
                    self.gamma
                ),
            ));
        }
        Ok(())
    }

    /// The static preload k1 x0, N: balanced at equilibrium, so it does not enter the dynamics.
    pub fn static_preload(&self) -> f64 {
        self.k1 * self.x0
    }
}
