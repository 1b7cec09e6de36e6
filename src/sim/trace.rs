//! One trajectory in f64, node by node: what the damper does along a road, e.g. its force
//! against the stroke velocity (the force–velocity loop). The loop of
//! [`super::block::integrate_block`] for one lane, on the same road samples as a batch, recording
//! every node of a window instead of summing the metrics (`batch::Scenario::trace` samples the
//! road of a scenario's speed slot).

use super::block::{Grid, Nodes, Run};
use super::dispatch::{StepperKind, WithStepper};
use super::kernel::{Alone, Lane, Rates, Shared, State, Stepper};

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

/// The nodes from node `first` on of one trajectory (`sh`, `lane`) on the half-step road
/// samples `z` (m, 2 · total steps + 1 of them) over `grid`, integrated in f64 by the stepper
/// `kind`: what the batch's loop computes for that lane, node by node.
pub fn record(
    kind: StepperKind,
    sh: Shared<f64>,
    lane: Lane<f64>,
    z: Vec<f64>,
    grid: Grid,
    first: usize,
) -> Vec<TraceNode> {
    kind.with(Recording {
        shared: sh,
        lane,
        z,
        grid,
        first,
    })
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
    fn node(
        &mut self,
        _sh: &[Shared<f64>; 1],
        n: usize,
        [st]: &[State<f64>; 1],
        [r]: &[Rates<f64>; 1],
    ) {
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
        let sh = [self.shared];
        let mut run = Run::new(
            stepper,
            Alone,
            &sh,
            [self.lane],
            self.z.as_slice(),
            &self.grid,
        );
        run.steps(&sh, 0..total, &mut out);
        let [r] = run.last(&sh, total, &mut out);
        out.push(total, run.st[0], &r);
        out.nodes
    }
}
