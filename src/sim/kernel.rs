//! One step of one trajectory: the CPU twin of `shaders/vehicle.wgsl`.
//!
//! Names, loop shape and operation order follow the shader, so a difference is easy to spot.
//! States are measured from static equilibrium (MODEL.md §1); x = z_s - z_u. Every function is
//! over a [`Pack`] of trajectories (one trajectory is the pack `f32` or `f64`); parameters the
//! batch shares stay scalars in [`Shared`].

use super::simd::{exp2_nonpos, Pack};
use super::wgsl::wgsl_struct;
use super::Real;
use crate::model::spencer::Semiactive;
use crate::model::{
    iso2631, BoucWen, ControlLaw, Design, HalfCar, HalfCarDesign, Model, QuarterCar,
};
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
        /// Spencer damper: α = αa + αb u_c (N/m, N/(m V)), c0 and c1 likewise (N s/m,
        /// N s/(m V)), the coil rate η (1/s) and the largest voltage (V). αa, c0a, c1a are the
        /// damper's α, c0, c1; the slopes, η and v_max are 0 for the fixed damper.
        pub alpha_a: T,
        pub alpha_b: T,
        pub c0_a: T,
        pub c0_b: T,
        pub c1_a: T,
        pub c1_b: T,
        pub eta: T,
        pub v_max: T,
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
        /// MR model: k0 / (c0 + c1) with the scaled c0, c1, 1/s. Spencer damper: k0 / σ_d
        /// (N/m; the kernel divides by c0(u_c) + c1(u_c)), and `damping` is σ_d.
        pub y_k0: P,
        /// Passive law's command voltage, V.
        pub voltage: P,
        /// Continuous laws' gain G, V s/m.
        pub gain: P,
        /// Hybrid law's blend σ.
        pub blend: P,
    }
}

wgsl_struct! {
    /// State of one trajectory: positions m, velocities m/s; y (m) and w (m) are the damper's,
    /// `coil` its coil state u_c (V) and `command` the controller's held command v (V), both 0
    /// for the fixed damper. The command has no rate: it changes only where the controller
    /// samples ([`sampled`]), between steps, so every step's right-hand side is smooth.
    #[derive(Clone, Copy, Debug, Default, PartialEq)]
    pub struct State<P> {
        pub zs: P,
        pub vs: P,
        pub zu: P,
        pub vu: P,
        pub y: P,
        pub w: P,
        pub coil: P,
        pub command: P,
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
        let field = damper.semiactive;
        let slope = |f: fn(&Semiactive) -> f64| c(field.as_ref().map_or(0.0, f));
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
            alpha_a: c(damper.alpha),
            alpha_b: slope(|f| f.alpha_b),
            c0_a: c(damper.c0),
            c0_b: slope(|f| f.c0_b),
            c1_a: c(damper.c1),
            c1_b: slope(|f| f.c1_b),
            eta: slope(|f| f.eta),
            v_max: slope(|f| f.v_max),
            _pad: T::zero(),
        }
    }
}

impl<T: Real> Shared<T> {
    /// Each corner's parameters of the half car `car`: its corner quarter cars' masses and tyres
    /// (the damping is each lane's, so the design they are taken at does not enter).
    pub fn half_car(car: &HalfCar, damper: &BoucWen) -> [Self; 2] {
        (car.corners(&HalfCarDesign::default())).map(|corner| Shared::new(&corner, damper))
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
        let s = design.damper_scale;
        let (damping, y_k0) = match (model, damper.semiactive) {
            (Model::Linear, _) => (design.damping, 0.0),
            (Model::Mr, None) => (s * damper.c1, damper.k0 / (s * (damper.c0 + damper.c1))),
            (Model::Mr, Some(_)) => (s, damper.k0 / s),
        };
        Lane {
            ks: T::of(design.ks),
            damping: T::of(damping),
            y_k0: T::of(y_k0),
            voltage: T::of(design.voltage),
            gain: T::of(design.control_gain),
            blend: T::of(design.blend),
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
            voltage: P::from_fn(|l| lane(l).voltage),
            gain: P::from_fn(|l| lane(l).gain),
            blend: P::from_fn(|l| lane(l).blend),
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
            coil: self.coil.lane(l),
            command: self.command.lane(l),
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
            vs: spring_damper * all(-sh.inv_sprung_mass),
            zu: s.vu,
            vu: (spring_damper - tyre) * all(sh.inv_unsprung_mass),
            y: zero,
            w: zero,
            coil: zero,
            command: zero,
        },
        slip: zero,
        sprung_force: -spring_damper,
        tyre_load: tyre,
    }
}

