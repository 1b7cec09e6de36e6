//! A block of trajectories that share a speed, integrated together as one [`Pack`]: each lane is
//! one trajectory, and where the lanes share a road realisation each road sample is read once
//! per block.

use super::kernel::{sampled, weigh, Lane, Rates, Shared, State, Stepper, Weighting, WkState};
use super::simd::Pack;
use super::wgsl::wgsl_struct;
use super::Real;
use crate::model::Metrics;
use num_traits::Zero;

/// Suspension travel beyond which a trajectory is reported as failed, m: no road vehicle's
/// suspension strokes a metre, so such a result is a numerical failure, not physics.
pub const TRAVEL_LIMIT: f64 = 1.0;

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

#[inline(always)]
fn kahan<P: Pack>(acc: &mut [P; 2], value: P) {
    let y = value - acc[1];
    let t = acc[0] + y;
    acc[1] = (t - acc[0]) - y;
    acc[0] = t;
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

    /// Adds node rates `r`, the node's Wk-weighted m_s z̈_s `weighted` (N) and its travel (m)
    /// with trapezoid weight `wgt` > 0. A NaN travel makes the peak NaN, so the trajectory is
    /// reported as failed.
    #[inline(always)]
    pub fn add(
        &mut self,
        sh: &Shared<P::Scalar>,
        r: &Rates<P>,
        weighted: P,
        travel: P,
        wgt: P::Scalar,
    ) {
        let w = P::splat(wgt);
        kahan(&mut self.sprung, w * r.sprung_force * r.sprung_force);
        kahan(&mut self.weighted, w * weighted * weighted);
        kahan(&mut self.tyre, w * r.tyre_load * r.tyre_load);
        kahan(&mut self.travel, w * travel * travel);
        self.peak = self.peak.max(travel.abs());
        let lifted = P::splat(sh.lift_load).lt(r.tyre_load);
        self.lift = self.lift + P::select(lifted, w, P::splat(P::Scalar::zero()));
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
    /// The metrics of a finished trajectory of `grid`; m_s (kg, as the kernel holds it) turns
    /// the weighted force into a_w.
    pub fn metrics(&self, grid: &Grid, end: &State<T>, sprung_mass: f64) -> Metrics {
        let n = grid.steps as f64;
        let rms = |s: &[T; 2]| (s[0].to_f64() / n).sqrt();
        let finite = [
            self.sprung[0],
            self.weighted[0],
            self.tyre[0],
            self.travel[0],
            end.zs,
            end.zu,
            end.w,
        ]
        .iter()
        .all(|v| v.is_finite());
        let peak = self.peak.to_f64();
        Metrics {
            j1: rms(&self.sprung),
            j1_wk: rms(&self.weighted),
            a_w: rms(&self.weighted) / sprung_mass,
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

    #[inline(always)]
    fn at(&self, i: usize) -> P {
        let mut z = P::splat(P::Scalar::of(self.first[i]));
        for (below, road) in &self.rest {
            z = P::select(*below, z, P::splat(P::Scalar::of(road[i])));
        }
        z
    }
}

/// Integrates one pack of trajectories over `grid`: lane l has the design `lanes[l]` and reads
/// its road `roads[l]`, which holds z_r at every half step (2 · total steps + 1 samples, m).
/// Both slices hold exactly `P::LANES` entries. m_s z̈_s, the force J1 reads, runs through the
/// Wk cascade at every node, the warm-up's included, from rest (Wk is linear: the weighted force
/// is m_s times the weighted z̈_s, and one multiply per node less).
#[inline(always)]
pub fn integrate_block<P: Pack, S: Stepper>(
    stepper: S,
    sh: &Shared<P::Scalar>,
    lanes: &[Lane<P::Scalar>],
    roads: &[&[f64]],
    grid: &Grid,
) -> Vec<Metrics> {
    assert!(lanes.len() == P::LANES && roads.len() == P::LANES);
    let total = grid.total_steps() as usize;
    for road in roads {
        assert_eq!(
            road.len(),
            2 * total + 1,
            "road samples do not match the grid"
        );
    }
    let block_roads = BlockRoads::<P>::new(roads);
    let ln = Lane::<P>::pack(|l| lanes[l]);
    let h = P::Scalar::of(grid.dt);
    let mut z_start = block_roads.at(0);
    let mut st = stepper.settle(sh, &ln, at_rest(z_start));
    let mut acc = Accumulator::<P>::zero();
    let wk = Weighting::<P::Scalar>::new(grid.dt);
    let mut wk_state = WkState::<P>::at_rest();
    for n in 0..total {
        let z_mid = block_roads.at(2 * n + 1);
        let z_end = block_roads.at(2 * n + 2);
        st = sampled(stepper, sh, &ln, st, n as u64, grid.control_steps);
        let (next, r) = stepper.step(sh, &ln, &st, [z_start, z_mid, z_end], h);
        let weighted = weigh(&wk, &mut wk_state, r.sprung_force);
        let wgt = grid.weight(n as u64);
        if wgt > 0.0 {
            acc.add(sh, &r, weighted, st.zs - st.zu, P::Scalar::of(wgt));
        }
        st = next;
        z_start = z_end;
    }
    let r = stepper.rates(sh, &ln, &st, z_start);
    let weighted = weigh(&wk, &mut wk_state, r.sprung_force);
    acc.add(sh, &r, weighted, st.zs - st.zu, P::Scalar::of(0.5));
    (0..P::LANES)
        .map(|l| {
            acc.lane(l)
                .metrics(grid, &st.lane(l), sh.sprung_mass.to_f64())
        })
        .collect()
}
