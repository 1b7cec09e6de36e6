//! How the stiffness follows the schedule: a first-order actuator dk/dt = (k_target - k) / τ,
//! advanced by its exact solution for a target linear in time over each half step.

use super::schedule::Schedule;
use crate::error::{non_negative, Result};

/// Slowest actuator, s: about 12 days, longer than any drive.
const MAX_TAU: f64 = 1e6;

/// A first-order lag of time constant τ (s); τ = 0 follows the target without lag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuator {
    tau: f64,
    /// e^{-h/τ} for the half step h the drive advances it by (0 when τ = 0).
    decay: f64,
    /// The half step h, s.
    h: f64,
}

impl Actuator {
    /// An actuator of time constant `tau` (s) advanced in steps of `h` (s).
    pub fn new(tau: f64, h: f64) -> Result<Self> {
        non_negative("actuator tau", tau, "s")?;
        if tau > MAX_TAU {
            return Err(crate::error::Error::invalid(
                "actuator tau",
                format!("{tau:e} s"),
                &format!("must be at most {MAX_TAU:e} s: a slower actuator never moves k_s in a drive (and its lag term overflows)"),
            ));
        }
        let decay = if tau > 0.0 { (-h / tau).exp() } else { 0.0 };
        Ok(Actuator { tau, decay, h })
    }

    /// k one step h later, from k and a target going linearly from `u_start` to `u_end` (N/m):
    /// k(h) = u_end - s τ + (k - u_start + s τ) e^{-h/τ} with s = (u_end - u_start) / h, the
    /// exact solution (a constant target stays exact: s = 0, and k = u stays u bit for bit).
    #[inline]
    pub fn advance(&self, k: f64, u_start: f64, u_end: f64) -> f64 {
        if self.tau == 0.0 {
            return u_end;
        }
        let lag = (u_end - u_start) / self.h * self.tau;
        u_end - lag + (k - u_start + lag) * self.decay
    }
}

/// What sets k_s during a drive. A controlled damper would add its law here: the drive asks
/// the law for the design of each step.
#[derive(Clone, Copy, Debug)]
pub enum StiffnessLaw<'a> {
    /// A constant k_s, N/m.
    Fixed(f64),
    /// k_s follows the schedule at the speed of the moment through the actuator, from
    /// k(0) = k_sched(v(0)).
    Scheduled {
        schedule: &'a Schedule,
        actuator: Actuator,
    },
}

/// A law's k_s along the half nodes of a drive, node by node.
#[derive(Clone, Copy, Debug)]
pub struct StiffnessTrack<'a> {
    law: StiffnessLaw<'a>,
    /// k at the current half node, N/m.
    k: f64,
    /// The target there, N/m.
    target: f64,
}

impl<'a> StiffnessLaw<'a> {
    /// The track from the first half node, where the speed is `v0` (m/s).
    pub fn start(self, v0: f64) -> StiffnessTrack<'a> {
        let target = self.target(v0);
        StiffnessTrack {
            law: self,
            k: target,
            target,
        }
    }

    /// The k_s the law asks for at speed v (m/s), N/m.
    pub fn target(&self, v: f64) -> f64 {
        match self {
            StiffnessLaw::Fixed(k) => *k,
            StiffnessLaw::Scheduled { schedule, .. } => schedule.ks_at(v),
        }
    }
}

impl StiffnessTrack<'_> {
    /// k at the current half node, N/m.
    pub fn k(&self) -> f64 {
        self.k
    }

    /// The target at the current half node, N/m.
    pub fn target(&self) -> f64 {
        self.target
    }

    /// Moves to the next half node, where the speed is v (m/s); returns k there.
    #[inline]
    pub fn advance(&mut self, v: f64) -> f64 {
        let target = self.law.target(v);
        if let StiffnessLaw::Scheduled { actuator, .. } = self.law {
            self.k = actuator.advance(self.k, self.target, target);
        }
        self.target = target;
        self.k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_response_is_the_closed_form() {
        let (tau, h) = (0.5, 1e-3);
        let a = Actuator::new(tau, h).unwrap();
        let (k0, u) = (10_000.0, 30_000.0);
        let mut k = k0;
        for n in 1..=3000 {
            k = a.advance(k, u, u);
            let t = n as f64 * h;
            let exact = u + (k0 - u) * (-t / tau).exp();
            assert!((k - exact).abs() <= 1e-10 * u, "t {t}: {k} vs {exact}");
        }
    }

    #[test]
    fn ramp_response_is_the_closed_form() {
        // Target u = u0 + s t from k(0) = u0: k = u0 + s t - s τ (1 - e^{-t/τ}).
        let (tau, h, u0, s) = (0.3, 2e-3, 12_000.0, 500.0);
        let a = Actuator::new(tau, h).unwrap();
        let mut k = u0;
        for n in 1..=2000 {
            let (ta, tb) = ((n - 1) as f64 * h, n as f64 * h);
            k = a.advance(k, u0 + s * ta, u0 + s * tb);
            let exact = u0 + s * tb - s * tau * (1.0 - (-tb / tau).exp());
            assert!((k - exact).abs() <= 1e-9 * u0, "t {tb}: {k} vs {exact}");
        }
    }

    #[test]
    fn no_lag_follows_the_target_and_a_tiny_lag_is_close() {
        let none = Actuator::new(0.0, 1e-3).unwrap();
        let tiny = Actuator::new(1e-9, 1e-3).unwrap();
        let (mut k0, mut k1) = (20_000.0, 20_000.0);
        for n in 1..100 {
            let (ua, ub) = (20_000.0 + 10.0 * (n - 1) as f64, 20_000.0 + 10.0 * n as f64);
            k0 = none.advance(k0, ua, ub);
            k1 = tiny.advance(k1, ua, ub);
            assert_eq!(k0, ub);
            // The lag of a ramp at rate s is s τ = 1e4 N/m/s × 1e-9 s.
            assert!((k1 - ub).abs() < 1e-4, "{k1} vs {ub}");
        }
        assert!(Actuator::new(-1.0, 1e-3).is_err());
    }
}