/// The coefficients of ẏ = y_alpha w + y_c0 ẋ + y_k0 (x - y) and of F = c1 ẏ + k1 x: fixed
/// for the paper's damper, functions of the coil state for Spencer's.
#[derive(Clone, Copy, Debug)]
pub struct Coefficients<P> {
    /// α / (c0 + c1), 1/s.
    pub y_alpha: P,
    /// c0 / (c0 + c1).
    pub y_c0: P,
    /// k0 / (c0 + c1), 1/s.
    pub y_k0: P,
    /// The scaled c1, N s/m.
    pub c1: P,
}

impl<P: Pack> Coefficients<P> {
    /// The paper's fixed damper.
    #[inline(always)]
    pub fn fixed(sh: &Shared<P::Scalar>, ln: &Lane<P>) -> Self {
        Coefficients {
            y_alpha: all(sh.y_alpha),
            y_c0: all(sh.y_c0),
            y_k0: ln.y_k0,
            c1: ln.damping,
        }
    }

    /// Spencer's damper at coil state `coil` (V): α, c0, c1 linear in it. The quotients are
    /// divisions, not products with 1 / (c0 + c1), so that a settled coil gives the fixed
    /// damper of the same α, c0, c1 bit for bit.
    #[inline(always)]
    pub fn spencer(sh: &Shared<P::Scalar>, ln: &Lane<P>, coil: P) -> Self {
        let alpha = all::<P>(sh.alpha_b).mul_add(coil, all(sh.alpha_a));
        let c0 = all::<P>(sh.c0_b).mul_add(coil, all(sh.c0_a));
        let c1 = all::<P>(sh.c1_b).mul_add(coil, all(sh.c1_a));
        let sum = c0 + c1;
        Coefficients {
            y_alpha: alpha / sum,
            y_c0: c0 / sum,
            y_k0: ln.y_k0 / sum,
            c1: ln.damping * c1,
        }
    }
}

/// The MR damper's internal rates for stroke x, ẋ: returns (ẏ, u = ẋ - ẏ, F) with the
/// dynamic force F = c1 ẏ + k1 x (the preload k1 x0 is balanced at equilibrium).
#[inline(always)]
pub fn damper_rates<P: Pack>(
    sh: &Shared<P::Scalar>,
    k: &Coefficients<P>,
    x: P,
    xd: P,
    y: P,
    w: P,
) -> (P, P, P) {
    let yd = k.y_alpha.mul_add(w, k.y_c0.mul_add(xd, k.y_k0 * (x - y)));
    let u = xd - yd;
    (yd, u, k.c1.mul_add(yd, all::<P>(sh.k1) * x))
}

/// Which MR damper a stepper integrates: its coefficients and coil rate at a state. The fixed
/// and the controlled damper are types (the fixed one skips the coil and the command at compile
/// time); the control law is a value, read only where the controller samples.
pub trait Damper: Copy + Send + Sync + 'static {
    /// Whether the damper has a coil and a controller: without, the steps skip the coil and
    /// the command at compile time.
    const COIL: bool;
    /// The coefficients at state `s` and the coil rate u̇_c (V/s).
    fn field<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
    ) -> (Coefficients<P>, P);
    /// The state with the command resampled from it (the controller's sample).
    #[inline(always)]
    fn hold<P: Pack>(&self, _sh: &Shared<P::Scalar>, _ln: &Lane<P>, s: State<P>) -> State<P> {
        s
    }
    /// The state at rest with the coil settled at its command there.
    #[inline(always)]
    fn settle<P: Pack>(&self, _sh: &Shared<P::Scalar>, _ln: &Lane<P>, s: State<P>) -> State<P> {
        s
    }
}

/// The paper's damper at its one field: the coil state stays 0.
#[derive(Clone, Copy, Debug, Default)]
pub struct FixedDamper;

/// Spencer's damper under the control law `law`: u̇_c = η (v − u_c), v the command
/// [`command`] held since the controller's last sample.
#[derive(Clone, Copy, Debug)]
pub struct SpencerDamper {
    pub law: ControlLaw,
}

impl Damper for FixedDamper {
    const COIL: bool = false;
    #[inline(always)]
    fn field<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        _s: &State<P>,
    ) -> (Coefficients<P>, P) {
        (Coefficients::fixed(sh, ln), all(P::Scalar::zero()))
    }
}

impl Damper for SpencerDamper {
    const COIL: bool = true;
    #[inline(always)]
    fn field<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
    ) -> (Coefficients<P>, P) {
        let coil_rate = all::<P>(sh.eta) * (s.command - s.coil);
        (Coefficients::spencer(sh, ln, s.coil), coil_rate)
    }
    #[inline(always)]
    fn hold<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: State<P>) -> State<P> {
        State {
            command: command(self.law, sh, ln, &s),
            ..s
        }
    }
    #[inline(always)]
    fn settle<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: State<P>) -> State<P> {
        let command = command(self.law, sh, ln, &s);
        State {
            coil: command,
            command,
            ..s
        }
    }
}

