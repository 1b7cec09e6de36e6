//! The MR damper: modified Bouc-Wen model of Spencer et al. (1997), MODEL.md §2.
//!
//! Inside the program every parameter is SI. The paper publishes them per cm; [`BoucWen::from_paper_units`]
//! converts once, at the edge.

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
        Ok(())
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

    /// Stiffness of the w equation: its local eigenvalue is about -`w_stiffness()` |u|, 1/m
    /// (MODEL.md §5), so classic RK4 needs dt below about 2.8 / (w_stiffness · max|u|).
    pub fn w_stiffness(&self) -> f64 {
        2.0 * (self.a * (self.gamma + self.beta)).sqrt()
    }
}

/// Force of the damper alone for a prescribed stroke x(t), integrated with small RK4 steps in
/// f64: used to characterise the damper (hysteresis loops) independently of the quarter car.
/// Returns (t, x, ẋ, F) samples, `steps` per `duration`.
pub fn prescribed_stroke_response(
    damper: &BoucWen,
    stroke: impl Fn(f64) -> (f64, f64),
    duration: f64,
    steps: usize,
) -> Vec<(f64, f64, f64, f64)> {
    let h = duration / steps as f64;
    // Internal states (y, w); x and ẋ are prescribed.
    let rate = |t: f64, y: f64, w: f64| {
        let (x, xd) = stroke(t);
        let yd =
            (damper.alpha * w + damper.c0 * xd + damper.k0 * (x - y)) / (damper.c0 + damper.c1);
        let u = xd - yd;
        let wd = -damper.gamma * u.abs() * w * w.abs() - damper.beta * u * w * w + damper.a * u;
        (yd, wd)
    };
    let force = |t: f64, y: f64, w: f64| {
        let (x, _) = stroke(t);
        let (yd, _) = rate(t, y, w);
        damper.c1 * yd + damper.k1 * x
    };
    let (mut y, mut w) = (0.0, 0.0);
    let mut out = Vec::with_capacity(steps + 1);
    for i in 0..=steps {
        let t = i as f64 * h;
        let (x, xd) = stroke(t);
        out.push((t, x, xd, force(t, y, w)));
        let (a1, b1) = rate(t, y, w);
        let (a2, b2) = rate(t + h / 2.0, y + h / 2.0 * a1, w + h / 2.0 * b1);
        let (a3, b3) = rate(t + h / 2.0, y + h / 2.0 * a2, w + h / 2.0 * b2);
        let (a4, b4) = rate(t + h, y + h * a3, w + h * b3);
        y += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4);
        w += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4);
    }
    out
}
