//! A block of trajectories that share a speed, integrated together as one [`Pack`]: each lane is
//! one trajectory, and where the lanes share a road realisation each road sample is read once
//! per block.

use super::kernel::{
    corner_rates, per_corner, sampled, weigh, Alone, Body, Lane, Motion, Rates, RigidBody, Shared,
    State, Stepper, Weighting, WkState,
};
use super::simd::Pack;
use super::wgsl::wgsl_struct;
use super::MetricSet;
use super::Real;
use crate::model::{HalfCarMetrics, Metrics};
use num_traits::Zero;

pub use crate::model::objective::TRAVEL_LIMIT;

/// The time grid of one speed: `warm_steps` discarded, then `steps` measured steps of `dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Step, s (T / steps, so the measured grid ends exactly at T).
    pub dt: f64,
    /// Measured steps N.
    pub steps: u64,
    /// Warm-up steps before the measured part.
    pub warm_steps: u64,
    /// Steps per control sample m (1 without a controller): the controller samples the state
    /// at the start of every step n (warm-up included) with n % m == 0.
    pub control_steps: u64,
}

impl Grid {
    pub fn total_steps(&self) -> u64 {
        self.warm_steps + self.steps
    }

    /// Trapezoid weight of node n (0 in the warm-up, 1/2 at the ends of the measured part).
    #[inline(always)]
    pub fn weight(&self, n: u64) -> f64 {
        if n < self.warm_steps {
            0.0
        } else if n == self.warm_steps || n == self.total_steps() {
            0.5
        } else {
            1.0
        }
    }
}

wgsl_struct! {
    /// Compensated (Kahan) sums of one lane's (or a pack's) metrics, in the kernel's float type;
    /// the shader keeps the same sums in the same way.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct Accumulator<P> {
        pub sprung: [P; 2],
        /// Of the Wk-weighted sprung-mass force m_s z̈_s, N².
        pub weighted: [P; 2],
        pub tyre: [P; 2],
        pub travel: [P; 2],
        pub peak: P,
        pub lift: P,
    }
}

/// Nodes a [`Partial`] sums before it is folded into the [`Accumulator`]: plain f32 sums of 32
/// positive terms are within 31 units in the last place (2e-6 relative) at worst and far closer
/// in practice, and the fold's Kahan sums keep the long sum as exact as before.
pub const FOLD: usize = 32;

#[inline(always)]
fn kahan<P: Pack>(acc: &mut [P; 2], value: P) {
    let y = value - acc[1];
    let t = acc[0] + y;
    acc[1] = (t - acc[0]) - y;
    acc[0] = t;
}

wgsl_struct! {
    /// Plain sums of up to [`FOLD`] nodes' weighted squares (one multiply and one fused add a
    /// sum a node, where a compensated sum costs five operations), and the peak and lift-off
    /// time of the same nodes; the shader keeps the same in the same way, between dispatches
    /// too, so that its sums do not depend on where a dispatch ends.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct Partial<P> {
        pub sprung: P,
        pub weighted: P,
        pub tyre: P,
        pub travel: P,
        pub peak: P,
        pub lift: P,
    }
}

impl<P: Pack> Partial<P> {
    pub fn zero() -> Self {
        let z = P::splat(P::Scalar::zero());
        Partial {
            sprung: z,
            weighted: z,
            tyre: z,
            travel: z,
            peak: z,
            lift: z,
        }
    }