// The semi-active control laws of a Spencer damper (MODEL.md §12): the command voltage v from
// the state, in [0, v_max]. The twin of the shader's `command`.

/// Whether a damper force along the demand velocity `demand` (m/s) is one a semi-active damper
/// can produce, i.e. opposes the stroke rate ẋ: demand · ẋ > 0.
#[inline(always)]
fn producible<P: Pack>(demand: P, xd: P) -> P::Mask {
    P::splat(P::Scalar::zero()).lt(demand * xd)
}

/// v_max where the demand can be produced, else 0.
#[inline(always)]
fn on_off<P: Pack>(sh: &Shared<P::Scalar>, demand: P, xd: P) -> P {
    let zero = P::splat(P::Scalar::zero());
    P::select(producible(demand, xd), P::splat(sh.v_max), zero)
}

/// min(G |demand|, v_max) where the demand can be produced, else 0.
#[inline(always)]
fn continuous<P: Pack>(sh: &Shared<P::Scalar>, ln: &Lane<P>, demand: P, xd: P) -> P {
    let zero = P::splat(P::Scalar::zero());
    let v = (ln.gain * demand.abs()).min(P::splat(sh.v_max));
    P::select(producible(demand, xd), v, zero)
}

/// The command voltage v (V) of `law` at state `s`. The law is the same for a whole batch and
/// is read only where the controller samples (every control period), so the match costs nothing
/// per step; the shader folds its twin on the pipeline constant `LAW`.
#[inline(always)]
pub fn command<P: Pack>(law: ControlLaw, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: &State<P>) -> P {
    let xd = s.vs - s.vu;
    match law {
        // A constant voltage, the lane's gene, clipped to [0, v_max].
        ControlLaw::Passive => ln
            .voltage
            .max(P::splat(P::Scalar::zero()))
            .min(P::splat(sh.v_max)),
        // On-off skyhook: the demand velocity is ż_s.
        ControlLaw::Skyhook => on_off(sh, s.vs, xd),
        // Continuous skyhook: v = min(G |ż_s|, v_max) where the damper can push as the skyhook
        // would.
        ControlLaw::SkyhookContinuous => continuous(sh, ln, s.vs, xd),
        // On-off groundhook: the demand velocity is −ż_u.
        ControlLaw::Groundhook => on_off(sh, -s.vu, xd),
        // Continuous hybrid: the demand velocity σ ż_s − (1 − σ) ż_u.
        ControlLaw::Hybrid => {
            let one = P::splat(P::Scalar::one());
            let demand = ln.blend * s.vs - (one - ln.blend) * s.vu;
            continuous(sh, ln, demand, xd)
        }
    }
}

/// ẇ = -γ|u| w|w| - β u w² + A u (n = 2), written as (-γ |u w| - β u w) w + A u: |u| |w| is
/// |u w|, so one product serves both hysteresis terms (6 operations instead of 10).
#[inline(always)]
pub fn w_rate<P: Pack>(sh: &Shared<P::Scalar>, u: P, w: P) -> P {
    let uw = u * w;
    let shrink = all::<P>(-sh.gamma).mul_add(uw.abs(), all::<P>(-sh.beta) * uw);
    shrink.mul_add(w, all::<P>(sh.a) * u)
}

/// MR model: spring k_s in parallel with the modified Bouc-Wen damper `D`.
#[inline(always)]
pub fn rates_mr<P: Pack, D: Damper>(
    damper: &D,
    sh: &Shared<P::Scalar>,
    ln: &Lane<P>,
    s: &State<P>,
    zr: P,
) -> Rates<P> {
    let x = s.zs - s.zu;
    let xd = s.vs - s.vu;
    let (k, coil_rate) = damper.field(sh, ln, s);
    let (yd, u, force) = damper_rates(sh, &k, x, xd, s.y, s.w);
    let suspension = ln.ks.mul_add(x, force);
    let tyre = all::<P>(sh.tyre_stiffness) * (s.zu - zr);
    Rates {
        d: State {
            zs: s.vs,
            vs: suspension * all(-sh.inv_sprung_mass),
            zu: s.vu,
            vu: (suspension - tyre) * all(sh.inv_unsprung_mass),
            y: yd,
            w: w_rate(sh, u, s.w),
            coil: coil_rate,
            command: all(P::Scalar::zero()),
        },
        slip: u,
        sprung_force: -suspension,
        tyre_load: tyre,
    }
}

