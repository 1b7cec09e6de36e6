//! The field-dependent MR damper of Spencer, Dyke, Sain and Carlson (1997) and the semi-active
//! laws that command its coil (MODEL.md §12).
//!
//! The damper is the modified Bouc-Wen model of [`super::damper`] with α, c0 and c1 linear in
//! the coil state u_c (V), which follows the command voltage v through a first-order lag:
//! α(u_c) = αa + αb u_c, c0(u_c) = c0a + c0b u_c, c1(u_c) = c1a + c1b u_c, u̇_c = −η (u_c − v),
//! v in [0, v_max]. A, β, γ, k0, k1 and x0 do not depend on the field.

use super::damper::BoucWen;
pub use super::semiactive::{ControlLaw, Semiactive};
use crate::error::{non_negative, positive, Error, Result};
use serde::{Deserialize, Serialize};

/// Spencer et al. (1997)'s controllable damper, SI units (`[spencer]` in a configuration).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Spencer {
    /// αa, N/m, and αb, N/(m V).
    pub alpha_a: f64,
    pub alpha_b: f64,
    /// c0a, N s/m, and c0b, N s/(m V).
    pub c0_a: f64,
    pub c0_b: f64,
    /// k0, N/m.
    pub k0: f64,
    /// c1a, N s/m, and c1b, N s/(m V).
    pub c1_a: f64,
    pub c1_b: f64,
    /// k1, N/m.
    pub k1: f64,
    /// x0, m (a static preload k1 x0 only).
    pub x0: f64,
    /// γ, β, m^-2.
    pub gamma: f64,
    pub beta: f64,
    /// A and n, dimensionless (the integrators implement n = 2).
    pub a: f64,
    pub n: f64,
    /// Coil rate η, 1/s.
    pub eta: f64,
    /// Largest command voltage, V.
    pub v_max: f64,
    /// Control period T_c of the digital controller, s (default 1e-3 s: a 1 kHz controller).
    pub control_period: f64,
}

/// Spencer et al. (1997), Table 1, in the publication's units: N/cm, N s/cm, per volt, cm^-2,
/// cm. Converted to SI once, by [`Spencer::default`].
mod published {
    pub const C0_A: f64 = 21.0;
    pub const C0_B: f64 = 3.50;
    pub const K0: f64 = 46.9;
    pub const C1_A: f64 = 283.0;
    pub const C1_B: f64 = 2.95;
    pub const K1: f64 = 5.00;
    pub const X0: f64 = 14.3;
    pub const ALPHA_A: f64 = 140.0;
    pub const ALPHA_B: f64 = 695.0;
    pub const GAMMA: f64 = 363.0;
    pub const BETA: f64 = 363.0;
    pub const A: f64 = 301.0;
    pub const N: f64 = 2.0;
    pub const ETA: f64 = 190.0;
    pub const V_MAX: f64 = 2.25;
}

/// A 1 kHz controller, s: a typical semi-active suspension ECU rate, and a whole number of the
/// default steps (exact-w 1e-3 s, RK4 2.5e-5 s).
pub const DEFAULT_CONTROL_PERIOD: f64 = 1e-3;

impl Default for Spencer {
    fn default() -> Self {
        use published as p;
        // 1 N/cm = 100 N/m, 1 cm^-2 = 1e4 m^-2, 1 cm = 0.01 m.
        Spencer {
            alpha_a: p::ALPHA_A * 100.0,
            alpha_b: p::ALPHA_B * 100.0,
            c0_a: p::C0_A * 100.0,
            c0_b: p::C0_B * 100.0,
            k0: p::K0 * 100.0,
            c1_a: p::C1_A * 100.0,
            c1_b: p::C1_B * 100.0,
            k1: p::K1 * 100.0,
            x0: p::X0 * 0.01,
            gamma: p::GAMMA * 1e4,
            beta: p::BETA * 1e4,
            a: p::A,
            n: p::N,
            eta: p::ETA,
            v_max: p::V_MAX,
            control_period: DEFAULT_CONTROL_PERIOD,
        }
    }
}

impl Spencer {
    /// The damper under `law`: a [`BoucWen`] at zero field with the field's [`Semiactive`] part.
    pub fn damper(&self, law: ControlLaw) -> BoucWen {
        BoucWen {
            alpha: self.alpha_a,
            c0: self.c0_a,
            k0: self.k0,
            c1: self.c1_a,
            k1: self.k1,
            gamma: self.gamma,
            beta: self.beta,
            a: self.a,
            n: self.n,
            x0: self.x0,
            semiactive: Some(Semiactive {
                law,
                alpha_b: self.alpha_b,
                c0_b: self.c0_b,
                c1_b: self.c1_b,
                eta: self.eta,
                v_max: self.v_max,
                control_period: self.control_period,
            }),
        }
    }

    /// The fixed Bouc-Wen damper this one is at a settled coil u_c = `volts`: α(u_c), c0(u_c),
    /// c1(u_c) as the kernel computes them (one fused multiply-add each).
    pub fn at_field(&self, volts: f64) -> BoucWen {
        BoucWen {
            alpha: self.alpha_b.mul_add(volts, self.alpha_a),
            c0: self.c0_b.mul_add(volts, self.c0_a),
            c1: self.c1_b.mul_add(volts, self.c1_a),
            semiactive: None,
            ..self.damper(ControlLaw::Passive)
        }
    }

    /// Checks every value; errors name it as `[spencer]` does.
    pub fn validate(&self) -> Result<()> {
        for (name, value, unit) in [
            ("spencer alpha_a", self.alpha_a, "N/m"),
            ("spencer k0", self.k0, "N/m"),
            ("spencer k1", self.k1, "N/m"),
            ("spencer gamma", self.gamma, "m^-2"),
            ("spencer beta", self.beta, "m^-2"),
        ] {
            non_negative(name, value, unit)?;
        }
        positive("spencer c0_a", self.c0_a, "N s/m")?;
        positive("spencer c1_a", self.c1_a, "N s/m")?;
        positive("spencer a", self.a, "(dimensionless)")?;
        if self.n != 2.0 {
            return Err(Error::invalid(
                "spencer n",
                self.n,
                "the integrators implement n = 2 only",
            ));
        }
        if !self.x0.is_finite() {
            return Err(Error::invalid("spencer x0", self.x0, "must be finite (m)"));
        }
        self.damper(ControlLaw::Passive)
            .semiactive
            .expect("a Spencer damper is semi-active")
            .validate()
    }
}
