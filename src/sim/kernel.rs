//! One step of one trajectory: the CPU twin of `shaders/quarter_car.wgsl`.
//!
//! Names, loop shape and operation order follow the shader, so a difference is easy to spot.
//! States are measured from static equilibrium (MODEL.md §1); x = z_s - z_u. Every function is
//! over a [`Pack`] of trajectories (one trajectory is the pack `f32` or `f64`); parameters the
//! batch shares stay scalars in [`Shared`].

use super::simd::{exp_nonpos, Pack};
use super::wgsl::wgsl_struct;
use super::Real;
use crate::model::{iso2631, BoucWen, Design, Model, QuarterCar};
use num_traits::{Float, One, Zero};

wgsl_struct! {
    /// Parameters every trajectory of a batch shares, in the kernel's float type; the shader's
    /// uniform `Shared`.
    #[derive(Clone, Copy, Debug)]
    pub struct Shared<T> {
        /// 1 / m_s, 1/kg.
        pub inv_sprung_mass: T,
        /// 1 / m_u, 1/kg.
        pub inv_unsprung_mass: T,
        /// m_s, kg.
        pub sprung_mass: T,
        /// k_t, N/m.
        pub tyre_stiffness: T,
        /// Static wheel load (m_s + m_u) g, N: the lift-off threshold.
        pub lift_load: T,
        /// Bouc-Wen k1, N/m.
        pub k1: T,
        /// Bouc-Wen γ, β (m^-2) and A.
        pub gamma: T,
        pub beta: T,
        pub a: T,
        /// 1 / A.
        pub inv_a: T,
        /// α / (c0 + c1), 1/s... (N/m per N s/m): the w term of ẏ; independent of the force
        /// scale.
        pub y_alpha: T,
        /// c0 / (c0 + c1): the ẋ term of ẏ; independent of the force scale.
        pub y_c0: T,
        /// Exact-w flow where u and w agree: bound sqrt(A/(β+γ)) (m) and rate sqrt(A(β+γ))
        /// (1/m).
        pub w_limit: T,
        pub inv_w_limit: T,
        pub w_rate: T,
        /// Where they disagree: bound sqrt(A/(β-γ)) and rate sqrt(A(β-γ)); rate 0 means
        /// β = γ, where w grows linearly in the slip.
        pub w_back_limit: T,
        pub w_back_rate: T,
        /// Their reciprocals (0 where β = γ): the step multiplies, divisions cost more.
        pub inv_w_back_limit: T,
        pub inv_w_back_rate: T,
        /// 0: pads the uniform to a multiple of 16 bytes.
        pub _pad: T,
    }
}

wgsl_struct! {
    /// Parameters of one trajectory's design (or of a pack of them).
    #[derive(Clone, Copy, Debug, Default)]
    pub struct Lane<P> {
        /// k_s, N/m.
        pub ks: P,
        /// Linear model: c (N s/m). MR model: the scaled c1 (N s/m).
        pub damping: P,
        /// MR model: k0 / (c0 + c1) with the scaled c0, c1, 1/s.
        pub y_k0: P,
    }
}

wgsl_struct! {
    /// State of one trajectory: positions m, velocities m/s; y (m) and w (m) are the damper's.
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    pub struct State<P> {
        pub zs: P,
        pub vs: P,
        pub zu: P,
        pub vu: P,
        pub y: P,
        pub w: P,
    }
}

wgsl_struct! {
    /// One section of the discrete Wk weighting in the kernel's float type: the coefficients of
    /// [`crate::model::iso2631::DigitalSection`] (its doc has the update).
    #[derive(Clone, Copy, Debug, Default)]
    pub struct WkSection<T> {
        pub d1: T,
        pub a2: T,
        pub a3: T,
        pub m0: T,
        pub m1: T,
        pub m2: T,
    }
}

wgsl_struct! {
    /// The discrete ISO 2631-1 Wk cascade for one grid's step, computed in f64 and cast (once
    /// per CPU block, once per speed for the GPU).
    /// Per grid, not in [`Shared`]: the step T / ceil(T / dt_max) differs between the speeds of
    /// one batch, and coefficients for dt_max would shift every frequency by up to 1/N.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct Weighting<T> {
        pub sections: [WkSection<T>; 4],
    }
}

