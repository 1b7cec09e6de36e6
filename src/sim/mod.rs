//! Time-domain integration of the quarter car: the per-step kernel (the CPU twin of
//! `shaders/vehicle.wgsl`) and the lane-block driver that runs it over a road.

pub mod block;
pub mod dispatch;
pub mod kernel;
pub mod simd;
pub mod stroke;
pub mod trace;
pub mod wgsl;

use crate::error::{Error, Result};
use crate::model::objective::Comfort;
use crate::model::{ControlLaw, Weights};
use serde::{Deserialize, Serialize};

/// Floating-point type of the time-domain kernel: f32 to match a GPU, f64 to measure accuracy.
pub trait Real:
    num_traits::Float + Default + Send + Sync + std::fmt::Debug + std::iter::Sum + 'static
{
    fn of(x: f64) -> Self;
    fn to_f64(self) -> f64;
    /// Constants of [`simd::exp2_nonpos`]: 1.5 · 2^mantissa-bits (adding it rounds to an
    /// integer), the smallest normal exponent, and the coefficients of 2^f on [-1/2, 1/2],
    /// constant term 1 first (so 2^0 is exactly 1); `scripts/exp2_poly.py` computes them.
    const EXP_MAGIC: Self;
    const EXP2_MIN: Self;
    const EXP2_POLY: &'static [Self];
}

impl Real for f32 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn to_f64(self) -> f64 {
        self as f64
    }
    const EXP_MAGIC: f32 = 12_582_912.0;
    const EXP2_MIN: f32 = -126.0;
    // Degree 6: 5e-9 relative in exact arithmetic, 6.7e-8 evaluated in f32.
    const EXP2_POLY: &'static [f32] = &[
        1.0,
        // The fit's coefficient rounds to ln 2 in f32.
        std::f32::consts::LN_2,
        0.240_226_5,
        0.055_503_57,
        0.009_618_083,
        0.001_339_086_3,
        0.000_154_531_63,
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
    const EXP_MAGIC: f64 = 6_755_399_441_055_744.0;
    const EXP2_MIN: f64 = -1022.0;
    // Degree 11: 8e-18 relative in exact arithmetic.
    const EXP2_POLY: &'static [f64] = &[
        1.0,
        // The fit's coefficient is ln 2 to f64 precision.
        std::f64::consts::LN_2,
        0.240_226_506_959_100_97,
        0.055_504_108_664_821_6,
        0.009_618_129_107_606_888,
        0.001_333_355_814_641_693_6,
        0.000_154_035_304_417_360_5,
        1.525_273_382_983_612e-5,
        1.321_544_258_792_169e-6,
        1.017_806_244_584_577_4e-7,
        7.072_585_949_269_223e-9,
        4.454_960_598_186_518_6e-10,
    ];
}

/// Which metrics a batch computes. The ISO 2631-1 Wk cascade (j1_wk, a_w) is about a fifth of
/// an RK4 step's operations, and most of a study's batches never read it: the GPU builds one
/// pipeline per set, the CPU branches once per node on it, and the road tables serve both.
///
/// A batch of [`MetricSet::Unweighted`] holds NaN in j1_wk and a_w. What is reported (the
/// optima and classic designs, fronts, `eval`, `designs`, Python) is evaluated with
/// [`MetricSet::All`]; a search batch asks for [`MetricSet::read_by`] its objective, and an
/// objective that reads the weighted metrics from a batch without them is refused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, clap::ValueEnum)]
pub enum MetricSet {
    /// J1 (raw), J2, travel, lift-off: the Wk cascade skipped.
    Unweighted,
    /// Every metric, j1_wk and a_w included.
    #[default]
    All,
}

impl MetricSet {
    /// What J under `weights` reads.
    pub fn read_by(weights: &Weights) -> Self {
        match weights.comfort_measure {
            Comfort::Raw => MetricSet::Unweighted,
            Comfort::Wk => MetricSet::All,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            MetricSet::Unweighted => "unweighted",
            MetricSet::All => "all",
        }
    }

    /// Whether the Wk cascade runs.
    pub const fn weighs(self) -> bool {
        matches!(self, MetricSet::All)
    }

    /// What both sets hold.
    pub fn with(self, other: Self) -> Self {
        match (self, other) {
            (MetricSet::Unweighted, MetricSet::Unweighted) => MetricSet::Unweighted,
            _ => MetricSet::All,
        }
    }

    /// Refuses J under `weights` from a batch of this set.
    pub fn check(self, weights: &Weights) -> Result<()> {
        if MetricSet::read_by(weights).with(self) != self {
            return Err(Error::invalid(
                "metric set",
                format!("{self:?}"),
                "J1 under comfort_measure \"wk\" reads the Wk-weighted force: evaluate with MetricSet::All",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::simd::exp2_nonpos;

    /// Against libm's 2^t on [-60, 0], and at the ends of the range.
    #[test]
    fn exp2_nonpos_matches_libm() {
        for i in 0..60_000 {
            let t = -(i as f64) * 1e-3;
            let e64 = (exp2_nonpos(t) / t.exp2() - 1.0).abs();
            assert!(e64 < 4e-16, "f64 2^{t} off by {e64:e}");
            let tf = t as f32;
            let e32 = (exp2_nonpos(tf) as f64 / (tf as f64).exp2() - 1.0).abs();
            // The scalar twin rounds twice where the vector units fuse.
            assert!(e32 < 2.5e-7, "f32 2^{t} off by {e32:e}");
        }
        assert_eq!(exp2_nonpos(0.0f32), 1.0);
        assert_eq!(exp2_nonpos(0.0f64), 1.0);
        assert!(exp2_nonpos(-1e6f32) <= f32::MIN_POSITIVE);
        assert!(exp2_nonpos(-1e6f64) <= f64::MIN_POSITIVE);
        assert!(exp2_nonpos(f32::NAN).is_nan());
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