/// Exact w after a slip ds = `rate` · `dt` (m/s times s) from w0: in the slip,
/// dw/ds = A - (β + γ sgn(u w)) w² is a Riccati equation. Where w is against the slip (u w < 0) the "back" branch (β - γ) first brings w to
/// 0; then the tanh branch (β + γ) from there. With the slip σ = |ds|, t0 = w/a at the start of
/// that branch and e = e^{-2kσ}, w = a tanh(k ds + atanh(t0)) is
/// a (t0 (1 + e) + m) / (1 + e + t0 m), m = sgn(ds) (1 - e): the sign of the slip enters once.
///
/// `BACK_TANH` is whether β > γ (a tanh back branch, with an atanh) or β = γ (linear): a
/// compile-time choice, so the default damper's step has no call and no uniform branch (a
/// branch on a run-time flag, always predicted, cost W1 exact-w 10 % on AVX2).
#[inline(always)]
pub fn advance_w<P: Pack, const BACK_TANH: bool>(
    sh: &Shared<P::Scalar>,
    w0: P,
    rate: P,
    dt: P::Scalar,
) -> P {
    let zero = all::<P>(P::Scalar::zero());
    let one = all::<P>(P::Scalar::one());
    // 2^(x log2 e) = e^x: the argument of e^{-2kσ} per metre of slip, in powers of 2.
    let per_slip = P::Scalar::of(-2.0 * std::f64::consts::LOG2_E) * sh.w_rate;
    let back = (rate * w0).lt(zero);
    // w_start is w where the back branch hands over to the tanh branch, `decay` the power of 2
    // of e for the slip left for that.
    let (w_start, decay) = if BACK_TANH {
        // In the frame of the slip (v = sgn(ds) w): σ0 = atanh(-v0 / b) / k_b is the slip the
        // back branch needs (0 when v0 >= 0).
        let dir = P::select(rate.lt(zero), -one, one);
        let sigma = rate.abs() * all(dt);
        let t0 = (dir * w0 * all(sh.inv_w_back_limit)).min(zero);
        let sigma0 = (-t0).map(|t| t.atanh()) * all(sh.inv_w_back_rate);
        let tb = (all::<P>(sh.w_back_rate) * sigma.min(sigma0)).map(|x| x.tanh());
        let v_back = all::<P>(sh.w_back_limit) * (t0 + tb) / t0.mul_add(tb, one);
        let rest = (sigma - sigma0).max(zero);
        (P::select(back, dir * v_back, w0), rest * all(per_slip))
    } else {
        let forward = rate.abs() * all(per_slip * dt);
        if P::any(back) {
            // Linear: |w| falls at rate A and reaches 0 after a slip |w0| / A. Only the steps
            // just after a reversal of the slip have lanes here, so most packs skip it (W1:
            // +11-30 %); the other lanes take the same values as without it, bit for bit.
            let dir = P::select(rate.lt(zero), -one, one);
            let sigma = rate.abs() * all(dt);
            let v0 = dir * w0;
            let v_start = all::<P>(sh.a).mul_add(sigma, v0).min(zero);
            let rest = v0.mul_add(all(sh.inv_a), sigma).max(zero);
            (
                P::select(back, dir * v_start, w0),
                P::select(back, rest * all(per_slip), forward),
            )
        } else {
            (w0, forward)
        }
    };
    // a t0 = w_start, and a m straight from e: the division waits for one fused step less.
    let t0 = w_start * all(sh.inv_w_limit);
    let e = exp2_nonpos(decay);
    let one_plus = one + e;
    let signed = (one - e).copy_sign(rate);
    let a = all::<P>(sh.w_limit);
    let a_signed = (-a).mul_add(e, a).copy_sign(rate);
    w_start.mul_add(one_plus, a_signed) / t0.mul_add(signed, one_plus)
}