wgsl_struct! {
    /// State of the Wk cascade: the two trapezoidal integrator states (ic1, ic2) per section,
    /// zero at rest.
    #[derive(Clone, Copy, Debug, Default)]
    pub struct WkState<P> {
        pub ic: [[P; 2]; 4],
    }
}

/// Time derivatives of the state, plus what the metrics read at a node.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rates<P> {
    pub d: State<P>,
    /// Damper slip rate u = ẋ - ẏ, m/s (MR model).
    pub slip: P,
    /// m_s z̈_s, N.
    pub sprung_force: P,
    /// k_t (z_u - z_r), N.
    pub tyre_load: P,
}

impl<T: Real> Shared<T> {
    pub fn new(car: &QuarterCar, damper: &BoucWen) -> Self {
        let c = |x: f64| T::of(x);
        let sum = damper.c0 + damper.c1;
        let (bp, bm) = (damper.beta + damper.gamma, damper.beta - damper.gamma);
        let back = bm.max(0.0);
        Shared {
            inv_sprung_mass: c(1.0 / car.sprung_mass),
            inv_unsprung_mass: c(1.0 / car.unsprung_mass),
            sprung_mass: c(car.sprung_mass),
            tyre_stiffness: c(car.tyre_stiffness),
            lift_load: c(car.static_wheel_load()),
            k1: c(damper.k1),
            gamma: c(damper.gamma),
            beta: c(damper.beta),
            a: c(damper.a),
            inv_a: c(1.0 / damper.a),
            y_alpha: c(damper.alpha / sum),
            y_c0: c(damper.c0 / sum),
            w_limit: c((damper.a / bp).sqrt()),
            inv_w_limit: c((bp / damper.a).sqrt()),
            w_rate: c((damper.a * bp).sqrt()),
            w_back_limit: c(if back > 0.0 {
                (damper.a / back).sqrt()
            } else {
                0.0
            }),
            w_back_rate: c((damper.a * back).sqrt()),
            inv_w_back_limit: c((back / damper.a).sqrt()),
            inv_w_back_rate: c(if back > 0.0 {
                1.0 / (damper.a * back).sqrt()
            } else {
                0.0
            }),
            _pad: T::zero(),
        }
    }
}

impl<T: Real> Weighting<T> {
    /// The cascade for step `dt` (s).
    pub fn new(dt: f64) -> Self {
        Weighting {
            sections: iso2631::wk_digital(dt).map(|d| WkSection {
                d1: T::of(d.d1),
                a2: T::of(d.a2),
                a3: T::of(d.a3),
                m0: T::of(d.m0),
                m1: T::of(d.m1),
                m2: T::of(d.m2),
            }),
        }
    }
}

impl<P: Pack> WkState<P> {
    pub fn at_rest() -> Self {
        WkState {
            ic: [[all(P::Scalar::zero()); 2]; 4],
        }
    }
}

/// One sample through the Wk cascade (any unit: the cascade is linear): returns the weighted
/// sample and advances the state. 10 operations per section (see `DigitalSection`).
#[inline(always)]
pub fn weigh<P: Pack>(wk: &Weighting<P::Scalar>, state: &mut WkState<P>, input: P) -> P {
    let two = all::<P>(P::Scalar::of(2.0));
    let mut v0 = input;
    for (sec, ic) in wk.sections.iter().zip(state.ic.iter_mut()) {
        let v3 = v0 - ic[1];
        let v1 = all::<P>(sec.a2).mul_add(v3, all::<P>(-sec.d1).mul_add(ic[0], ic[0]));
        let v2 = all::<P>(sec.a3).mul_add(v3, all::<P>(sec.a2).mul_add(ic[0], ic[1]));
        ic[0] = v1.mul_add(two, -ic[0]);
        ic[1] = v2.mul_add(two, -ic[1]);
        v0 = all::<P>(sec.m2).mul_add(v2, all::<P>(sec.m1).mul_add(v1, all::<P>(sec.m0) * v0));
    }
    v0
}

