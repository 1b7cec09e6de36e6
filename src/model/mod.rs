//! The physics of MODEL.md: the quarter car, the half car, the MR damper, the road and the
//! objective.

pub mod constraints;
pub mod damper;
pub mod frequency;
pub mod half_car;
pub mod iso2631;
pub mod objective;
pub mod road;
pub mod semiactive;
pub mod space;
pub mod spencer;
pub mod stability;
pub mod vehicle;

pub use damper::BoucWen;
pub use half_car::{HalfCar, HalfCarDesign, HalfCarMetrics};
pub use objective::{Metrics, Objective, Weights};
pub use road::{RoadClass, RoadProfile, RoadPsd, RoadSet};
pub use spencer::{ControlLaw, Spencer};
pub use vehicle::{Design, Model, Parameter, QuarterCar, Vehicle, VehicleKind};

/// Standard gravity, m/s^2 (for the static wheel load).
pub const GRAVITY: f64 = 9.806_65;

/// Fastest vehicle speed, m/s: three times the speed of sound, beyond any road vehicle; faster,
/// the road's harmonics pass the step's Nyquist rate and its phases lose their digits.
pub const MAX_SPEED: f64 = 1000.0;

/// Refuses a speed (m/s) above [`MAX_SPEED`]; the message names it.
pub fn check_speed_at_most(v: f64) -> Result<(), String> {
    match v <= MAX_SPEED {
        true => Ok(()),
        false => Err(format!(
            "{v:e} m/s is faster than any road vehicle: at most {MAX_SPEED} m/s"
        )),
    }
}