/// Exact w over a step whose slip is `rate` · `dt` (m) and whose slip rate goes from `u_start`
/// to `u_end`: if the slip reverses inside the step (rates of opposite sign), w goes forward to
/// the reversal, found by linear interpolation of u, and back from there. Without this the
/// hysteresis at each reversal costs O(dt²) per reversal and the scheme is only second order.
/// The slip before the reversal is O(u' dt²), so that leg takes the second-order Taylor step of
/// [`short_slip`] (error O(dt⁶)) instead of a second exact update.
#[inline(always)]
pub fn advance_w_reversing<P: Pack, const BACK_TANH: bool>(
    sh: &Shared<P::Scalar>,
    w0: P,
    rate: P,
    dt: P::Scalar,
    u_start: P,
    u_end: P,
    h: P::Scalar,
) -> P {
    let zero = all::<P>(P::Scalar::zero());
    let reversing = (u_start * u_end).lt(zero);
    // Reversals are rare: most steps of most packs skip this leg.
    if !P::any(reversing) {
        return advance_w::<P, BACK_TANH>(sh, w0, rate, dt);
    }
    // Where the rates do not change sign the quotient may be 0/0: it is not selected, and the
    // slip left, rate - 0 / dt, is the rate itself, bit for bit.
    let frac = u_start / (u_start - u_end);
    let first = P::select(
        reversing,
        all::<P>(P::Scalar::of(0.5) * h) * u_start * frac,
        zero,
    );
    let rest = rate - first / all(dt);
    advance_w::<P, BACK_TANH>(sh, short_slip(sh, w0, first), rest, dt)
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

/// `[f(0), f(1), .., f(N - 1)]` for an expression in the corner index `$c`, written out as a
/// loop rather than a closure: closures are not inlined into the vector code.
macro_rules! per_corner {
    ($n:expr, $c:ident => $e:expr) => {{
        let $c = 0;
        let mut out = [$e; $n];
        for $c in 1..$n {
            out[$c] = $e;
        }
        out
    }};
}
pub(crate) use per_corner;

/// How a vehicle's corners share its body. Each corner's rates are first computed as a quarter
/// car's ([`Stepper::rates`], its `sprung_force` the corner suspension's upward force on the
/// body); `couple` then makes them the vehicle's. The quarter car's one corner is its body
/// ([`Alone`]); the half car's corners carry one rigid body ([`RigidBody`]), and a full car
/// would be four corners on one.
pub trait Body<T: Real, const N: usize>: Copy + Send + Sync + 'static {
    /// Whether the body moves in ways of its own that the metrics measure (heave, pitch, a
    /// seat): without, the sums skip them at compile time.
    const MOTION: bool = false;
    fn couple<P: Pack<Scalar = T>>(&self, r: &mut [Rates<P>; N]);
    /// The body's own motion at a node, from the coupled rates.
    #[inline(always)]
    fn motion<P: Pack<Scalar = T>>(&self, _r: &[Rates<P>; N]) -> Motion<P> {
        let zero = all::<P>(T::zero());
        Motion {
            heave: zero,
            pitch: zero,
            seat: zero,
        }
    }
}

/// A body's own accelerations at a node.
#[derive(Clone, Copy, Debug)]
pub struct Motion<P> {
    /// Heave of the centre of mass z̈, m/s².
    pub heave: P,
    /// Pitch θ̈ (nose up), rad/s².
    pub pitch: P,
    /// The seat's z̈ + d_s θ̈, m/s².
    pub seat: P,
}

/// The quarter car: the body is the corner's sprung mass, whose rates are already the car's.
#[derive(Clone, Copy, Debug, Default)]
pub struct Alone;

impl<T: Real> Body<T, 1> for Alone {
    #[inline(always)]
    fn couple<P: Pack<Scalar = T>>(&self, _r: &mut [Rates<P>; 1]) {}
}

wgsl_struct! {
    /// A rigid body over the two corners of a half car (MODEL.md §9), in the kernel's float
    /// type; the shader's `body`. A full car's would be the same over four.
    #[derive(Clone, Copy, Debug)]
    pub struct RigidBody<T> {
        /// The body's mobility c_ij = 1/m_b + x_i x_j / I_p (1/kg): the acceleration of the body
        /// above corner i per unit upward force at corner j ([`HalfCar::mobility`]).
        pub mobility: [[T; 2]; 2],
        /// The static corner masses m_i (kg): J1's force at corner i is m_i z̈_bi.
        pub corner_mass: [T; 2],
        /// Heave, pitch and the seat's acceleration as combinations of the body's accelerations
        /// above the corners (the body is rigid): z̈ = Σ_i heave_i z̈_bi, and so on.
        pub heave: [T; 2],
        pub pitch: [T; 2],
        pub seat: [T; 2],
    }
}

impl<T: Real> RigidBody<T> {
    pub fn new(car: &HalfCar) -> Self {
        let [xf, xr] = car.axles.map(|axle| axle.position);
        let l = xf - xr;
        // z_bi = z + x_i θ, solved for z and θ.
        let heave = [-xr / l, xf / l];
        let pitch = [1.0 / l, -1.0 / l];
        let d = car.seat_offset;
        let seat = [heave[0] + d * pitch[0], heave[1] + d * pitch[1]];
        RigidBody {
            mobility: car.mobility().map(|row| row.map(T::of)),
            corner_mass: car.corner_masses().map(T::of),
            heave: heave.map(T::of),
            pitch: pitch.map(T::of),
            seat: seat.map(T::of),
        }
    }
}