impl<T: Real> Lane<T> {
    pub fn new(model: Model, damper: &BoucWen, design: &Design) -> Self {
        match model {
            Model::Linear => Lane {
                ks: T::of(design.ks),
                damping: T::of(design.damping),
                y_k0: T::zero(),
            },
            Model::Mr => {
                let s = design.damper_scale;
                Lane {
                    ks: T::of(design.ks),
                    damping: T::of(s * damper.c1),
                    y_k0: T::of(damper.k0 / (s * (damper.c0 + damper.c1))),
                }
            }
        }
    }
}

impl<P: Pack> Lane<P> {
    /// The pack whose lane l is `lane(l)`.
    pub fn pack(lane: impl Fn(usize) -> Lane<P::Scalar>) -> Self {
        Lane {
            ks: P::from_fn(|l| lane(l).ks),
            damping: P::from_fn(|l| lane(l).damping),
            y_k0: P::from_fn(|l| lane(l).y_k0),
        }
    }
}

impl<P: Pack> State<P> {
    /// Lane l of a pack of states.
    pub fn lane(&self, l: usize) -> State<P::Scalar> {
        State {
            zs: self.zs.lane(l),
            vs: self.vs.lane(l),
            zu: self.zu.lane(l),
            vu: self.vu.lane(l),
            y: self.y.lane(l),
            w: self.w.lane(l),
        }
    }
}

/// A shared parameter in every lane.
#[inline(always)]
fn all<P: Pack>(x: P::Scalar) -> P {
    P::splat(x)
}

/// Linear model (paper eq. 1-2).
#[inline(always)]
pub fn rates_linear<P: Pack>(
    sh: &Shared<P::Scalar>,
    ln: &Lane<P>,
    s: &State<P>,
    zr: P,
) -> Rates<P> {
    let x = s.zs - s.zu;
    let xd = s.vs - s.vu;
    let spring_damper = ln.ks.mul_add(x, ln.damping * xd);
    let tyre = all::<P>(sh.tyre_stiffness) * (s.zu - zr);
    let zero = all::<P>(P::Scalar::zero());
    Rates {
        d: State {
            zs: s.vs,
            vs: -spring_damper * all(sh.inv_sprung_mass),
            zu: s.vu,
            vu: (spring_damper - tyre) * all(sh.inv_unsprung_mass),
            y: zero,
            w: zero,
        },
        slip: zero,
        sprung_force: -spring_damper,
        tyre_load: tyre,
    }
}

/// The MR damper's internal rates for stroke x, ẋ: returns (ẏ, u = ẋ - ẏ, F) with the
/// dynamic force F = c1 ẏ + k1 x (the preload k1 x0 is balanced at equilibrium).
#[inline(always)]
pub fn damper_rates<P: Pack>(
    sh: &Shared<P::Scalar>,
    ln: &Lane<P>,
    x: P,
    xd: P,
    y: P,
    w: P,
) -> (P, P, P) {
    let yd = all::<P>(sh.y_alpha).mul_add(w, all::<P>(sh.y_c0).mul_add(xd, ln.y_k0 * (x - y)));
    let u = xd - yd;
    (yd, u, ln.damping.mul_add(yd, all::<P>(sh.k1) * x))
}

/// ẇ = -γ|u| w|w| - β u w² + A u (n = 2).
#[inline(always)]
pub fn w_rate<P: Pack>(sh: &Shared<P::Scalar>, u: P, w: P) -> P {
    let hysteresis = all::<P>(sh.gamma) * u.abs() * w * w.abs() + all::<P>(sh.beta) * u * w * w;
    all::<P>(sh.a).mul_add(u, -hysteresis)
}

