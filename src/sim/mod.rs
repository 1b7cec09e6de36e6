//! Time-domain integration of the quarter car: the per-step kernel (the CPU twin of
//! `shaders/quarter_car.wgsl`) and the lane-block driver that runs it over a road.

pub mod block;
pub mod kernel;
pub mod stroke;

use serde::{Deserialize, Serialize};

/// Floating-point type of the time-domain kernel: f32 to match a GPU, f64 to measure accuracy.
pub trait Real:
    num_traits::Float + Default + Send + Sync + std::fmt::Debug + std::iter::Sum + 'static
{
    fn of(x: f64) -> Self;
    fn to_f64(self) -> f64;
    /// e^x for x <= 0, free of branches and calls so that lane loops vectorise (libm's exp is a
    /// call): Cody-Waite reduction x = n ln2 + r, a Taylor polynomial in r, and 2^n built from
    /// the bits of the magic-number rounding (no float-to-int conversion). Relative error about
    /// one unit in the last place; arguments below the normal range give a tiny normal, which
    /// every use here treats as 0.
    fn exp_nonpos(self) -> Self;
}

/// Horner evaluation of Σ c_k r^k.
#[inline(always)]
fn horner<T: num_traits::Float>(r: T, c: &[T]) -> T {
    c.iter().rev().fold(T::zero(), |p, &ck| p * r + ck)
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
    #[inline(always)]
    fn exp_nonpos(self) -> Self {
        const C: [f32; 8] = [
            1.0,
            1.0,
            0.5,
            1.0 / 6.0,
            1.0 / 24.0,
            1.0 / 120.0,
            1.0 / 720.0,
            1.0 / 5040.0,
        ];
        const MAGIC: f32 = 12_582_912.0; // 1.5 · 2^23: adding it rounds to an integer
        let x = self.max(-87.0);
        let shifted = x * std::f32::consts::LOG2_E + MAGIC;
        let n = shifted - MAGIC;
        let r = x - n * 0.693_145_75 - n * 1.428_606_8e-6;
        // The low bits of `shifted` hold n; << 23 drops the magic's own bits.
        let scale = f32::from_bits(shifted.to_bits().wrapping_add(127) << 23);
        horner(r, &C) * scale
    }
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
    #[inline(always)]
    fn exp_nonpos(self) -> Self {
        const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 · 2^52
        let x = self.max(-708.0);
        let shifted = x * std::f64::consts::LOG2_E + MAGIC;
        let n = shifted - MAGIC;
        let r = x - n * 0.693_147_180_369_123_8 - n * 1.908_214_929_270_587_7e-10;
        let scale = f64::from_bits(shifted.to_bits().wrapping_add(1023) << 52);
        horner(r, &INV_FACTORIAL) * scale
    }
}

#[cfg(test)]
mod tests {
    use super::Real;

    #[test]
    fn exp_nonpos_matches_libm() {
        for i in 0..40_000 {
            let x = -(i as f64) * 2e-3;
            let e64 = (x.exp_nonpos() / x.exp() - 1.0).abs();
            assert!(e64 < 5e-16, "f64 exp({x}) off by {e64:e}");
            let xf = x as f32;
            let e32 = (xf.exp_nonpos() as f64 / (xf as f64).exp() - 1.0).abs();
            assert!(e32 < 4e-7, "f32 exp({x}) off by {e32:e}");
        }
        assert_eq!(0.0f32.exp_nonpos(), 1.0);
        assert!((-1e6f32).exp_nonpos() < 1e-37 && (-1e6f64).exp_nonpos() < 1e-300);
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

    /// Default largest step, s, chosen from the step study (README, "Accuracy"): J1 and J2
    /// within 1e-4 of a converged f64 solution on classes A-C, 10-40 m/s, k_s 4 000-60 000 N/m.
    pub fn default_dt(self) -> f64 {
        match self {
            Integrator::Rk4 => 2.5e-5,
            Integrator::ExactW => 1e-3,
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