    /// Adds node rates `r`, the node's Wk-weighted m_s z̈_s `weighted` (N; read only when `WK`)
    /// and its travel (m) with trapezoid weight `wgt` > 0. A NaN travel makes the peak NaN, so
    /// the trajectory is reported as failed.
    #[inline(always)]
    pub fn add<const WK: bool>(
        &mut self,
        sh: &Shared<P::Scalar>,
        r: &Rates<P>,
        weighted: P,
        travel: P,
        wgt: P::Scalar,
    ) {
        let w = P::splat(wgt);
        self.sprung = (w * r.sprung_force).mul_add(r.sprung_force, self.sprung);
        if WK {
            self.weighted = (w * weighted).mul_add(weighted, self.weighted);
        }
        self.tyre = (w * r.tyre_load).mul_add(r.tyre_load, self.tyre);
        self.travel = (w * travel).mul_add(travel, self.travel);
        self.peak = self.peak.max(travel.abs());
        let lifted = P::splat(sh.lift_load).lt(r.tyre_load);
        self.lift = self.lift + P::select(lifted, w, P::splat(P::Scalar::zero()));
    }
}

impl<P: Pack> Accumulator<P> {
    fn zero() -> Self {
        let z = P::splat(P::Scalar::zero());
        Accumulator {
            sprung: [z; 2],
            weighted: [z; 2],
            tyre: [z; 2],
            travel: [z; 2],
            peak: z,
            lift: z,
        }
    }

    /// Folds `part` into the compensated sums and clears it.
    #[inline(always)]
    pub fn fold<const WK: bool>(&mut self, part: &mut Partial<P>) {
        kahan(&mut self.sprung, part.sprung);
        if WK {
            kahan(&mut self.weighted, part.weighted);
        }
        kahan(&mut self.tyre, part.tyre);
        kahan(&mut self.travel, part.travel);
        // In this order a NaN peak of the part stays NaN (`Pack::max`).
        self.peak = self.peak.max(part.peak);
        self.lift = self.lift + part.lift;
        *part = Partial::zero();
    }

    /// Adds one node alone (a [`Partial`] of it folded at once), every metric included.
    #[inline(always)]
    pub fn add(
        &mut self,
        sh: &Shared<P::Scalar>,
        r: &Rates<P>,
        weighted: P,
        travel: P,
        wgt: P::Scalar,
    ) {
        let mut part = Partial::zero();
        part.add::<true>(sh, r, weighted, travel, wgt);
        self.fold::<true>(&mut part);
    }

    /// Lane l's sums.
    pub fn lane(&self, l: usize) -> Accumulator<P::Scalar> {
        let pair = |a: &[P; 2]| [a[0].lane(l), a[1].lane(l)];
        Accumulator {
            sprung: pair(&self.sprung),
            weighted: pair(&self.weighted),
            tyre: pair(&self.tyre),
            travel: pair(&self.travel),
            peak: self.peak.lane(l),
            lift: self.lift.lane(l),
        }
    }
}

impl<T: Real> Accumulator<T> {
    /// The metrics of a finished trajectory of `grid`, every one; m_s (kg, as the kernel holds
    /// it) turns the weighted force into a_w.
    pub fn metrics(&self, grid: &Grid, end: &State<T>, sprung_mass: f64) -> Metrics {
        self.metrics_of(MetricSet::All, grid, end, sprung_mass)
    }

    /// The metrics of `set`: where it has no Wk cascade, j1_wk and a_w are NaN, which
    /// [`MetricSet`] keeps from every output.
    pub fn metrics_of(
        &self,
        set: MetricSet,
        grid: &Grid,
        end: &State<T>,
        sprung_mass: f64,
    ) -> Metrics {
        let n = grid.steps as f64;
        let rms = |s: &[T; 2]| (s[0].to_f64() / n).sqrt();
        let weighted = match set {
            MetricSet::All => rms(&self.weighted),
            MetricSet::Unweighted => f64::NAN,
        };
        let finite = [
            self.sprung[0],
            self.tyre[0],
            self.travel[0],
            end.zs,
            end.zu,
            end.w,
        ]
        .iter()
        .all(|v| v.is_finite())
            && (set == MetricSet::Unweighted || weighted.is_finite());
        let peak = self.peak.to_f64();
        Metrics {
            j1: rms(&self.sprung),
            j1_wk: weighted,
            a_w: weighted / sprung_mass,
            j2: rms(&self.tyre),
            travel_rms: rms(&self.travel),
            travel_peak: peak,
            lift_off_fraction: self.lift.to_f64() / n,
            steps: grid.total_steps(),
            failed: !finite || !peak.is_finite() || peak > TRAVEL_LIMIT,
        }
    }
}

