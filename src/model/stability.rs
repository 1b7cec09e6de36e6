//! The largest step a design's trajectories can take (MODEL.md §8): classic RK4 advances the
//! mechanical states (and, with `--integrator rk4`, the Bouc-Wen w) and is stable only for
//! |λ| h ≤ 2.785 on its fastest mode. Past that every trajectory diverges or is wrong while
//! finite, so a step at or past the limit is refused before anything is integrated.

use super::frequency::LinearResponse;
use super::road::{Harmonics, RoadPsd};
use super::{BoucWen, Design, Model, QuarterCar};
use crate::error::{Error, Result};
use std::f64::consts::PI;

/// |λ| h of the RK4 stability limit on the real axis (2.83 on the imaginary one).
pub const RK4_LIMIT: f64 = 2.785;

/// Peak slip rate over the RMS suspension velocity of the linear car with the damper's viscous
/// part. Measured with classic RK4 in f64 against a converged run (classes A-C, damper scales
/// 1, 0.3 and 0.1, 10-40 m/s, 8 and 64 roads of 100 m): J1 goes wrong by 1e-5 to 1e-2 and w
/// past its bound sqrt(A/(β+γ)) by up to 50 % from 0.7 to 1.0 of the limit a factor of 2.5 gave
/// (class C at 5e-5 s, a tenth of the damper's force on class A at 7e-5 s), and holds to 1e-7
/// at 0.65 of it; 5 leaves a margin of 1.3 on the worst case. f32 goes wrong at the same steps,
/// no sooner: it is the stability limit, not rounding.
const SLIP_PEAK_OVER_RMS: f64 = 5.0;

/// Log-spaced panels of the RMS suspension velocity's band integral (a 1 % estimate suffices).
const RATE_PANELS: usize = 2000;

/// One mode of the linearised car and its rate |λ|, 1/s.
#[derive(Clone, Debug, PartialEq)]
pub struct Mode {
    /// What the user recognises: "wheel-hop mode 9.57 Hz".
    pub name: String,
    pub rate: f64,
}

impl Mode {
    fn oscillator(name: &str, stiffness: f64, mass: f64) -> Mode {
        let omega = (stiffness / mass).sqrt();
        let hz = omega / (2.0 * PI);
        Mode {
            name: match hz < 1e4 {
                true => format!("{name} {hz:.2} Hz"),
                false => format!("{name} {hz:.3e} Hz"),
            },
            rate: omega,
        }
    }

    /// The largest step RK4 is stable at on this mode, s (0 for a rate that overflows).
    pub fn step_limit(&self) -> f64 {
        match self.rate.is_finite() {
            true => RK4_LIMIT / self.rate,
            false => 0.0,
        }
    }
}

/// The damper's viscous coefficient at low velocity (c0 c1 / (c0 + c1), its plastic branch) and
/// the rate of its internal element k0 / (c0 + c1), for `design`'s damper scale, at the field
/// `volts` of a Spencer damper (0 for the fixed one).
fn mr_terms(damper: &BoucWen, design: &Design, volts: f64) -> (f64, f64) {
    let field = |zero: f64, slope: fn(&super::spencer::Semiactive) -> f64| {
        zero + damper.semiactive.as_ref().map_or(0.0, |s| slope(s) * volts)
    };
    let s = design.damper_scale;
    let c0 = s * field(damper.c0, |f| f.c0_b);
    let c1 = s * field(damper.c1, |f| f.c1_b);
    (c0 * c1 / (c0 + c1), damper.k0 / (c0 + c1))
}

/// The linear damping that stands for `model`'s damper: c, or the MR damper's viscous part at
/// the field `volts`.
fn viscous(model: Model, damper: &BoucWen, design: &Design, volts: f64) -> f64 {
    match model {
        Model::Linear => design.damping,
        Model::Mr => mr_terms(damper, design, volts).0,
    }
}

/// The mechanical modes of `design` on `car`: the wheel hop, the body over the suspension and
/// the damping rate c (1/m_u + 1/m_s) of the relative motion (its overdamped limit), with the
/// damper at its strongest (the largest field of a Spencer damper), and the MR damper's internal
/// element.
pub fn mechanical_modes(
    car: &QuarterCar,
    model: Model,
    damper: &BoucWen,
    design: &Design,
) -> Vec<Mode> {
    let volts = damper.semiactive.as_ref().map_or(0.0, |s| s.v_max);
    let c = viscous(model, damper, design, volts);
    let mut modes = vec![
        Mode::oscillator(
            "wheel-hop mode",
            design.ks + car.tyre_stiffness,
            car.unsprung_mass,
        ),
        Mode::oscillator("body mode", design.ks, car.sprung_mass),
        Mode {
            name: format!("damping rate c (1/m_u + 1/m_s) with c = {c:.4e} N s/m"),
            rate: c * (1.0 / car.unsprung_mass + 1.0 / car.sprung_mass),
        },
    ];
    if model == Model::Mr {
        let rate = mr_terms(damper, design, volts).1;
        modes.push(Mode {
            name: format!("damper's internal element, k0/(c0 + c1) = {rate:.4e} 1/s"),
            rate,
        });
    }
    modes
}

