//! One step of one trajectory: the CPU twin of `shaders/quarter_car.wgsl`.
//!
//! Names, loop shape and operation order follow the shader, so a difference is easy to spot.
//! States are measured from static equilibrium (MODEL.md §1); x = z_s - z_u.

use super::Real;
use crate::model::{BoucWen, Design, Model, QuarterCar};

/// Parameters every trajectory of a batch shares, in the kernel's float type.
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
    /// α / (c0 + c1), 1/s... (N/m per N s/m): the w term of ẏ; independent of the force scale.
    pub y_alpha: T,
    /// c0 / (c0 + c1): the ẋ term of ẏ; independent of the force scale.
    pub y_c0: T,
    /// Exact-w flow where u and w agree: bound sqrt(A/(β+γ)) (m) and rate sqrt(A(β+γ)) (1/m).
    pub w_limit: T,
    pub inv_w_limit: T,
    pub w_rate: T,
    /// Where they disagree: bound sqrt(A/(β-γ)) and rate sqrt(A(β-γ)); rate 0 means β = γ,
    /// where w grows linearly in the slip.
    pub w_back_limit: T,
    pub w_back_rate: T,
}

/// Parameters of one trajectory's design.
#[derive(Clone, Copy, Debug, Default)]
pub struct Lane<T> {
    /// k_s, N/m.
    pub ks: T,
    /// Linear model: c (N s/m). MR model: the scaled c1 (N s/m).
    pub damping: T,
    /// MR model: k0 / (c0 + c1) with the scaled c0, c1, 1/s.
    pub y_k0: T,
}

/// State of one trajectory: positions m, velocities m/s; y (m) and w (m) are the damper's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct State<T> {
    pub zs: T,
    pub vs: T,
    pub zu: T,
    pub vu: T,
    pub y: T,
    pub w: T,
}

/// Time derivatives of the state, plus what the metrics read at a node.
#[derive(Clone, Copy, Debug, Default)]
pub struct Rates<T> {
    pub d: State<T>,
    /// Damper slip rate u = ẋ - ẏ, m/s (MR model).
    pub slip: T,
    /// m_s z̈_s, N.
    pub sprung_force: T,
    /// k_t (z_u - z_r), N.
    pub tyre_load: T,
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
        }
    }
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

/// Linear model (paper eq. 1-2).
#[inline(always)]
pub fn rates_linear<T: Real>(sh: &Shared<T>, ln: &Lane<T>, s: &State<T>, zr: T) -> Rates<T> {
    let x = s.zs - s.zu;
    let xd = s.vs - s.vu;
    let spring_damper = ln.ks * x + ln.damping * xd;
    let tyre = sh.tyre_stiffness * (s.zu - zr);
    Rates {
        d: State {
            zs: s.vs,
            vs: -spring_damper * sh.inv_sprung_mass,
            zu: s.vu,
            vu: (spring_damper - tyre) * sh.inv_unsprung_mass,
            y: T::zero(),
            w: T::zero(),
        },
        slip: T::zero(),
        sprung_force: -spring_damper,
        tyre_load: tyre,
    }
}

/// The MR damper's internal rates for stroke x, ẋ: returns (ẏ, u = ẋ - ẏ, F) with the
/// dynamic force F = c1 ẏ + k1 x (the preload k1 x0 is balanced at equilibrium).
#[inline(always)]
pub fn damper_rates<T: Real>(sh: &Shared<T>, ln: &Lane<T>, x: T, xd: T, y: T, w: T) -> (T, T, T) {
    let yd = sh.y_alpha * w + sh.y_c0 * xd + ln.y_k0 * (x - y);
    let u = xd - yd;
    (yd, u, ln.damping * yd + sh.k1 * x)
}

/// ẇ = -γ|u| w|w| - β u w² + A u (n = 2).
#[inline(always)]
pub fn w_rate<T: Real>(sh: &Shared<T>, u: T, w: T) -> T {
    -sh.gamma * u.abs() * w * w.abs() - sh.beta * u * w * w + sh.a * u
}

