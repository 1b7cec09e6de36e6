//! The semi-active control laws of a Spencer damper (MODEL.md §12): the command voltage v from
//! the state, in [0, v_max]. The CPU twin of the shader's `command`.

use super::kernel::{Lane, Shared, State};
use super::simd::Pack;
use crate::model::ControlLaw;
use num_traits::{One, Zero};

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