/// The RMS suspension velocity (m/s) of the linear car with damping `c` at `speed` over `psd`:
/// ∫ ω² |X(ω)|² S(Ω) dΩ over the harmonics' band, ω = 2π v Ω, by the midpoint rule on
/// log-spaced panels.
fn rms_suspension_velocity(
    car: &QuarterCar,
    design: &Design,
    c: f64,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speed: f64,
) -> f64 {
    let response = LinearResponse::new(
        car,
        &Design {
            damping: c,
            ..*design
        },
    );
    let (lo, hi) = (harmonics.d_omega, harmonics.max_omega());
    let ratio = (hi / lo).powf(1.0 / RATE_PANELS as f64);
    let variance: f64 = (0..RATE_PANELS)
        .map(|p| {
            let a = lo * ratio.powi(p as i32);
            let mid = a * ratio.sqrt();
            let omega = 2.0 * PI * speed * mid;
            omega * omega * response.gains(omega).travel * psd.at(mid) * a * (ratio - 1.0)
        })
        .sum();
    variance.sqrt()
}

/// The stiff mode of the Bouc-Wen w under classic RK4: rate 2 sqrt(A (β + γ)) |u| at the peak
/// slip rate u, estimated as [`SLIP_PEAK_OVER_RMS`] × the RMS suspension velocity of the
/// linear car with the damper's viscous part at zero field (the weakest damping, the fastest
/// slip).
pub fn slip_mode(
    car: &QuarterCar,
    damper: &BoucWen,
    design: &Design,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speed: f64,
) -> Mode {
    let c = viscous(Model::Mr, damper, design, 0.0);
    let slip = SLIP_PEAK_OVER_RMS * rms_suspension_velocity(car, design, c, psd, harmonics, speed);
    let gain = 2.0 * (damper.a * (damper.beta + damper.gamma)).sqrt();
    Mode {
        name: format!(
            "Bouc-Wen w mode, {gain:.0}/m × a peak slip rate of about {slip:.3} m/s on this road"
        ),
        rate: gain * slip,
    }
}

/// The fastest of `modes`; a rate that is NaN (an overflow, inf/inf) counts as infinite.
pub fn fastest(modes: Vec<Mode>) -> Mode {
    let rate = |m: &Mode| {
        if m.rate.is_nan() {
            f64::INFINITY
        } else {
            m.rate
        }
    };
    modes
        .into_iter()
        .reduce(|a, b| if rate(&b) > rate(&a) { b } else { a })
        .expect("at least one mode")
}

/// Refuses a step `dt` (s) at or past RK4's limit on `mode`; `what` names the design and speed.
pub fn check_step(dt: f64, mode: &Mode, what: &str) -> Result<()> {
    let limit = mode.step_limit();
    if dt < limit {
        return Ok(());
    }
    let fix = match limit > 0.0 {
        true => format!("use --dt {:.2e} s or less", 0.9 * limit),
        false => "its rate overflows: give finite, physical parameters".to_string(),
    };
    Err(Error::invalid(
        "dt",
        format!("{dt:e} s"),
        &format!(
            "past the stability limit of {limit:.3e} s (|λ| dt <= {RK4_LIMIT}) of {what}: the fastest mode is the {}; {fix}, or change the design",
            mode.name
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::RoadClass;

    /// RK4's default step (2.5e-5 s) passes on class C at 40 m/s, where 4.9e-5 s was measured
    /// to fail (J1 by 3e-5, w 5 % past its bound).
    #[test]
    fn the_default_car_allows_the_default_steps() {
        let car = QuarterCar::default();
        let damper = BoucWen::default();
        let design = Design::default();
        let m = fastest(mechanical_modes(&car, Model::Mr, &damper, &design));
        assert!(m.step_limit() > 0.01, "{m:?}");
        let psd = RoadPsd::new(super::super::road::PsdConvention::Paper, RoadClass::C);
        let w = slip_mode(&car, &damper, &design, &psd, &Harmonics::default(), 40.0);
        let limit = w.step_limit();
        assert!((2.5e-5..4.9e-5).contains(&limit), "{w:?}: {limit:e}");
    }

    #[test]
    fn an_overflowing_rate_has_no_step() {
        let car = QuarterCar {
            sprung_mass: 1e-308,
            ..QuarterCar::default()
        };
        let m = fastest(mechanical_modes(
            &car,
            Model::Linear,
            &BoucWen::default(),
            &Design::default(),
        ));
        assert_eq!(m.step_limit(), 0.0, "{m:?}");
        assert!(check_step(1e-3, &m, "k_s 16000 N/m").is_err());
    }
}