/// The state at rest on the road: z_s = z_u = z_r(0), x = y = w = 0, velocities 0, coil and
/// command 0 (a stepper's `settle` sets both to its command).
pub fn at_rest<P: Pack>(zr0: P) -> State<P> {
    let zero = P::splat(P::Scalar::zero());
    State {
        zs: zr0,
        vs: zero,
        zu: zr0,
        vu: zero,
        y: zero,
        w: zero,
        coil: zero,
        command: zero,
    }
}

/// Road heights at the half steps of a run: z_r (m) under each of the vehicle's `N` corners at
/// half step i, in every lane.
pub trait Road<P: Pack, const N: usize = 1> {
    fn at(&self, i: usize) -> [P; N];
}

/// One trajectory's samples at every half step.
impl Road<f64> for &[f64] {
    #[inline(always)]
    fn at(&self, i: usize) -> [f64; 1] {
        [self[i]]
    }
}

/// What a run does with its nodes: it sees each step's start node (the state after the
/// controller's sample, and the rates there), and may set the lanes before each step.
pub trait Nodes<P: Pack, const N: usize = 1> {
    /// Before step n (n = total steps: before the last node): the drive's scheduled k_s.
    #[inline(always)]
    fn lane(&mut self, _n: usize, _ln: &mut [Lane<P>; N]) {}
    /// Node n, the start of step n, of a run with the corners' shared parameters `sh`.
    fn node(
        &mut self,
        sh: &[Shared<P::Scalar>; N],
        n: usize,
        st: &[State<P>; N],
        r: &[Rates<P>; N],
    );
}

/// A pack's integration in progress: the loop that the batch, the trace and the drive run,
/// each with its own [`Road`] and [`Nodes`], for a vehicle of `N` corners joined by `body`. The
/// shared parameters are an argument of every call, not a field: as a function's `&` argument
/// LLVM knows that nothing in the loop writes them and keeps them in registers (held in the
/// struct, W1 exact-w lost 10-20 %).
pub struct Run<P: Pack, S: Stepper, R: Road<P, N>, B: Body<P::Scalar, N>, const N: usize = 1> {
    stepper: S,
    body: B,
    ln: [Lane<P>; N],
    road: R,
    control_steps: u64,
    h: P::Scalar,
    /// The state at the next step's start, before the controller's sample.
    pub st: [State<P>; N],
    /// The road heights there.
    z_start: [P; N],
}

impl<P: Pack, S: Stepper, R: Road<P, N>, B: Body<P::Scalar, N>, const N: usize> Run<P, S, R, B, N> {
    /// At rest on the road's first samples, the coils settled, on `grid`'s step and control
    /// period. Inlined, so that the run's fields become registers in the caller's loop.
    #[inline(always)]
    pub fn new(
        stepper: S,
        body: B,
        sh: &[Shared<P::Scalar>; N],
        ln: [Lane<P>; N],
        road: R,
        grid: &Grid,
    ) -> Self {
        let z_start = road.at(0);
        Run {
            stepper,
            body,
            st: per_corner!(N, c => stepper.settle(&sh[c], &ln[c], at_rest(z_start[c]))),
            ln,
            road,
            control_steps: grid.control_steps,
            h: P::Scalar::of(grid.dt),
            z_start,
        }
    }

