//! Time-domain integration of the quarter car: the per-step kernel (the CPU twin of
//! `shaders/quarter_car.wgsl`) and the lane-block driver that runs it over a road.

pub mod block;
pub mod control;
pub mod kernel;
pub mod simd;
pub mod stroke;
pub mod trace;
pub mod wgsl;

use crate::model::ControlLaw;
use serde::{Deserialize, Serialize};

/// Floating-point type of the time-domain kernel: f32 to match a GPU, f64 to measure accuracy.
pub trait Real:
    num_traits::Float + Default + Send + Sync + std::fmt::Debug + std::iter::Sum + 'static
{
    fn of(x: f64) -> Self;
    fn to_f64(self) -> f64;
    /// Constants of [`simd::exp_nonpos`]: the argument floor (about the smallest normal's log),
    /// 1.5 · 2^mantissa-bits (adding it rounds to an integer), ln 2 split for Cody-Waite, and the
    /// Taylor coefficients 1/k! to the type's precision.
    const EXP_FLOOR: Self;
    const EXP_MAGIC: Self;
    const LN2_HI: Self;
    const LN2_LO: Self;
    const EXP_POLY: &'static [Self];
}

/// 1/k! for k = 0..12.
const INV_FACTORIAL: [f64; 13] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
    1.0 / 5040.0,
    1.0 / 40320.0,
    1.0 / 362880.0,
    1.0 / 3628800.0,
    1.0 / 39916800.0,
    1.0 / 479001600.0,
];

impl Real for f32 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    const EXP_FLOOR: f32 = -87.0;
    const EXP_MAGIC: f32 = 12_582_912.0;
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    const EXP_POLY: &'static [f32] = &[
        1.0,
        1.0,
        0.5,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
    ];
}

impl Real for f64 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self
    }
    const EXP_FLOOR: f64 = -708.0;
    const EXP_MAGIC: f64 = 6_755_399_441_055_744.0;
    const LN2_HI: f64 = 0.693_147_180_369_123_8;
    const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
    const EXP_POLY: &'static [f64] = &INV_FACTORIAL;
}

#[cfg(test)]
mod tests {
    use super::simd::exp_nonpos;

    #[test]
    fn exp_nonpos_matches_libm() {
        for i in 0..40_000 {
            let x = -(i as f64) * 2e-3;
            let e64 = (exp_nonpos(x) / x.exp() - 1.0).abs();
            assert!(e64 < 5e-16, "f64 exp({x}) off by {e64:e}");
            let xf = x as f32;
            let e32 = (exp_nonpos(xf) as f64 / (xf as f64).exp() - 1.0).abs();
            assert!(e32 < 4e-7, "f32 exp({x}) off by {e32:e}");
        }
        assert_eq!(exp_nonpos(0.0f32), 1.0);
        assert!(exp_nonpos(-1e6f32) < 1e-37 && exp_nonpos(-1e6f64) < 1e-300);
    }
}

/// Time integrator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Integrator {
    /// Classic RK4 on every state. Stability-limited by the Bouc-Wen w (MODEL.md §5).
    Rk4,
    /// RK4 on the mechanical states and the damper slip, with w advanced by the exact
    /// solution of its Riccati equation in the slip: no w stability limit.
    ExactW,
}

impl Integrator {
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Rk4 => "rk4",
            Integrator::ExactW => "exact-w",
        }
    }

    /// Default largest step, s, chosen from the step studies (README, "Accuracy"; MODEL.md
    /// §12): J within 1e-4 of a converged f64 solution on classes A-C, 10-40 m/s, k_s
    /// 4 000-60 000 N/m, for the damper that `law` commands (None: the fixed damper). Spencer's
    /// damper puts classic RK4 at its stability limit on class C at 2.5e-5 s; a feedback law's
    /// held command flips where a step's state error crosses its switching surface, which costs
    /// up to 3e-4 in J at 1e-3 s and 6e-5 at 2.5e-4 s (exact-w).
    pub fn default_dt(self, law: Option<ControlLaw>) -> f64 {
        match (self, law) {
            (Integrator::Rk4, None) => 2.5e-5,
            (Integrator::Rk4, Some(_)) => 1e-5,
            (Integrator::ExactW, None | Some(ControlLaw::Passive)) => 1e-3,
            (Integrator::ExactW, Some(_)) => 2.5e-4,
        }
    }
}

/// Floating-point precision of the time-domain kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    F32,
    F64,
}