/// MR model: spring k_s in parallel with the modified Bouc-Wen damper.
#[inline(always)]
pub fn rates_mr<T: Real>(sh: &Shared<T>, ln: &Lane<T>, s: &State<T>, zr: T) -> Rates<T> {
    let x = s.zs - s.zu;
    let xd = s.vs - s.vu;
    let (yd, u, force) = damper_rates(sh, ln, x, xd, s.y, s.w);
    let suspension = ln.ks * x + force;
    let tyre = sh.tyre_stiffness * (s.zu - zr);
    Rates {
        d: State {
            zs: s.vs,
            vs: -suspension * sh.inv_sprung_mass,
            zu: s.vu,
            vu: (suspension - tyre) * sh.inv_unsprung_mass,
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
/// compile-time choice, so the lane loop has no call and no uniform branch and vectorises.
#[inline(always)]
pub fn advance_w<T: Real, const BACK_TANH: bool>(sh: &Shared<T>, w0: T, ds: T) -> T {
    let zero = T::zero();
    let one = T::one();
    let dir = if ds < zero { -one } else { one };
    let sigma = ds.abs();
    let v0 = dir * w0;
    // Back branch: slip σ0 needed to bring v from v0 < 0 to 0, and v after min(σ, σ0).
    let (sigma0, v_back) = if BACK_TANH {
        let t0 = (v0 / sh.w_back_limit).min(zero);
        let s0 = (-t0).atanh() / sh.w_back_rate;
        let tb = (sh.w_back_rate * sigma.min(s0)).tanh();
        (s0, sh.w_back_limit * (t0 + tb) / (one + t0 * tb))
    } else {
        let s0 = (-v0).max(zero) * sh.inv_a;
        (s0, v0.min(zero) + sh.a * sigma.min(s0))
    };
    // v_back is v0 itself when v0 >= 0 (σ0 = 0); otherwise the branch's end point.
    let v_start = if v0 < zero { v_back } else { v0 };
    let rest = (sigma - sigma0).max(zero);
    let t0 = v_start * sh.inv_w_limit;
    let e = (T::of(-2.0) * sh.w_rate * rest).exp_nonpos();
    dir * sh.w_limit * (t0 * (one + e) + one - e) / (one + e + t0 * (one - e))
}

/// Exact w over a step of slip `slip` (m) whose slip rate goes from `u_start` to `u_end`: if the
/// slip reverses inside the step (rates of opposite sign), w goes forward to the reversal, found
/// by linear interpolation of u, and back from there. Without this the hysteresis at each
/// reversal costs O(dt²) per reversal and the scheme is only second order. The slip before the
/// reversal is O(u' dt²), so that leg takes the second-order Taylor step of [`short_slip`]
/// (error O(dt⁶)) instead of a second exact update.
#[inline(always)]
pub fn advance_w_reversing<T: Real, const BACK_TANH: bool>(
    sh: &Shared<T>,
    w0: T,
    slip: T,
    u_start: T,
    u_end: T,
    h: T,
) -> T {
    let zero = T::zero();
    let first = if u_start * u_end < zero {
        let frac = u_start / (u_start - u_end);
        T::of(0.5) * u_start * frac * h
    } else {
        zero
    };
    advance_w::<T, BACK_TANH>(sh, short_slip(sh, w0, first), slip - first)
}

/// w after a short slip ds from w0, to second order: w0 + g ds + ½ g' g ds² with
/// g(w) = dw/ds = A - b w², b = β ± γ (+ where ds and w agree), so ½ g' g ds² = -b w0 g ds².
#[inline(always)]
pub fn short_slip<T: Real>(sh: &Shared<T>, w0: T, ds: T) -> T {
    let zero = T::zero();
    let b = if (ds >= zero) == (w0 >= zero) {
        sh.beta + sh.gamma
    } else {
        sh.beta - sh.gamma
    };
    let g = sh.a - b * w0 * w0;
    w0 + g * ds * (T::one() - b * w0 * ds)
}

/// A state advanced by `h` times the rates.
#[inline(always)]
fn euler<T: Real>(s: &State<T>, d: &State<T>, h: T) -> State<T> {
    State {
        zs: s.zs + h * d.zs,
        vs: s.vs + h * d.vs,
        zu: s.zu + h * d.zu,
        vu: s.vu + h * d.vu,
        y: s.y + h * d.y,
        w: s.w + h * d.w,
    }
}

/// The RK4 combination (k1 + 2 k2 + 2 k3 + k4) / 6 of the stage rates.
#[inline(always)]
fn combine<T: Real>(k1: &State<T>, k2: &State<T>, k3: &State<T>, k4: &State<T>) -> State<T> {
    let two = T::of(2.0);
    let sixth = T::of(1.0 / 6.0);
    let f = |a: T, b: T, c: T, d: T| (a + two * (b + c) + d) * sixth;
    State {
        zs: f(k1.zs, k2.zs, k3.zs, k4.zs),
        vs: f(k1.vs, k2.vs, k3.vs, k4.vs),
        zu: f(k1.zu, k2.zu, k3.zu, k4.zu),
        vu: f(k1.vu, k2.vu, k3.vu, k4.vu),
        y: f(k1.y, k2.y, k3.y, k4.y),
        w: f(k1.w, k2.w, k3.w, k4.w),
    }
}

/// One integrator step of one model; returns the new state and the rates at the step's start
/// node (which the metrics read, so no extra evaluation is needed).
pub trait Stepper<T: Real>: Copy + Send + Sync {
    fn rates(&self, sh: &Shared<T>, ln: &Lane<T>, s: &State<T>, zr: T) -> Rates<T>;
    /// Road heights at the step's start, middle and end; step h (s).
    fn step(
        &self,
        sh: &Shared<T>,
        ln: &Lane<T>,
        s: &State<T>,
        zr: [T; 3],
        h: T,
    ) -> (State<T>, Rates<T>);
}

/// Classic RK4 of the linear model.
#[derive(Clone, Copy, Debug)]
pub struct LinearRk4;

/// Classic RK4 of the MR model (w integrated like the other states).
#[derive(Clone, Copy, Debug)]
pub struct MrRk4;

/// RK4 of the MR model in the mechanical states and the slip, w exact (see [`advance_w`]);
/// `BACK_TANH` = β > γ.
#[derive(Clone, Copy, Debug)]
pub struct MrExactW<const BACK_TANH: bool>;

/// Classic RK4 over any rate function.
#[inline(always)]
fn rk4<T: Real>(
    rates: impl Fn(&State<T>, T) -> Rates<T>,
    s: &State<T>,
    zr: [T; 3],
    h: T,
) -> (State<T>, Rates<T>) {
    let half = h * T::of(0.5);
    let r1 = rates(s, zr[0]);
    let r2 = rates(&euler(s, &r1.d, half), zr[1]);
    let r3 = rates(&euler(s, &r2.d, half), zr[1]);
    let r4 = rates(&euler(s, &r3.d, h), zr[2]);
    (euler(s, &combine(&r1.d, &r2.d, &r3.d, &r4.d), h), r1)
}

impl<T: Real> Stepper<T> for LinearRk4 {
    #[inline(always)]
    fn rates(&self, sh: &Shared<T>, ln: &Lane<T>, s: &State<T>, zr: T) -> Rates<T> {
        rates_linear(sh, ln, s, zr)
    }
    #[inline(always)]
    fn step(
        &self,
        sh: &Shared<T>,
        ln: &Lane<T>,
        s: &State<T>,
        zr: [T; 3],
        h: T,
    ) -> (State<T>, Rates<T>) {
        rk4(|s, z| rates_linear(sh, ln, s, z), s, zr, h)
    }
}

impl<T: Real> Stepper<T> for MrRk4 {
    #[inline(always)]
    fn rates(&self, sh: &Shared<T>, ln: &Lane<T>, s: &State<T>, zr: T) -> Rates<T> {
        rates_mr(sh, ln, s, zr)
    }
    #[inline(always)]
    fn step(
        &self,
        sh: &Shared<T>,
        ln: &Lane<T>,
        s: &State<T>,
        zr: [T; 3],
        h: T,
    ) -> (State<T>, Rates<T>) {
        rk4(|s, z| rates_mr(sh, ln, s, z), s, zr, h)
    }
}

impl<T: Real, const BACK_TANH: bool> Stepper<T> for MrExactW<BACK_TANH> {
    #[inline(always)]
    fn rates(&self, sh: &Shared<T>, ln: &Lane<T>, s: &State<T>, zr: T) -> Rates<T> {
        rates_mr(sh, ln, s, zr)
    }
    #[inline(always)]
    fn step(
        &self,
        sh: &Shared<T>,
        ln: &Lane<T>,
        s: &State<T>,
        zr: [T; 3],
        h: T,
    ) -> (State<T>, Rates<T>) {
        let half = h * T::of(0.5);
        // Stage i sees w exact for the slip its RK4 predictor reaches: w_i = Φ(w_n, s_i).
        let at = |d: &State<T>, slip: T, dt: T| {
            let mut p = euler(s, d, dt);
            p.w = advance_w::<T, BACK_TANH>(sh, s.w, slip * dt);
            p
        };
        let r1 = rates_mr(sh, ln, s, zr[0]);
        let r2 = rates_mr(sh, ln, &at(&r1.d, r1.slip, half), zr[1]);
        let r3 = rates_mr(sh, ln, &at(&r2.d, r2.slip, half), zr[1]);
        let r4 = rates_mr(sh, ln, &at(&r3.d, r3.slip, h), zr[2]);
        let mean = combine(&r1.d, &r2.d, &r3.d, &r4.d);
        let two = T::of(2.0);
        let slip = (r1.slip + two * (r2.slip + r3.slip) + r4.slip) * T::of(1.0 / 6.0) * h;
        let mut next = euler(s, &mean, h);
        next.w = advance_w_reversing::<T, BACK_TANH>(sh, s.w, slip, r1.slip, r4.slip, h);
        (next, r1)
    }
}