    /// Steps `nodes`, handing each start node to `out`. Inlined into each caller, so that what
    /// `out` does (a constant trapezoid weight, say) is folded into the loop.
    #[inline(always)]
    pub fn steps<O: Nodes<P, N>>(
        &mut self,
        sh: &[Shared<P::Scalar>; N],
        nodes: std::ops::Range<usize>,
        out: &mut O,
    ) {
        for n in nodes {
            out.lane(n, &mut self.ln);
            let z_mid = self.road.at(2 * n + 1);
            let z_end = self.road.at(2 * n + 2);
            let st = per_corner!(N, c => sampled(
                self.stepper,
                &sh[c],
                &self.ln[c],
                self.st[c],
                n as u64,
                self.control_steps,
            ));
            let zr = per_corner!(N, c => [self.z_start[c], z_mid[c], z_end[c]]);
            let (next, r) = self.stepper.step(&self.body, sh, &self.ln, &st, zr, self.h);
            out.node(sh, n, &st, &r);
            self.st = next;
            self.z_start = z_end;
        }
    }

    /// The rates at the last node n (after the last step), the lanes set by `out` first.
    #[inline(always)]
    pub fn last<O: Nodes<P, N>>(
        &mut self,
        sh: &[Shared<P::Scalar>; N],
        n: usize,
        out: &mut O,
    ) -> [Rates<P>; N] {
        out.lane(n, &mut self.ln);
        corner_rates(
            &self.stepper,
            &self.body,
            sh,
            &self.ln,
            &self.st,
            self.z_start,
        )
    }
}

/// The road heights of a block's lanes: the lanes form runs that share a realisation (one run
/// when the whole block does), and each run's sample is read once and broadcast into its lanes.
/// Measured on W1: a lane-by-lane gather made blocks that mix roads 15 % slower.
struct BlockRoads<'a, P: Pack> {
    /// The first run's road.
    first: &'a [f64],
    /// Every further run, in lane order: the mask of the lanes before its first lane (they keep
    /// the value of an earlier run) and its road.
    rest: Vec<(P::Mask, &'a [f64])>,
}

impl<'a, P: Pack> BlockRoads<'a, P> {
    fn new(roads: &[&'a [f64]]) -> Self {
        let lane = P::from_fn(|l| P::Scalar::of(l as f64));
        let rest = (1..roads.len())
            .filter(|&l| !std::ptr::eq(roads[l].as_ptr(), roads[l - 1].as_ptr()))
            .map(|l| (lane.lt(P::splat(P::Scalar::of(l as f64))), roads[l]))
            .collect();
        BlockRoads {
            first: roads[0],
            rest,
        }
    }
}

impl<P: Pack> BlockRoads<'_, P> {
    #[inline(always)]
    fn at(&self, i: usize) -> P {
        let mut z = P::splat(P::Scalar::of(self.first[i]));
        for (below, road) in &self.rest {
            z = P::select(*below, z, P::splat(P::Scalar::of(road[i])));
        }
        z
    }
}

/// The road heights of a block's lanes under each of the vehicle's corners.
struct CornerRoads<'a, P: Pack, const N: usize> {
    corners: [BlockRoads<'a, P>; N],
}

impl<P: Pack, const N: usize> Road<P, N> for CornerRoads<'_, P, N> {
    #[inline(always)]
    fn at(&self, i: usize) -> [P; N] {
        per_corner!(N, c => self.corners[c].at(i))
    }
}

/// The node's Wk-weighted input (any unit: the cascade is linear) where `WK`, else 0 (and not
/// read).
#[inline(always)]
fn weighted<P: Pack, const WK: bool>(
    wk: &Weighting<P::Scalar>,
    state: &mut WkState<P>,
    input: P,
) -> P {
    match WK {
        true => weigh(wk, state, input),
        false => P::splat(P::Scalar::zero()),
    }
}

