//! The physics of MODEL.md: the quarter car, the MR damper, the road and the objective.

pub mod constraints;
pub mod damper;
pub mod frequency;
pub mod iso2631;
pub mod objective;
pub mod road;
pub mod semiactive;
pub mod space;
pub mod spencer;
pub mod vehicle;

pub use damper::BoucWen;
pub use objective::{Metrics, Objective, Weights};
pub use road::{RoadClass, RoadProfile, RoadPsd, RoadSet};
pub use spencer::{ControlLaw, Spencer};
pub use vehicle::{Design, Model, Parameter, QuarterCar};

/// Standard gravity, m/s^2 (for the static wheel load).
pub const GRAVITY: f64 = 9.806_65;
