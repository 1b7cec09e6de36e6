//! A block of `L` trajectories that share a speed and a road realisation, integrated together:
//! struct of arrays, so the compiler maps the lane loop onto the vector units, and each road
//! sample is read once per block.

use super::kernel::{Lane, Rates, Shared, State, Stepper};
use super::Real;
use crate::model::Metrics;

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

/// Compensated (Kahan) sums of one lane's metrics, in the kernel's float type; the shader keeps
/// the same sums in the same way.
#[derive(Clone, Copy, Debug, Default)]
pub struct Accumulator<T> {
    pub sprung: [T; 2],
    pub tyre: [T; 2],
    pub travel: [T; 2],
    pub peak: T,
    pub lift: T,
}

#[inline(always)]
fn kahan<T: Real>(acc: &mut [T; 2], value: T) {
    let y = value - acc[1];
    let t = acc[0] + y;
    acc[1] = (t - acc[0]) - y;
    acc[0] = t;
}

impl<T: Real> Accumulator<T> {
    /// Adds node rates `r` with trapezoid weight `wgt` > 0.
    #[inline(always)]
    pub fn add(&mut self, sh: &Shared<T>, r: &Rates<T>, travel: T, wgt: T) {
        kahan(&mut self.sprung, wgt * r.sprung_force * r.sprung_force);
        kahan(&mut self.tyre, wgt * r.tyre_load * r.tyre_load);
        kahan(&mut self.travel, wgt * travel * travel);
        self.peak = self.peak.max(travel.abs());
        if r.tyre_load > sh.lift_load {
            self.lift = self.lift + wgt;
        }
    }

    /// The metrics of a finished trajectory of `grid`.
    pub fn metrics(&self, grid: &Grid, end: &State<T>) -> Metrics {
        let n = grid.steps as f64;
        let rms = |s: &[T; 2]| (s[0].to_f64() / n).sqrt();
        let finite = [
            self.sprung[0],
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
            j2: rms(&self.tyre),
            travel_rms: rms(&self.travel),
            travel_peak: peak,
            lift_off_fraction: self.lift.to_f64() / n,
            steps: grid.total_steps(),
            failed: !finite || !peak.is_finite() || peak > TRAVEL_LIMIT,
        }
    }
}

/// States of a lane block, struct of arrays.
#[derive(Clone, Copy)]
struct Lanes<T, const L: usize> {
    zs: [T; L],
    vs: [T; L],
    zu: [T; L],
    vu: [T; L],
    y: [T; L],
    w: [T; L],
}

impl<T: Real, const L: usize> Lanes<T, L> {
    fn splat(s: State<T>) -> Self {
        Lanes {
            zs: [s.zs; L],
            vs: [s.vs; L],
            zu: [s.zu; L],
            vu: [s.vu; L],
            y: [s.y; L],
            w: [s.w; L],
        }
    }

    #[inline(always)]
    fn get(&self, l: usize) -> State<T> {
        State {
            zs: self.zs[l],
            vs: self.vs[l],
            zu: self.zu[l],
            vu: self.vu[l],
            y: self.y[l],
            w: self.w[l],
        }
    }

    #[inline(always)]
    fn set(&mut self, l: usize, s: &State<T>) {
        self.zs[l] = s.zs;
        self.vs[l] = s.vs;
        self.zu[l] = s.zu;
        self.vu[l] = s.vu;
        self.y[l] = s.y;
        self.w[l] = s.w;
    }
}

/// The state at rest on the road: z_s = z_u = z_r(0), x = y = w = 0, velocities 0.
pub fn at_rest<T: Real>(zr0: T) -> State<T> {
    State {
        zs: zr0,
        zu: zr0,
        ..State::default()
    }
}

/// Integrates `L` trajectories over `grid`; lane l reads its road `roads[l]`, which holds z_r
/// at every half step (2 · total steps + 1 samples, m). Lanes that share a road read the same
/// cache lines.
// The indexed lane loops are what the compiler vectorises across trajectories.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
pub fn integrate_block<T: Real, S: Stepper<T>, const L: usize>(
    stepper: S,
    sh: &Shared<T>,
    lanes: &[Lane<T>; L],
    roads: &[&[f64]; L],
    grid: &Grid,
) -> [Metrics; L] {
    let total = grid.total_steps() as usize;
    for road in roads {
        assert_eq!(
            road.len(),
            2 * total + 1,
            "road samples do not match the grid"
        );
    }
    let h = T::of(grid.dt);
    let mut st = Lanes::<T, L>::splat(State::default());
    for l in 0..L {
        st.set(l, &at_rest(T::of(roads[l][0])));
    }
    let mut acc = [Accumulator::<T>::default(); L];
    for n in 0..total {
        // Road reads first (bounds-checked), so the compute loop below has no branches.
        let zr: [[T; 3]; L] = std::array::from_fn(|l| {
            let road = &roads[l][2 * n..2 * n + 3];
            [T::of(road[0]), T::of(road[1]), T::of(road[2])]
        });
        let wgt = grid.weight(n as u64);
        if wgt > 0.0 {
            let wgt = T::of(wgt);
            for l in 0..L {
                let s = st.get(l);
                let (next, r) = stepper.step(sh, &lanes[l], &s, zr[l], h);
                acc[l].add(sh, &r, s.zs - s.zu, wgt);
                st.set(l, &next);
            }
        } else {
            for l in 0..L {
                let (next, _) = stepper.step(sh, &lanes[l], &st.get(l), zr[l], h);
                st.set(l, &next);
            }
        }
    }
    let half = T::of(0.5);
    std::array::from_fn(|l| {
        let s = st.get(l);
        let r = stepper.rates(sh, &lanes[l], &s, T::of(roads[l][2 * total]));
        acc[l].add(sh, &r, s.zs - s.zu, half);
        acc[l].metrics(grid, &s)
    })
}