/// MR model: spring k_s in parallel with the modified Bouc-Wen damper.
#[inline(always)]
pub fn rates_mr<P: Pack>(sh: &Shared<P::Scalar>, ln: &Lane<P>, s: &State<P>, zr: P) -> Rates<P> {
    let x = s.zs - s.zu;
    let xd = s.vs - s.vu;
    let (yd, u, force) = damper_rates(sh, ln, x, xd, s.y, s.w);
    let suspension = ln.ks.mul_add(x, force);
    let tyre = all::<P>(sh.tyre_stiffness) * (s.zu - zr);
    Rates {
        d: State {
            zs: s.vs,
            vs: -suspension * all(sh.inv_sprung_mass),
            zu: s.vu,
            vu: (suspension - tyre) * all(sh.inv_unsprung_mass),
            y: yd,
            w: w_rate(sh, u, s.w),
        },
        slip: u,
        sprung_force: -suspension,
        tyre_load: tyre,
    }
}

/// Exact w after a slip ds (m) from w0: in the slip, dw/ds = A - (β + γ sgn(u w)) w² is a
/// Riccati equation. With v = sgn(ds) w and σ = |ds|, dv/dσ = A - (β ± γ) v²: first, while v < 0,
/// the "back" branch (β - γ) brings v up to 0; then the tanh branch (β + γ) from there:
/// v = a tanh(kσ + atanh(v0/a)) = a (t0 (1 + e) + 1 - e) / (1 + e + t0 (1 - e)), e = e^{-2kσ}.
///
/// `BACK_TANH` is whether β > γ (a tanh back branch, with an atanh) or β = γ (linear): a
/// compile-time choice, so the default damper's step has no call and no uniform branch.
#[inline(always)]
pub fn advance_w<P: Pack, const BACK_TANH: bool>(sh: &Shared<P::Scalar>, w0: P, ds: P) -> P {
    let zero = all::<P>(P::Scalar::zero());
    let one = all::<P>(P::Scalar::one());
    let dir = P::select(ds.lt(zero), -one, one);
    let sigma = ds.abs();
    let v0 = dir * w0;
    // While v < 0 (w against the slip) the back branch runs first: v_start is v where it hands
    // over to the tanh branch, `rest` the slip left for that.
    let back = v0.lt(zero);
    let (v_start, rest) = if BACK_TANH {
        // σ0 = atanh(-v0 / b) / k_b is the slip the back branch needs (0 when v0 >= 0).
        let t0 = (v0 * all(sh.inv_w_back_limit)).min(zero);
        let sigma0 = (-t0).map(|t| t.atanh()) * all(sh.inv_w_back_rate);
        let tb = (all::<P>(sh.w_back_rate) * sigma.min(sigma0)).map(|x| x.tanh());
        let v_back = all::<P>(sh.w_back_limit) * (t0 + tb) / t0.mul_add(tb, one);
        (P::select(back, v_back, v0), (sigma - sigma0).max(zero))
    } else if P::any(back) {
        // Linear: v rises at rate A and reaches 0 after a slip -v0 / A. Only the steps just
        // after a reversal of the slip have lanes here, so most packs skip it (W1: +11-30 %).
        let a = all::<P>(sh.a);
        (
            P::select(back, a.mul_add(sigma, v0).min(zero), v0),
            P::select(back, v0.mul_add(all(sh.inv_a), sigma).max(zero), sigma),
        )
    } else {
        (v0, sigma)
    };
    let t0 = v_start * all(sh.inv_w_limit);
    let e = exp_nonpos(all::<P>(P::Scalar::of(-2.0) * sh.w_rate) * rest);
    let (one_plus, one_minus) = (one + e, one - e);
    dir * all(sh.w_limit) * t0.mul_add(one_plus, one_minus) / t0.mul_add(one_minus, one_plus)
}