/// A block's metric sums: each corner's, and the body's motion where the body has one of its
/// own ([`Body::MOTION`]). The Wk cascade runs at every node where the batch reads it
/// (`weighing`); the plain sums take the nodes of trapezoid weight `wgt` (`None`: the warm-up,
/// not summed), folded every [`FOLD`] nodes. The caller sets the weight between the runs of
/// nodes it splits the grid into, so that after inlining it is a constant of each run's loop:
/// no branch per step, and no multiply by 1 in the measured part. `weighing` is the same for
/// the whole batch: the branch on it is always predicted, and it costs W1 nothing measurable (a
/// copy per metric set doubled the build).
struct Sums<P: Pack, B, const N: usize> {
    body: B,
    weighing: bool,
    wk: Weighting<P::Scalar>,
    wk_state: [WkState<P>; N],
    acc: [Accumulator<P>; N],
    part: [Partial<P>; N],
    motion: MotionSums<P>,
    wgt: Option<P::Scalar>,
}

impl<P: Pack, B: Body<P::Scalar, N>, const N: usize> Sums<P, B, N> {
    /// A node's metrics, with the Wk cascade compiled in (`WK`) or not, then the fold of the
    /// plain sums where `fold`.
    #[inline(always)]
    fn add<const WK: bool>(
        &mut self,
        sh: &[Shared<P::Scalar>; N],
        st: &[State<P>; N],
        r: &[Rates<P>; N],
        fold: bool,
    ) {
        for c in 0..N {
            let force = weighted::<P, WK>(&self.wk, &mut self.wk_state[c], r[c].sprung_force);
            if let Some(wgt) = self.wgt {
                let travel = st[c].zs - st[c].zu;
                self.part[c].add::<WK>(&sh[c], &r[c], force, travel, wgt);
            }
            if fold {
                self.acc[c].fold::<WK>(&mut self.part[c]);
            }
        }
        if B::MOTION {
            let m = self.body.motion(r);
            let seat = weighted::<P, WK>(&self.wk, &mut self.motion.wk_state, m.seat);
            if let Some(wgt) = self.wgt {
                self.motion.add::<WK>(&m, seat, wgt);
            }
            if fold {
                self.motion.fold::<WK>();
            }
        }
    }

    /// A node's metrics, the branch on the metric set taken once per node.
    #[inline(always)]
    fn add_node(
        &mut self,
        sh: &[Shared<P::Scalar>; N],
        st: &[State<P>; N],
        r: &[Rates<P>; N],
        fold: bool,
    ) {
        if self.weighing {
            self.add::<true>(sh, st, r, fold);
        } else {
            self.add::<false>(sh, st, r, fold);
        }
    }

    /// The last node (weight 1/2), then every sum folded. Inlined like every use of the sums,
    /// so that they stay in registers through the loop (a call taking them cost W1 exact-w 5 %).
    #[inline(always)]
    fn last(
        mut self,
        sh: &[Shared<P::Scalar>; N],
        st: &[State<P>; N],
        r: &[Rates<P>; N],
    ) -> ([Accumulator<P>; N], MotionSums<P>) {
        self.wgt = Some(P::Scalar::of(0.5));
        self.add_node(sh, st, r, true);
        (self.acc, self.motion)
    }
}

impl<P: Pack, B: Body<P::Scalar, N>, const N: usize> Nodes<P, N> for Sums<P, B, N> {
    #[inline(always)]
    fn node(
        &mut self,
        sh: &[Shared<P::Scalar>; N],
        n: usize,
        st: &[State<P>; N],
        r: &[Rates<P>; N],
    ) {
        self.add_node(sh, st, r, n % FOLD == FOLD - 1);
    }
}

wgsl_struct! {
    /// The sums of a body's own motion (heave, pitch, the seat's Wk-weighted acceleration), kept
    /// as the corners' are: plain over [`FOLD`] nodes, folded into compensated sums; the shader
    /// keeps the same between dispatches.
    #[derive(Clone, Copy, Debug)]
    pub struct MotionSums<P> {
        /// Heave z̈ (m/s)², pitch θ̈ (rad/s²)², the seat's Wk-weighted z̈_s (m/s²)².
        pub acc: [[P; 2]; 3],
        pub part: [P; 3],
        pub wk_state: WkState<P>,
    }
}