impl<T: Real> Body<T, 2> for RigidBody<T> {
    const MOTION: bool = true;

    /// z̈_bi = Σ_j c_ij f_j from the corners' upward forces f_j; J1's force is m_i z̈_bi.
    #[inline(always)]
    fn couple<P: Pack<Scalar = T>>(&self, r: &mut [Rates<P>; 2]) {
        let force = [r[0].sprung_force, r[1].sprung_force];
        for (i, ri) in r.iter_mut().enumerate() {
            let c = self.mobility[i];
            let acc = all::<P>(c[0]).mul_add(force[0], all::<P>(c[1]) * force[1]);
            ri.d.vs = acc;
            ri.sprung_force = all::<P>(self.corner_mass[i]) * acc;
        }
    }

    #[inline(always)]
    fn motion<P: Pack<Scalar = T>>(&self, r: &[Rates<P>; 2]) -> Motion<P> {
        let of = |k: [T; 2]| all::<P>(k[0]).mul_add(r[0].d.vs, all::<P>(k[1]) * r[1].d.vs);
        Motion {
            heave: of(self.heave),
            pitch: of(self.pitch),
            seat: of(self.seat),
        }
    }
}

/// Every corner's rates at states `s` on road heights `zr`, coupled through the body.
#[inline(always)]
pub(crate) fn corner_rates<P: Pack, S: Stepper, B: Body<P::Scalar, N>, const N: usize>(
    stepper: &S,
    body: &B,
    sh: &[Shared<P::Scalar>; N],
    ln: &[Lane<P>; N],
    s: &[State<P>; N],
    zr: [P; N],
) -> [Rates<P>; N] {
    let mut r = per_corner!(N, c => stepper.rates(&sh[c], &ln[c], &s[c], zr[c]));
    body.couple(&mut r);
    r
}

/// Every corner's road height at node `k` of a step (0 start, 1 middle, 2 end).
#[inline(always)]
fn node<P: Pack, const N: usize>(zr: &[[P; 3]; N], k: usize) -> [P; N] {
    per_corner!(N, c => zr[c][k])
}

/// A state advanced by `h` times the rates; the held command is carried, and the coil of a
/// stepper without one is left alone (at compile time).
#[inline(always)]
fn euler<P: Pack, S: Stepper>(s: &State<P>, d: &State<P>, h: P::Scalar) -> State<P> {
    let h = all::<P>(h);
    State {
        zs: d.zs.mul_add(h, s.zs),
        vs: d.vs.mul_add(h, s.vs),
        zu: d.zu.mul_add(h, s.zu),
        vu: d.vu.mul_add(h, s.vu),
        y: d.y.mul_add(h, s.y),
        w: d.w.mul_add(h, s.w),
        coil: if S::COIL {
            d.coil.mul_add(h, s.coil)
        } else {
            s.coil
        },
        command: s.command,
    }
}

/// k1 + 2 (k2 + k3) + k4 of one rate: six times the RK4 mean.
#[inline(always)]
fn rk4_sum<P: Pack>(k1: P, k2: P, k3: P, k4: P) -> P {
    (k2 + k3).mul_add(all(P::Scalar::of(2.0)), k1 + k4)
}

/// Six times the RK4 mean of the stage rates (the coil's only for a stepper with one; the
/// command has no rate).
#[inline(always)]
fn combine<P: Pack, S: Stepper>(
    k1: &State<P>,
    k2: &State<P>,
    k3: &State<P>,
    k4: &State<P>,
) -> State<P> {
    let zero = all::<P>(P::Scalar::zero());
    State {
        zs: rk4_sum(k1.zs, k2.zs, k3.zs, k4.zs),
        vs: rk4_sum(k1.vs, k2.vs, k3.vs, k4.vs),
        zu: rk4_sum(k1.zu, k2.zu, k3.zu, k4.zu),
        vu: rk4_sum(k1.vu, k2.vu, k3.vu, k4.vu),
        y: rk4_sum(k1.y, k2.y, k3.y, k4.y),
        w: rk4_sum(k1.w, k2.w, k3.w, k4.w),
        coil: if S::COIL {
            rk4_sum(k1.coil, k2.coil, k3.coil, k4.coil)
        } else {
            zero
        },
        command: zero,
    }
}

