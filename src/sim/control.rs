//! The semi-active control laws of a Spencer damper (MODEL.md §12): the command voltage v from
//! the state, in [0, v_max]. The CPU twin of the shader's `command`; each law is a type, so the
//! choice is made per pipeline and nothing branches per step.

use super::kernel::{Lane, Shared, State};
use super::simd::Pack;
use num_traits::{One, Zero};

/// A control law: the command voltage v (V) at state `s`.
pub trait Law: Copy + Default + Send + Sync + 'static {
    fn command<P: Pack>(sh: &Shared<P::Scalar>, ln: &Lane<P>, s: &State<P>) -> P;
}

/// A constant voltage, the lane's gene, clipped to [0, v_max].
#[derive(Clone, Copy, Debug, Default)]
pub struct Passive;

/// On-off skyhook: the demand velocity is ż_s.
#[derive(Clone, Copy, Debug, Default)]
pub struct Skyhook;

/// Continuous skyhook: v = min(G |ż_s|, v_max) where the damper can push as the skyhook would.
#[derive(Clone, Copy, Debug, Default)]
pub struct SkyhookContinuous;

/// On-off groundhook: the demand velocity is −ż_u.
#[derive(Clone, Copy, Debug, Default)]
pub struct Groundhook;

/// Continuous hybrid: the demand velocity σ ż_s − (1 − σ) ż_u.
#[derive(Clone, Copy, Debug, Default)]
pub struct Hybrid;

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

impl Law for Passive {
    #[inline(always)]
    fn command<P: Pack>(sh: &Shared<P::Scalar>, ln: &Lane<P>, _s: &State<P>) -> P {
        ln.voltage
            .max(P::splat(P::Scalar::zero()))
            .min(P::splat(sh.v_max))
    }
}

impl Law for Skyhook {
    #[inline(always)]
    fn command<P: Pack>(sh: &Shared<P::Scalar>, _ln: &Lane<P>, s: &State<P>) -> P {
        on_off(sh, s.vs, s.vs - s.vu)
    }
}

impl Law for SkyhookContinuous {
    #[inline(always)]
    fn command<P: Pack>(sh: &Shared<P::Scalar>, ln: &Lane<P>, s: &State<P>) -> P {
        continuous(sh, ln, s.vs, s.vs - s.vu)
    }
}

impl Law for Groundhook {
    #[inline(always)]
    fn command<P: Pack>(sh: &Shared<P::Scalar>, _ln: &Lane<P>, s: &State<P>) -> P {
        on_off(sh, -s.vu, s.vs - s.vu)
    }
}

impl Law for Hybrid {
    #[inline(always)]
    fn command<P: Pack>(sh: &Shared<P::Scalar>, ln: &Lane<P>, s: &State<P>) -> P {
        let one = P::splat(P::Scalar::one());
        let demand = ln.blend * s.vs - (one - ln.blend) * s.vu;
        continuous(sh, ln, demand, s.vs - s.vu)
    }
}
