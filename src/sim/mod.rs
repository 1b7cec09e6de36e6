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