impl<P: Pack> MotionSums<P> {
    /// Every sum zero, the seat's Wk cascade at rest.
    pub fn zero() -> Self {
        let z = P::splat(P::Scalar::zero());
        MotionSums {
            acc: [[z; 2]; 3],
            part: [z; 3],
            wk_state: WkState::at_rest(),
        }
    }

    /// Adds a node's motion `m` and the seat's Wk-weighted acceleration `seat` (m/s², read only
    /// when `WK`) with trapezoid weight `wgt` to the plain sums.
    #[inline(always)]
    pub fn add<const WK: bool>(&mut self, m: &Motion<P>, seat: P, wgt: P::Scalar) {
        let w = P::splat(wgt);
        self.part[0] = (w * m.heave).mul_add(m.heave, self.part[0]);
        self.part[1] = (w * m.pitch).mul_add(m.pitch, self.part[1]);
        if WK {
            self.part[2] = (w * seat).mul_add(seat, self.part[2]);
        }
    }

    /// Folds the plain sums into the compensated ones and clears them.
    #[inline(always)]
    pub fn fold<const WK: bool>(&mut self) {
        let sums = if WK { 3 } else { 2 };
        for k in 0..sums {
            kahan(&mut self.acc[k], self.part[k]);
        }
        self.part = [P::splat(P::Scalar::zero()); 3];
    }

    /// Lane l's RMS heave (m/s²), pitch (rad/s²) and seat a_w (m/s²; NaN without the Wk
    /// cascade) over `grid`'s measured steps.
    pub fn rms(&self, l: usize, set: MetricSet, grid: &Grid) -> [f64; 3] {
        let n = grid.steps as f64;
        let rms = |k: usize| (self.acc[k][0].lane(l).to_f64() / n).sqrt();
        let seat = match set {
            MetricSet::All => rms(2),
            MetricSet::Unweighted => f64::NAN,
        };
        [rms(0), rms(1), seat]
    }
}

/// What one lane of a block measured: each corner's sums and end state, and the body's motion.
pub struct LaneSums<'a, P: Pack, const N: usize> {
    pub corners: &'a [Accumulator<P>; N],
    pub ends: &'a [State<P>; N],
    pub motion: &'a MotionSums<P>,
    pub lane: usize,
}

/// What a vehicle's lane measured, as the vehicle reports it: the quarter car's [`Metrics`], the
/// half car's [`HalfCarMetrics`].
pub trait Measure<T: Real, const N: usize>: Body<T, N> {
    type Metrics: Copy + Send + Default + 'static;
    fn metrics<P: Pack<Scalar = T>>(
        &self,
        set: MetricSet,
        grid: &Grid,
        sh: &[Shared<T>; N],
        sums: &LaneSums<P, N>,
    ) -> Self::Metrics;
}

impl<P: Pack, const N: usize> LaneSums<'_, P, N> {
    /// Corner c's metrics as a quarter car's: m_s (kg, as the kernel holds it) turns its
    /// weighted force into a_w.
    fn corner(&self, c: usize, set: MetricSet, grid: &Grid, sh: &Shared<P::Scalar>) -> Metrics {
        self.corners[c].lane(self.lane).metrics_of(
            set,
            grid,
            &self.ends[c].lane(self.lane),
            sh.sprung_mass.to_f64(),
        )
    }
}

impl<T: Real> Measure<T, 1> for Alone {
    type Metrics = Metrics;
    fn metrics<P: Pack<Scalar = T>>(
        &self,
        set: MetricSet,
        grid: &Grid,
        sh: &[Shared<T>; 1],
        sums: &LaneSums<P, 1>,
    ) -> Metrics {
        sums.corner(0, set, grid, &sh[0])
    }
}

impl<T: Real> Measure<T, 2> for RigidBody<T> {
    type Metrics = HalfCarMetrics;
    fn metrics<P: Pack<Scalar = T>>(
        &self,
        set: MetricSet,
        grid: &Grid,
        sh: &[Shared<T>; 2],
        sums: &LaneSums<P, 2>,
    ) -> HalfCarMetrics {
        let axles = std::array::from_fn(|c| sums.corner(c, set, grid, &sh[c]));
        let [heave, pitch, seat] = sums.motion.rms(sums.lane, set, grid);
        HalfCarMetrics::new(axles, heave, pitch, seat)
    }
}

