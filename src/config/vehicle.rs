//! The vehicle's settings: the `[half_car]` table as an engineer writes it, and the refusal of a
//! value that the vehicle kind chosen (`vehicle_kind`, `--vehicle`) does not read.

use crate::error::{num, Error, Result};
use crate::model::half_car::{Axle, FRONT, REAR};
use crate::model::{HalfCar, QuarterCar, VehicleKind};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The half car as settings, each value optional (unset: the car's own): the table `[half_car]`
/// and the flags both read into it, then [`HalfCarSettings::apply`] it. The axles' positions are
/// the distances a (from G forward to the front axle) and b (from G back to the rear axle), both
/// positive as a drawing gives them, where [`HalfCar`] holds signed positions (x_f = a,
/// x_r = −b); each axle's wheel is a table of its own, `[half_car.front]` and `[half_car.rear]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HalfCarSettings {
    /// Body mass m_b, kg.
    pub body_mass: Option<f64>,
    /// Pitch inertia I_p about G, kg m².
    pub pitch_inertia: Option<f64>,
    /// From G forward to the front axle, m.
    pub a: Option<f64>,
    /// From G back to the rear axle, m.
    pub b: Option<f64>,
    /// Seat position from G, m, positive ahead.
    pub seat_offset: Option<f64>,
    pub front: AxleSettings,
    pub rear: AxleSettings,
}

/// One axle's wheel as settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AxleSettings {
    /// Unsprung (wheel) mass, kg.
    pub unsprung_mass: Option<f64>,
    /// Tyre stiffness, N/m.
    pub tyre_stiffness: Option<f64>,
}

impl AxleSettings {
    fn of(axle: &Axle) -> Self {
        AxleSettings {
            unsprung_mass: Some(axle.unsprung_mass),
            tyre_stiffness: Some(axle.tyre_stiffness),
        }
    }

    fn apply(&self, axle: &mut Axle) {
        axle.unsprung_mass = self.unsprung_mass.unwrap_or(axle.unsprung_mass);
        axle.tyre_stiffness = self.tyre_stiffness.unwrap_or(axle.tyre_stiffness);
    }
}

impl HalfCarSettings {
    /// Every value of `car`.
    pub fn of(car: &HalfCar) -> Self {
        HalfCarSettings {
            body_mass: Some(car.body_mass),
            pitch_inertia: Some(car.pitch_inertia),
            a: Some(car.a()),
            b: Some(car.b()),
            seat_offset: Some(car.seat_offset),
            front: AxleSettings::of(&car.axles[FRONT]),
            rear: AxleSettings::of(&car.axles[REAR]),
        }
    }

    /// Sets the values given over `car`.
    pub fn apply(&self, car: &mut HalfCar) {
        car.body_mass = self.body_mass.unwrap_or(car.body_mass);
        car.pitch_inertia = self.pitch_inertia.unwrap_or(car.pitch_inertia);
        car.axles[FRONT].position = self.a.unwrap_or(car.a());
        car.axles[REAR].position = -self.b.unwrap_or(car.b());
        car.seat_offset = self.seat_offset.unwrap_or(car.seat_offset);
        self.front.apply(&mut car.axles[FRONT]);
        self.rear.apply(&mut car.axles[REAR]);
    }

    /// Each value with the flag that gives it and where a file writes it.
    pub fn values(&self) -> [CarValue; 9] {
        let (f, r) = (&self.front, &self.rear);
        [
            ("body-mass", "[half_car] body_mass", self.body_mass),
            (
                "pitch-inertia",
                "[half_car] pitch_inertia",
                self.pitch_inertia,
            ),
            ("front-distance", "[half_car] a", self.a),
            ("rear-distance", "[half_car] b", self.b),
            ("seat-offset", "[half_car] seat_offset", self.seat_offset),
            (
                "front-unsprung-mass",
                "[half_car.front] unsprung_mass",
                f.unsprung_mass,
            ),
            (
                "rear-unsprung-mass",
                "[half_car.rear] unsprung_mass",
                r.unsprung_mass,
            ),
            (
                "front-tyre-stiffness",
                "[half_car.front] tyre_stiffness",
                f.tyre_stiffness,
            ),
            (
                "rear-tyre-stiffness",
                "[half_car.rear] tyre_stiffness",
                r.tyre_stiffness,
            ),
        ]
        .map(|(flag, key, value)| CarValue { flag, key, value })
    }
}

