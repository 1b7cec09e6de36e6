//! One trajectory in f64, node by node: what the damper does along a road, e.g. its force
//! against the stroke velocity (the force–velocity loop). The loop of
//! [`super::block::integrate_block`] for one lane, on the same road samples as a batch, recording
//! every node of a window instead of summing the metrics.

use super::block::at_rest;
use super::control;
use super::kernel::{
    sampled, FixedDamper, Lane, LinearRk4, MrExactW, MrRk4, Rates, Shared, SpencerDamper, State,
    Stepper,
};
use super::Integrator;
use crate::batch::Scenario;
use crate::error::{positive, Error, Result};
use crate::model::{ControlLaw, Design, Model};

/// The car at one node of the time grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceNode {
    /// Time from the start of the run (warm-up included), s.
    pub t: f64,
    /// The state at the node (positions m, velocities m/s, y and w m, coil V).
    pub state: State<f64>,
    /// m_s z̈_s = −(k_s x + F), N: the force J1 reads.
    pub sprung_force: f64,
    /// The damper force F, N, in the sense of the spring's k_s x (m_s z̈_s = −(k_s x + F)): a
    /// dissipating damper has F ẋ > 0 on average.
    pub force: f64,
}

impl TraceNode {
    /// The stroke velocity ẋ = ż_s − ż_u, m/s.
    pub fn stroke_velocity(&self) -> f64 {
        self.state.vs - self.state.vu
    }

    /// The suspension travel x = z_s − z_u, m.
    pub fn travel(&self) -> f64 {
        self.state.zs - self.state.zu
    }
}

/// The nodes of the last `window` seconds (all of them on a shorter run) of `design` at the
/// scenario's speed slot `slot` on road realisation `road`, integrated in f64 by the kernel's
/// stepper for the scenario's model, damper, law and integrator.
pub fn trace(
    scenario: &Scenario,
    design: &Design,
    slot: usize,
    road: usize,
    window: f64,
) -> Result<Vec<TraceNode>> {
    scenario.validate()?;
    positive("trace window", window, "s")?;
    let &speed = scenario.speeds.get(slot).ok_or_else(|| {
        Error::invalid(
            "speed slot",
            slot,
            &format!("the scenario has {} speed(s)", scenario.speeds.len()),
        )
    })?;
    let profile = scenario.roads.profile(road).ok_or_else(|| {
        Error::invalid(
            "realisation",
            road,
            &format!("the road has {} realisation(s)", scenario.roads.len()),
        )
    })?;
    let grid = scenario.grid(speed);
    let total = grid.total_steps() as usize;
    let scale = scenario.road_scale.get(slot).copied().unwrap_or(1.0);
    // The samples a batch reads: z_r at every half step, scaled to the slot's class.
    let z: Vec<f64> = profile
        .sample_uniform(speed * grid.dt / 2.0, 2 * total + 1)
        .into_iter()
        .map(|z| scale * z)
        .collect();
    let run = Run {
        shared: Shared::new(&scenario.car, &scenario.damper),
        lane: Lane::new(scenario.model, &scenario.damper, design),
        z,
        dt: grid.dt,
        control_steps: grid.control_steps,
        first: total.saturating_sub((window / grid.dt).round() as usize),
    };
    let law = scenario.damper.semiactive.map(|f| f.law);
    Ok(match (scenario.model, law) {
        (Model::Linear, _) => run.record(LinearRk4),
        (Model::Mr, None) => run.mr::<FixedDamper>(scenario),
        (Model::Mr, Some(ControlLaw::Passive)) => {
            run.mr::<SpencerDamper<control::Passive>>(scenario)
        }
        (Model::Mr, Some(ControlLaw::Skyhook)) => {
            run.mr::<SpencerDamper<control::Skyhook>>(scenario)
        }
        (Model::Mr, Some(ControlLaw::SkyhookContinuous)) => {
            run.mr::<SpencerDamper<control::SkyhookContinuous>>(scenario)
        }
        (Model::Mr, Some(ControlLaw::Groundhook)) => {
            run.mr::<SpencerDamper<control::Groundhook>>(scenario)
        }
        (Model::Mr, Some(ControlLaw::Hybrid)) => run.mr::<SpencerDamper<control::Hybrid>>(scenario),
    })
}

/// One lane on one road's half-step samples `z` (m), recording from node `first`.
struct Run {
    shared: Shared<f64>,
    lane: Lane<f64>,
    z: Vec<f64>,
    /// s.
    dt: f64,
    /// Steps per control period (the controller's zero-order hold).
    control_steps: u64,
    first: usize,
}

impl Run {
    /// The MR model's stepper for damper `D`, as the CPU evaluator picks it.
    fn mr<D: super::kernel::Damper>(&self, scenario: &Scenario) -> Vec<TraceNode> {
        let back_tanh = scenario.damper.beta > scenario.damper.gamma;
        match (scenario.integrator, back_tanh) {
            (Integrator::Rk4, _) => self.record(MrRk4::<D>::default()),
            (Integrator::ExactW, true) => self.record(MrExactW::<true, D>::default()),
            (Integrator::ExactW, false) => self.record(MrExactW::<false, D>::default()),
        }
    }

    fn node(&self, n: usize, state: State<f64>, r: &Rates<f64>) -> TraceNode {
        let x = state.zs - state.zu;
        TraceNode {
            t: n as f64 * self.dt,
            state,
            sprung_force: r.sprung_force,
            force: -r.sprung_force - self.lane.ks * x,
        }
    }

    fn record<S: Stepper>(&self, stepper: S) -> Vec<TraceNode> {
        let (sh, ln, z) = (&self.shared, &self.lane, &self.z);
        let total = (z.len() - 1) / 2;
        let mut st = stepper.settle(sh, ln, at_rest(z[0]));
        let mut nodes = Vec::with_capacity(total + 1 - self.first.min(total));
        for n in 0..total {
            st = sampled(stepper, sh, ln, st, n as u64, self.control_steps);
            let (next, r) =
                stepper.step(sh, ln, &st, [z[2 * n], z[2 * n + 1], z[2 * n + 2]], self.dt);
            if n >= self.first {
                nodes.push(self.node(n, st, &r));
            }
            st = next;
        }
        let r = stepper.rates(sh, ln, &st, z[2 * total]);
        nodes.push(self.node(total, st, &r));
        nodes
    }
}