/// Integrates one pack of trajectories of a vehicle of `N` corners joined by `body` over
/// `grid`: lane l has the corner designs `lanes[l]` and reads under corner c the road
/// `roads[l][c]`, which holds z_r at every half step (2 · total steps + 1 samples, m). Both
/// slices hold exactly `P::LANES` entries. With [`MetricSet::All`] each corner's J1 force runs
/// through the Wk cascade at every node, the warm-up's included, from rest (Wk is linear: the
/// weighted force is the corner mass times the weighted acceleration, and one multiply per node
/// less), and so does the body's seat acceleration; without it the cascades are skipped. The
/// sums of each [`FOLD`] nodes are folded into the compensated sums after the block's last node
/// (n % FOLD = FOLD - 1) and at the end. The shader's `integrate` loops over the same nodes with
/// `Grid::weight` per node.
#[inline(always)]
pub fn integrate_block<P: Pack, S: Stepper, B: Measure<P::Scalar, N>, const N: usize>(
    stepper: S,
    body: &B,
    sh: &[Shared<P::Scalar>; N],
    lanes: &[[Lane<P::Scalar>; N]],
    roads: &[[&[f64]; N]],
    grid: &Grid,
    set: MetricSet,
) -> Vec<B::Metrics> {
    assert!(lanes.len() == P::LANES && roads.len() == P::LANES);
    let total = grid.total_steps() as usize;
    for road in roads.iter().flatten() {
        assert_eq!(
            road.len(),
            2 * total + 1,
            "road samples do not match the grid"
        );
    }
    let ln: [Lane<P>; N] = std::array::from_fn(|c| Lane::<P>::pack(|l| lanes[l][c]));
    let corner_roads = CornerRoads {
        corners: std::array::from_fn(|c| {
            BlockRoads::<P>::new(&roads.iter().map(|r| r[c]).collect::<Vec<_>>())
        }),
    };
    let mut run = Run::new(stepper, *body, sh, ln, corner_roads, grid);
    let warm = grid.warm_steps as usize;
    let first = (warm + 1).min(total);
    let mut sums = Sums {
        body: *body,
        weighing: set.weighs(),
        wk: Weighting::<P::Scalar>::new(grid.dt),
        wk_state: [WkState::<P>::at_rest(); N],
        acc: [Accumulator::<P>::zero(); N],
        part: [Partial::<P>::zero(); N],
        motion: MotionSums::zero(),
        wgt: None,
    };
    run.steps(sh, 0..warm, &mut sums);
    sums.wgt = Some(P::Scalar::of(0.5));
    run.steps(sh, warm..first, &mut sums);
    sums.wgt = Some(P::Scalar::of(1.0));
    run.steps(sh, first..total, &mut sums);
    let r = run.last(sh, total, &mut NoNodes);
    let st = run.st;
    let (acc, motion) = sums.last(sh, &st, &r);
    (0..P::LANES)
        .map(|lane| {
            let sums = LaneSums {
                corners: &acc,
                ends: &st,
                motion: &motion,
                lane,
            };
            body.metrics(set, grid, sh, &sums)
        })
        .collect()
}

/// Nodes nobody reads.
struct NoNodes;

impl<P: Pack, const N: usize> Nodes<P, N> for NoNodes {
    #[inline(always)]
    fn node(
        &mut self,
        _sh: &[Shared<P::Scalar>; N],
        _n: usize,
        _st: &[State<P>; N],
        _r: &[Rates<P>; N],
    ) {
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BoucWen, Design, Model, QuarterCar};
    use crate::sim::kernel::MrRk4;