/// A value of one kind's car: the flag that gives it, where a config file writes it, and the
/// value (None: not given).
pub struct CarValue {
    pub flag: &'static str,
    pub key: &'static str,
    pub value: Option<f64>,
}

/// The quarter car's own values (its damping c is both kinds' default damping, so not here).
fn quarter_car_values(car: &QuarterCar) -> [CarValue; 3] {
    [
        ("sprung-mass", "[vehicle] sprung_mass", car.sprung_mass),
        (
            "unsprung-mass",
            "[vehicle] unsprung_mass",
            car.unsprung_mass,
        ),
        (
            "tyre-stiffness",
            "[vehicle] tyre_stiffness",
            car.tyre_stiffness,
        ),
    ]
    .map(|(flag, key, value)| CarValue {
        flag,
        key,
        value: Some(value),
    })
}

/// `[half_car]` in a config file: [`HalfCarSettings`] over the default car.
pub mod half_car_table {
    use super::*;

    pub fn serialize<S: Serializer>(car: &HalfCar, s: S) -> Result<S::Ok, S::Error> {
        HalfCarSettings::of(car).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<HalfCar, D::Error> {
        let mut car = HalfCar::default();
        HalfCarSettings::deserialize(d)?.apply(&mut car);
        Ok(car)
    }
}

/// The default half car as a config file chooses and writes it: `vehicle_kind = "half-car"` and
/// `[half_car]`, every value given (`suspgpu config --default` shows it, commented).
pub fn half_car_example() -> String {
    #[derive(Serialize)]
    struct Example {
        vehicle_kind: VehicleKind,
        #[serde(with = "half_car_table")]
        half_car: HalfCar,
    }
    let example = Example {
        vehicle_kind: VehicleKind::HalfCar,
        half_car: HalfCar::default(),
    };
    toml::to_string_pretty(&example).expect("the half car serialises")
}

/// Whether `value` is its type's default: a setting left at it is not written, so that a quarter
/// car's configuration (results.json, a checkpoint's digest) reads as it did before the half car.
pub fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

/// Refuses a value of the car of the kind that does not run (`kind` runs, with the quarter car
/// `quarter_car` and the half car `half_car` of the configuration): one whose flag `given` names,
/// or one a file set apart from its default. It would be recorded as if it had run.
pub fn refuse_other_kind(
    kind: VehicleKind,
    quarter_car: &QuarterCar,
    half_car: &HalfCar,
    given: &[&str],
) -> Result<()> {
    let (values, defaults, why) = match kind {
        VehicleKind::QuarterCar => (
            Vec::from(HalfCarSettings::of(half_car).values()),
            Vec::from(HalfCarSettings::of(&HalfCar::default()).values()),
            "is the half car's, and the vehicle is the quarter car: give --vehicle half-car (vehicle_kind = \"half-car\"), or drop it",
        ),
        VehicleKind::HalfCar => (
            Vec::from(quarter_car_values(quarter_car)),
            Vec::from(quarter_car_values(&QuarterCar::default())),
            "is the quarter car's, and the half car reads its body and wheels from [half_car] (--body-mass, --front-unsprung-mass, ...): drop it",
        ),
    };
    for (v, default) in values.iter().zip(&defaults) {
        let flagged = given.contains(&v.flag);
        // NaN differs from every default.
        if flagged || v.value != default.value {
            let name = if flagged { v.flag } else { v.key };
            return Err(Error::invalid(
                name,
                v.value.map(num).unwrap_or_default(),
                why,
            ));
        }
    }
    Ok(())
}