/// Exact w over a step of slip `slip` (m) whose slip rate goes from `u_start` to `u_end`: if the
/// slip reverses inside the step (rates of opposite sign), w goes forward to the reversal, found
/// by linear interpolation of u, and back from there. Without this the hysteresis at each
/// reversal costs O(dt²) per reversal and the scheme is only second order. The slip before the
/// reversal is O(u' dt²), so that leg takes the second-order Taylor step of [`short_slip`]
/// (error O(dt⁶)) instead of a second exact update.
#[inline(always)]
pub fn advance_w_reversing<P: Pack, const BACK_TANH: bool>(
    sh: &Shared<P::Scalar>,
    w0: P,
    slip: P,
    u_start: P,
    u_end: P,
    h: P::Scalar,
) -> P {
    let zero = all::<P>(P::Scalar::zero());
    let reversing = (u_start * u_end).lt(zero);
    // Reversals are rare: most steps of most packs skip this leg.
    if !P::any(reversing) {
        return advance_w::<P, BACK_TANH>(sh, w0, slip);
    }
    // Where the rates do not change sign the quotient may be 0/0: it is not selected.
    let frac = u_start / (u_start - u_end);
    let first = P::select(
        reversing,
        all::<P>(P::Scalar::of(0.5) * h) * u_start * frac,
        zero,
    );
    advance_w::<P, BACK_TANH>(sh, short_slip(sh, w0, first), slip - first)
}

/// w after a short slip ds from w0, to second order: w0 + g ds + ½ g' g ds² with
/// g(w) = dw/ds = A - b w², b = β ± γ (+ where ds and w agree), so ½ g' g ds² = -b w0 g ds².
/// Where ds or w0 is 0, b does not enter, so "agree" is tested as ds · w0 >= 0.
#[inline(always)]
pub fn short_slip<P: Pack>(sh: &Shared<P::Scalar>, w0: P, ds: P) -> P {
    let zero = all::<P>(P::Scalar::zero());
    let b = P::select(
        (ds * w0).lt(zero),
        all(sh.beta - sh.gamma),
        all(sh.beta + sh.gamma),
    );
    let g = all::<P>(sh.a) - b * w0 * w0;
    (g * ds).mul_add(all::<P>(P::Scalar::one()) - b * w0 * ds, w0)
}

/// A state advanced by `h` times the rates.
#[inline(always)]
fn euler<P: Pack>(s: &State<P>, d: &State<P>, h: P::Scalar) -> State<P> {
    let h = all::<P>(h);
    State {
        zs: d.zs.mul_add(h, s.zs),
        vs: d.vs.mul_add(h, s.vs),
        zu: d.zu.mul_add(h, s.zu),
        vu: d.vu.mul_add(h, s.vu),
        y: d.y.mul_add(h, s.y),
        w: d.w.mul_add(h, s.w),
    }
}

/// k1 + 2 (k2 + k3) + k4 of one rate: six times the RK4 mean.
#[inline(always)]
fn rk4_sum<P: Pack>(k1: P, k2: P, k3: P, k4: P) -> P {
    (k2 + k3).mul_add(all(P::Scalar::of(2.0)), k1 + k4)
}

/// Six times the RK4 mean of the stage rates.
#[inline(always)]
fn combine<P: Pack>(k1: &State<P>, k2: &State<P>, k3: &State<P>, k4: &State<P>) -> State<P> {
    State {
        zs: rk4_sum(k1.zs, k2.zs, k3.zs, k4.zs),
        vs: rk4_sum(k1.vs, k2.vs, k3.vs, k4.vs),
        zu: rk4_sum(k1.zu, k2.zu, k3.zu, k4.zu),
        vu: rk4_sum(k1.vu, k2.vu, k3.vu, k4.vu),
        y: rk4_sum(k1.y, k2.y, k3.y, k4.y),
        w: rk4_sum(k1.w, k2.w, k3.w, k4.w),
    }
}

/// One integrator step of one model on a pack of trajectories; returns the new state and the
/// rates at the step's start node (which the metrics read, so no extra evaluation is needed).
pub trait Stepper: Copy + Default + Send + Sync + 'static {
    /// Whether a step's dependency chains are long (exp, divisions in series), so that the CPU
    /// interleaves more independent packs to hide their latency. Measured on W1 with AVX-512:
    /// exact-w +13 % with four register sets instead of two, classic RK4 -15 %.
    const LONG_CHAINS: bool = false;
    fn rates<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: &State<P>, zr: P)
        -> Rates<P>;
    /// Road heights at the step's start, middle and end; step h (s). Classic RK4 of
    /// [`Stepper::rates`] unless the stepper has its own scheme.
    #[inline(always)]
    fn step<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: [P; 3],
        h: P::Scalar,
    ) -> (State<P>, Rates<P>) {
        rk4(*self, sh, ln, s, zr, h)
    }
}