/// One integrator step of one model on a pack of trajectories; returns the new state and the
/// rates at the step's start node (which the metrics read, so no extra evaluation is needed).
pub trait Stepper: Copy + Send + Sync + 'static {
    /// Whether a step's dependency chains are long (exp, divisions in series), so that the CPU
    /// interleaves more independent packs to hide their latency. Measured on W1 with AVX-512:
    /// exact-w +13 % with four register sets instead of two, classic RK4 -15 %.
    const LONG_CHAINS: bool = false;
    /// Whether batches of this stepper are rare: β > γ, a damper fitted so (the paper's and
    /// Spencer's have β = γ). The CPU compiles no AVX-512 copy of a rare stepper.
    const RARE: bool = false;
    /// Whether the damper has a coil and a controller ([`Damper::COIL`]).
    const COIL: bool = false;
    /// Whether this is the default integrator's stepper (exact-w), the hot path.
    const EXACT_W: bool = false;
    fn rates<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: &State<P>, zr: P)
        -> Rates<P>;
    /// One step of every corner of a vehicle whose corners share `body`: road heights at the
    /// step's start, middle and end (per corner); step h (s). Classic RK4 of
    /// [`Stepper::rates`] unless the stepper has its own scheme.
    #[inline(always)]
    fn step<P: Pack, B: Body<P::Scalar, N>, const N: usize>(
        &self,
        body: &B,
        sh: &[Shared<P::Scalar>; N],
        ln: &[Lane<P>; N],
        s: &[State<P>; N],
        zr: [[P; 3]; N],
        h: P::Scalar,
    ) -> ([State<P>; N], [Rates<P>; N]) {
        rk4(*self, body, sh, ln, s, zr, h)
    }
    /// One step of a quarter car: one corner, its own body ([`Stepper::step`] with [`Alone`]).
    #[inline(always)]
    fn step_quarter_car<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: [P; 3],
        h: P::Scalar,
    ) -> (State<P>, Rates<P>) {
        let sh = std::array::from_ref(sh);
        let ([next], [r]) = self.step(&Alone, sh, std::array::from_ref(ln), &[*s], [zr], h);
        (next, r)
    }
    /// The state at rest with any internal state settled (the coil at its command).
    #[inline(always)]
    fn settle<P: Pack>(&self, _sh: &Shared<P::Scalar>, _ln: &Lane<P>, s: State<P>) -> State<P> {
        s
    }
    /// The state with the controller's command resampled from it ([`Damper::hold`]).
    #[inline(always)]
    fn hold<P: Pack>(&self, _sh: &Shared<P::Scalar>, _ln: &Lane<P>, s: State<P>) -> State<P> {
        s
    }
}

/// The start state of step n (global, warm-up included) after the controller's sample: the
/// command is resampled where n starts a control period of `control_steps` steps and held
/// until the next (zero-order hold). Compile-time absent for a stepper without a coil.
#[inline(always)]
pub fn sampled<P: Pack, S: Stepper>(
    stepper: S,
    sh: &Shared<P::Scalar>,
    ln: &Lane<P>,
    s: State<P>,
    n: u64,
    control_steps: u64,
) -> State<P> {
    if S::COIL && n.is_multiple_of(control_steps) {
        stepper.hold(sh, ln, s)
    } else {
        s
    }
}

/// Classic RK4 of the linear model.
#[derive(Clone, Copy, Debug, Default)]
pub struct LinearRk4;

/// Classic RK4 of the MR model with damper `D` (w and the coil integrated like the other
/// states).
#[derive(Clone, Copy, Debug, Default)]
pub struct MrRk4<D = FixedDamper> {
    pub damper: D,
}

/// RK4 of the MR model with damper `D` in the mechanical states, the coil and the slip, w exact
/// (see [`advance_w`]: A, β, γ do not depend on the field, so the flow in the slip is the same
/// whatever the coil does); `BACK_TANH` = β > γ.
#[derive(Clone, Copy, Debug, Default)]
pub struct MrExactW<const BACK_TANH: bool, D = FixedDamper> {
    pub damper: D,
}

/// Classic RK4 of a stepper's rates, every corner at once. (Rates come through the trait, not a
/// closure: closures are not inlined into the vector code.)
#[inline(always)]
fn rk4<P: Pack, S: Stepper, B: Body<P::Scalar, N>, const N: usize>(
    stepper: S,
    body: &B,
    sh: &[Shared<P::Scalar>; N],
    ln: &[Lane<P>; N],
    s: &[State<P>; N],
    zr: [[P; 3]; N],
    h: P::Scalar,
) -> ([State<P>; N], [Rates<P>; N]) {
    let half = h * P::Scalar::of(0.5);
    let r1 = corner_rates(&stepper, body, sh, ln, s, node(&zr, 0));
    let p2 = per_corner!(N, c => euler::<P, S>(&s[c], &r1[c].d, half));
    let r2 = corner_rates(&stepper, body, sh, ln, &p2, node(&zr, 1));
    let p3 = per_corner!(N, c => euler::<P, S>(&s[c], &r2[c].d, half));
    let r3 = corner_rates(&stepper, body, sh, ln, &p3, node(&zr, 1));
    let p4 = per_corner!(N, c => euler::<P, S>(&s[c], &r3[c].d, h));
    let r4 = corner_rates(&stepper, body, sh, ln, &p4, node(&zr, 2));
    let sixth = h * P::Scalar::of(1.0 / 6.0);
    let next = per_corner!(N, c => {
        let mean = combine::<P, S>(&r1[c].d, &r2[c].d, &r3[c].d, &r4[c].d);
        euler::<P, S>(&s[c], &mean, sixth)
    });
    (next, r1)
}

