//! The MR damper alone under a prescribed stroke x(t): its force-displacement and
//! force-velocity loops, from the same damper rates the quarter-car kernel uses.

use super::kernel::{damper_rates, w_rate, Coefficients, Lane, Shared};
use crate::model::{BoucWen, Design, Model, QuarterCar};

/// One sample of the damper's response.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrokeSample {
    /// Time, s.
    pub t: f64,
    /// Stroke x, m.
    pub x: f64,
    /// Stroke rate ẋ, m/s.
    pub xd: f64,
    /// Dynamic damper force F = c1 ẏ + k1 x, N.
    pub force: f64,
}

/// Integrates the damper's internal states (y, w) by classic RK4 in f64 with `steps` steps over
/// `duration` (s), for the stroke `stroke(t) = (x, ẋ)`; `scale` multiplies α, c0 and c1.
pub fn prescribed_stroke(
    damper: &BoucWen,
    scale: f64,
    stroke: impl Fn(f64) -> (f64, f64),
    duration: f64,
    steps: usize,
) -> Vec<StrokeSample> {
    // A Spencer damper is taken at zero field: the stroke has no controller.
    let damper = &BoucWen {
        semiactive: None,
        ..damper.clone()
    };
    let sh = Shared::<f64>::new(&QuarterCar::default(), damper);
    let design = Design {
        damper_scale: scale,
        ..Design::default()
    };
    let ln = Lane::<f64>::new(Model::Mr, damper, &design);
    let k = Coefficients::fixed(&sh, &ln);
    // (ẏ, ẇ, F) at time t for internal states (y, w).
    let rates = |t: f64, y: f64, w: f64| {
        let (x, xd) = stroke(t);
        let (yd, u, force) = damper_rates(&sh, &k, x, xd, y, w);
        (yd, w_rate(&sh, u, w), force)
    };
    let h = duration / steps as f64;
    let (mut y, mut w) = (0.0, 0.0);
    let mut out = Vec::with_capacity(steps + 1);
    for i in 0..=steps {
        let t = i as f64 * h;
        let (x, xd) = stroke(t);
        let (a1, b1, force) = rates(t, y, w);
        out.push(StrokeSample { t, x, xd, force });
        let (a2, b2, _) = rates(t + h / 2.0, y + h / 2.0 * a1, w + h / 2.0 * b1);
        let (a3, b3, _) = rates(t + h / 2.0, y + h / 2.0 * a2, w + h / 2.0 * b2);
        let (a4, b4, _) = rates(t + h, y + h * a3, w + h * b3);
        y += h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4);
        w += h / 6.0 * (b1 + 2.0 * (b2 + b3) + b4);
    }
    out
}