/// Classic RK4 of the linear model.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearRk4;

/// Classic RK4 of the MR model (w integrated like the other states).
#[derive(Clone, Copy, Debug, Default)]
pub struct MrRk4;

/// RK4 of the MR model in the mechanical states and the slip, w exact (see [`advance_w`]);
/// `BACK_TANH` = β > γ.
#[derive(Clone, Copy, Debug, Default)]
pub struct MrExactW<const BACK_TANH: bool>;

/// Classic RK4 of a stepper's rates. (Rates come through the trait, not a closure: closures are
/// not inlined into the vector code.)
#[inline(always)]
fn rk4<P: Pack, S: Stepper>(
    stepper: S,
    sh: &Shared<P::Scalar>,
    ln: &Lane<P>,
    s: &State<P>,
    zr: [P; 3],
    h: P::Scalar,
) -> (State<P>, Rates<P>) {
    let half = h * P::Scalar::of(0.5);
    let r1 = stepper.rates(sh, ln, s, zr[0]);
    let r2 = stepper.rates(sh, ln, &euler(s, &r1.d, half), zr[1]);
    let r3 = stepper.rates(sh, ln, &euler(s, &r2.d, half), zr[1]);
    let r4 = stepper.rates(sh, ln, &euler(s, &r3.d, h), zr[2]);
    let sixth = h * P::Scalar::of(1.0 / 6.0);
    (euler(s, &combine(&r1.d, &r2.d, &r3.d, &r4.d), sixth), r1)
}

/// The predictor of an exact-w stage: the RK4 Euler predictor, with w exact for the slip the
/// predictor reaches, w = Φ(w_n, u dt).
#[inline(always)]
fn exact_w_stage<P: Pack, const BACK_TANH: bool>(
    sh: &Shared<P::Scalar>,
    s: &State<P>,
    r: &Rates<P>,
    dt: P::Scalar,
) -> State<P> {
    let mut p = euler(s, &r.d, dt);
    p.w = advance_w::<P, BACK_TANH>(sh, s.w, r.slip * all(dt));
    p
}

impl Stepper for LinearRk4 {
    #[inline(always)]
    fn rates<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: P,
    ) -> Rates<P> {
        rates_linear(sh, ln, s, zr)
    }
}

impl Stepper for MrRk4 {
    #[inline(always)]
    fn rates<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: P,
    ) -> Rates<P> {
        rates_mr(sh, ln, s, zr)
    }
}

impl<const BACK_TANH: bool> Stepper for MrExactW<BACK_TANH> {
    const LONG_CHAINS: bool = true;
    #[inline(always)]
    fn rates<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: P,
    ) -> Rates<P> {
        rates_mr(sh, ln, s, zr)
    }
    #[inline(always)]
    fn step<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: [P; 3],
        h: P::Scalar,
    ) -> (State<P>, Rates<P>) {
        let half = h * P::Scalar::of(0.5);
        let r1 = rates_mr(sh, ln, s, zr[0]);
        let r2 = rates_mr(
            sh,
            ln,
            &exact_w_stage::<P, BACK_TANH>(sh, s, &r1, half),
            zr[1],
        );
        let r3 = rates_mr(
            sh,
            ln,
            &exact_w_stage::<P, BACK_TANH>(sh, s, &r2, half),
            zr[1],
        );
        let r4 = rates_mr(sh, ln, &exact_w_stage::<P, BACK_TANH>(sh, s, &r3, h), zr[2]);
        let sixth = h * P::Scalar::of(1.0 / 6.0);
        let slip = rk4_sum(r1.slip, r2.slip, r3.slip, r4.slip) * all(sixth);
        let mut next = euler(s, &combine(&r1.d, &r2.d, &r3.d, &r4.d), sixth);
        next.w = advance_w_reversing::<P, BACK_TANH>(sh, s.w, slip, r1.slip, r4.slip, h);
        (next, r1)
    }
}