/// The predictor of an exact-w stage: the RK4 Euler predictor, with w exact for the slip the
/// predictor reaches, w = Φ(w_n, u dt).
#[inline(always)]
fn exact_w_stage<P: Pack, S: Stepper, const BACK_TANH: bool>(
    sh: &Shared<P::Scalar>,
    s: &State<P>,
    r: &Rates<P>,
    dt: P::Scalar,
) -> State<P> {
    let mut p = euler::<P, S>(s, &r.d, dt);
    p.w = advance_w::<P, BACK_TANH>(sh, s.w, r.slip, dt);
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

impl<D: Damper> Stepper for MrRk4<D> {
    const COIL: bool = D::COIL;
    #[inline(always)]
    fn rates<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: P,
    ) -> Rates<P> {
        rates_mr(&self.damper, sh, ln, s, zr)
    }
    #[inline(always)]
    fn settle<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: State<P>) -> State<P> {
        self.damper.settle(sh, ln, s)
    }
    #[inline(always)]
    fn hold<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: State<P>) -> State<P> {
        self.damper.hold(sh, ln, s)
    }
}

impl<const BACK_TANH: bool, D: Damper> Stepper for MrExactW<BACK_TANH, D> {
    const LONG_CHAINS: bool = true;
    const RARE: bool = BACK_TANH;
    const EXACT_W: bool = true;
    const COIL: bool = D::COIL;
    #[inline(always)]
    fn rates<P: Pack>(
        &self,
        sh: &Shared<P::Scalar>,
        ln: &Lane<P>,
        s: &State<P>,
        zr: P,
    ) -> Rates<P> {
        rates_mr(&self.damper, sh, ln, s, zr)
    }
    #[inline(always)]
    fn settle<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: State<P>) -> State<P> {
        self.damper.settle(sh, ln, s)
    }
    #[inline(always)]
    fn hold<P: Pack>(&self, sh: &Shared<P::Scalar>, ln: &Lane<P>, s: State<P>) -> State<P> {
        self.damper.hold(sh, ln, s)
    }
    #[inline(always)]
    fn step<P: Pack, B: Body<P::Scalar, N>, const N: usize>(
        &self,
        body: &B,
        sh: &[Shared<P::Scalar>; N],
        ln: &[Lane<P>; N],
        s: &[State<P>; N],
        zr: [[P; 3]; N],
        h: P::Scalar,
    ) -> ([State<P>; N], [Rates<P>; N]) {
        let half = h * P::Scalar::of(0.5);
        let r1 = corner_rates(self, body, sh, ln, s, node(&zr, 0));
        let p2 =
            per_corner!(N, c => exact_w_stage::<P, Self, BACK_TANH>(&sh[c], &s[c], &r1[c], half));
        let r2 = corner_rates(self, body, sh, ln, &p2, node(&zr, 1));
        let p3 =
            per_corner!(N, c => exact_w_stage::<P, Self, BACK_TANH>(&sh[c], &s[c], &r2[c], half));
        let r3 = corner_rates(self, body, sh, ln, &p3, node(&zr, 1));
        let p4 = per_corner!(N, c => exact_w_stage::<P, Self, BACK_TANH>(&sh[c], &s[c], &r3[c], h));
        let r4 = corner_rates(self, body, sh, ln, &p4, node(&zr, 2));
        let sixth = h * P::Scalar::of(1.0 / 6.0);
        let next = per_corner!(N, c => {
            let slip = rk4_sum(r1[c].slip, r2[c].slip, r3[c].slip, r4[c].slip);
            let mean = combine::<P, Self>(&r1[c].d, &r2[c].d, &r3[c].d, &r4[c].d);
            let mut next = euler::<P, Self>(&s[c], &mean, sixth);
            next.w = advance_w_reversing::<P, BACK_TANH>(
                &sh[c], s[c].w, slip, sixth, r1[c].slip, r4[c].slip, h,
            );
            next
        });
        (next, r1)
    }
}
