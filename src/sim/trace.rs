//! One trajectory in f64, node by node: what the damper does along a road, e.g. its force
//! against the stroke velocity (the force–velocity loop). The loop of
//! [`super::block::integrate_block`] for one lane, on the same road samples as a batch, recording
//! every node of a window instead of summing the metrics.

use super::block::{Grid, Nodes, Run};
use super::dispatch::{StepperKind, WithStepper};
use super::kernel::{Lane, Rates, Shared, State, Stepper};
use crate::batch::Scenario;
use crate::error::{positive, Error, Result};
use crate::model::Design;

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
    let recording = Recording {
        shared: Shared::new(&scenario.car, &scenario.damper),
        lane: Lane::new(scenario.model, &scenario.damper, design),
        z,
        grid,
        first: total.saturating_sub((window / grid.dt).round() as usize),
    };
    Ok(StepperKind::of(scenario.model, &scenario.damper, scenario.integrator).with(recording))
}

/// One lane on one road's half-step samples `z` (m) over `grid`, recording from node `first`.
struct Recording {
    shared: Shared<f64>,
    lane: Lane<f64>,
    z: Vec<f64>,
    grid: Grid,
    first: usize,
}

/// The nodes from `first` on, as they pass.
struct Recorder {
    lane: Lane<f64>,
    dt: f64,
    first: usize,
    nodes: Vec<TraceNode>,
}

impl Recorder {
    fn push(&mut self, n: usize, state: State<f64>, r: &Rates<f64>) {
        let x = state.zs - state.zu;
        self.nodes.push(TraceNode {
            t: n as f64 * self.dt,
            state,
            sprung_force: r.sprung_force,
            force: -r.sprung_force - self.lane.ks * x,
        });
    }
}

impl Nodes<f64> for Recorder {
    fn node(&mut self, _sh: &Shared<f64>, n: usize, st: &State<f64>, r: &Rates<f64>) {
        if n >= self.first {
            self.push(n, *st, r);
        }
    }
}

impl WithStepper for Recording {
    type Output = Vec<TraceNode>;

    fn run<S: Stepper>(self, stepper: S) -> Vec<TraceNode> {
        let total = (self.z.len() - 1) / 2;
        let mut out = Recorder {
            lane: self.lane,
            dt: self.grid.dt,
            first: self.first,
            nodes: Vec::with_capacity(total + 1 - self.first.min(total)),
        };
        let mut run = Run::new(
            stepper,
            &self.shared,
            self.lane,
            self.z.as_slice(),
            &self.grid,
        );
        run.steps(&self.shared, 0..total, &mut out);
        let r = run.last(&self.shared, total, &mut out);
        out.push(total, run.st, &r);
        out.nodes
    }
}