    /// The block's sums (plain over [`FOLD`] nodes, folded into Kahan sums) against sums in f64
    /// of the same f32 node values, which the test records from the same f32 steps: a W1-like
    /// run of 10^5 steps at dt 1e-4 (100 m at 10 m/s) after a warm-up, every metric within
    /// 1e-6 relative.
    #[test]
    fn folded_sums_match_f64_sums_of_the_same_nodes() {
        let grid = Grid {
            dt: 1e-4,
            steps: 100_000,
            warm_steps: 1_000,
            control_steps: 1,
        };
        let total = grid.total_steps() as usize;
        // A road of a few harmonics (m) at the half steps.
        let road: Vec<f64> = (0..=2 * total)
            .map(|k| {
                let t = k as f64 * grid.dt / 2.0;
                [(0.01, 1.3, 0.2), (0.004, 7.1, 1.0), (0.001, 23.0, 2.5)]
                    .iter()
                    .map(|(a, f, p)| a * (std::f64::consts::TAU * f * t + p).sin())
                    .sum()
            })
            .collect();
        let (car, damper) = (QuarterCar::default(), BoucWen::default());
        let sh = Shared::<f32>::new(&car, &damper);
        let lane = Lane::<f32>::new(Model::Mr, &damper, &Design::default().with_ks(18_000.0));
        let stepper = MrRk4::<crate::sim::kernel::FixedDamper>::default();
        let block = |set| {
            let roads = [[road.as_slice()]];
            integrate_block::<f32, _, _, 1>(stepper, &Alone, &[sh], &[[lane]], &roads, &grid, set)
                [0]
        };
        let (got, unweighted) = (block(MetricSet::All), block(MetricSet::Unweighted));

        let z = |k: usize| road[k] as f32;
        let wk = Weighting::<f32>::new(grid.dt);
        let mut wk_state = WkState::<f32>::at_rest();
        let mut st = stepper.settle(&sh, &lane, at_rest(z(0)));
        let mut sums = [0.0f64; 4];
        let mut add = |r: &Rates<f32>, weighted: f32, travel: f32, wgt: f64| {
            let values = [r.sprung_force, weighted, r.tyre_load, travel];
            for (s, v) in sums.iter_mut().zip(values) {
                *s += wgt * f64::from(v) * f64::from(v);
            }
        };
        for n in 0..total {
            let zr = [z(2 * n), z(2 * n + 1), z(2 * n + 2)];
            let (next, r) = stepper.step_quarter_car(&sh, &lane, &st, zr, grid.dt as f32);
            let weighted = weigh(&wk, &mut wk_state, r.sprung_force);
            add(&r, weighted, st.zs - st.zu, grid.weight(n as u64));
            st = next;
        }
        let r = stepper.rates(&sh, &lane, &st, z(2 * total));
        let weighted = weigh(&wk, &mut wk_state, r.sprung_force);
        add(&r, weighted, st.zs - st.zu, 0.5);
        let rms = sums.map(|s| (s / grid.steps as f64).sqrt());

        assert!(!got.failed && got.j1 > 0.0);
        let close = |name: &str, a: f64, b: f64| {
            let rel = (a / b - 1.0).abs();
            assert!(
                rel <= 1e-6,
                "{name}: {a} vs f64 sum {b}, {rel:.1e} relative"
            );
        };
        for m in [&got, &unweighted] {
            close("J1", m.j1, rms[0]);
            close("J2", m.j2, rms[2]);
            close("travel RMS", m.travel_rms, rms[3]);
        }
        close("J1 Wk", got.j1_wk, rms[1]);
        // Without the cascade nothing else changes, bit for bit, and a_w is not reported.
        assert_eq!(
            (unweighted.j1, unweighted.j2, unweighted.travel_peak),
            (got.j1, got.j2, got.travel_peak)
        );
        assert!(unweighted.a_w.is_nan() && unweighted.j1_wk.is_nan());
        assert!(got.a_w.is_finite() && got.a_w > 0.0);
    }
}
