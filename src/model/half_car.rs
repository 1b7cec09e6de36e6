//! The half car (MODEL.md §9): one side of the car in its pitch plane, a rigid body over a front
//! and a rear axle. The axles are an array, each at its longitudinal position, so that a full car
//! (four corners, roll) adds corners and a body coordinate rather than a second set of fields.

pub mod frequency;

use super::objective::{Summary, Weights};
use super::{Design, Metrics, QuarterCar};
use crate::error::{positive, Error, Result};
use serde::{Deserialize, Serialize};

/// Index of the front axle in [`HalfCar::axles`], [`HalfCarDesign::axles`] and every per-axle
/// array.
pub const FRONT: usize = 0;
/// Index of the rear axle.
pub const REAR: usize = 1;
/// The axles' names, in the order of the per-axle arrays.
pub const AXLE_NAMES: [&str; 2] = ["front", "rear"];

/// Olley's flat ride: the rear ride frequency some 10–30 % above the front's (MODEL.md §9), as
/// f_r/f_f; a reference the outputs set the optimum beside, never a constraint.
pub const OLLEY_BAND: [f64; 2] = [1.1, 1.3];

/// Which axle a per-axle value belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Position {
    Front,
    Rear,
}

impl Position {
    /// Front then rear, the order of the per-axle arrays.
    pub const BOTH: [Position; 2] = [Position::Front, Position::Rear];

    /// Its index in the per-axle arrays ([`FRONT`], [`REAR`]).
    pub fn index(self) -> usize {
        match self {
            Position::Front => FRONT,
            Position::Rear => REAR,
        }
    }

    pub fn name(self) -> &'static str {
        AXLE_NAMES[self.index()]
    }
}

/// One axle's fixed parts; its suspension is a [`Design`]. SI units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axle {
    /// Longitudinal position from the body's centre of mass G, m, positive ahead: a at the front
    /// axle, −b at the rear.
    pub position: f64,
    /// Unsprung (wheel) mass m_ui, kg.
    pub unsprung_mass: f64,
    /// Tyre stiffness k_ti, N/m.
    pub tyre_stiffness: f64,
}

/// The fixed part of the half car. SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HalfCar {
    /// Body mass m_b (this side of the car), kg.
    pub body_mass: f64,
    /// Body pitch inertia I_p about G, kg m².
    pub pitch_inertia: f64,
    /// The front and the rear axle (indices [`FRONT`], [`REAR`]).
    pub axles: [Axle; 2],
    /// Seat position d_s from G, m, positive ahead: where a_w is measured.
    pub seat_offset: f64,
}

impl Default for HalfCar {
    /// MODEL.md §9's car: 750 kg, 1 100 kg m², a = 1.2 m, b = 1.4 m, and at each axle 60 kg on
    /// a 200 000 N/m tyre; the seat above G.
    fn default() -> Self {
        let axle = |position| Axle {
            position,
            unsprung_mass: 60.0,
            tyre_stiffness: 200_000.0,
        };
        HalfCar {
            body_mass: 750.0,
            pitch_inertia: 1_100.0,
            axles: [axle(1.2), axle(-1.4)],
            seat_offset: 0.0,
        }
    }
}

impl HalfCar {
    pub fn validate(&self) -> Result<()> {
        positive("body_mass", self.body_mass, "kg")?;
        positive("pitch_inertia", self.pitch_inertia, "kg m^2")?;
        positive("a (from G forward to the front axle)", self.a(), "m")?;
        positive("b (from G back to the rear axle)", self.b(), "m")?;
        for (axle, name) in self.axles.iter().zip(AXLE_NAMES) {
            positive(&format!("{name} unsprung_mass"), axle.unsprung_mass, "kg")?;
            positive(
                &format!("{name} tyre_stiffness"),
                axle.tyre_stiffness,
                "N/m",
            )?;
        }
        if !self.seat_offset.is_finite() {
            return Err(Error::invalid(
                "seat_offset",
                self.seat_offset,
                "must be a finite distance from G, m (positive ahead)",
            ));
        }
        Ok(())
    }

    /// Distance a from G forward to the front axle, m.
    pub fn a(&self) -> f64 {
        self.axles[FRONT].position
    }

    /// Distance b from G back to the rear axle, m.
    pub fn b(&self) -> f64 {
        -self.axles[REAR].position
    }

    /// Wheelbase L = a + b, m.
    pub fn wheelbase(&self) -> f64 {
        self.a() + self.b()
    }

    /// Static corner masses m_f = m_b b/L and m_r = m_b a/L, kg: the body's weight each axle
    /// carries at rest (moments about G balance), the sprung mass of that corner's J1 term.
    pub fn corner_masses(&self) -> [f64; 2] {
        let l = self.wheelbase();
        [self.body_mass * self.b() / l, self.body_mass * self.a() / l]
    }

    /// Dynamic index DI = I_p/(m_b a b): at 1 a force at one axle does not move the body above
    /// the other, so the corners are two independent quarter cars.
    pub fn dynamic_index(&self) -> f64 {
        self.pitch_inertia / (self.body_mass * self.a() * self.b())
    }

    /// The quarter car of each corner: sprung mass m_f or m_r, the axle's wheel and tyre, and
    /// the damping of its design. At DI = 1 each corner of the half car is exactly this car.
    pub fn corners(&self, design: &HalfCarDesign) -> [QuarterCar; 2] {
        let masses = self.corner_masses();
        std::array::from_fn(|i| QuarterCar {
            sprung_mass: masses[i],
            unsprung_mass: self.axles[i].unsprung_mass,
            tyre_stiffness: self.axles[i].tyre_stiffness,
            damping: design.axles[i].damping,
        })
    }

    /// Ride frequency of each axle, Hz: f_i = (1/2π) sqrt(k_i k_ti / ((k_i + k_ti) m_i)), the
    /// corner's [`QuarterCar::ride_frequency`] (Olley's flat ride compares rear with front).
    pub fn ride_frequencies(&self, design: &HalfCarDesign) -> [f64; 2] {
        let corners = self.corners(design);
        std::array::from_fn(|i| corners[i].ride_frequency(design.axles[i].ks))
    }

    /// When each axle meets the road the front axle met at t = 0, at speed v (m/s), s: 0 at the
    /// front, L/v at the rear.
    pub fn road_delays(&self, speed: f64) -> [f64; 2] {
        self.axles.map(|axle| (self.a() - axle.position) / speed)
    }

    /// The body's mobility at the axles, c_ij = 1/m_b + x_i x_j / I_p, 1/kg: the acceleration
    /// of the body above axle i per unit upward force at axle j (heave plus pitch). DI = 1
    /// makes it diagonal, c_ii = 1/m_i: no force crosses from one corner to the other.
    pub fn mobility(&self) -> [[f64; 2]; 2] {
        let x = self.axles.map(|axle| axle.position);
        x.map(|xi| x.map(|xj| 1.0 / self.body_mass + xi * xj / self.pitch_inertia))
    }
}

/// What one trajectory of the half car measured over one road (the time domain's counterpart
/// of a [`frequency::HalfCarSummary`] term).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HalfCarMetrics {
    /// The car's terms (MODEL.md §9): J1, J1 under Wk and J2 as the RMS over both corners of
    /// their terms; a_w at the seat; the travel and lift-off of the axle with the larger; failed
    /// where either corner or the body failed.
    pub car: Metrics,
    /// RMS heave acceleration of G, m/s².
    pub heave_rms: f64,
    /// RMS pitch acceleration, rad/s².
    pub pitch_rms: f64,
    /// Each corner's terms as a quarter car's, front then rear: J1 of m_i z̈_bi, a_w of the
    /// body above the axle.
    pub axles: [Metrics; 2],
}

impl HalfCarMetrics {
    /// The car's metrics from its corners' and the body's RMS heave and pitch (m/s², rad/s²)
    /// and the seat's a_w (m/s²; NaN where the Wk cascade did not run).
    pub fn new(axles: [Metrics; 2], heave_rms: f64, pitch_rms: f64, seat_a_w: f64) -> Self {
        let corner_rms = |f: fn(&Metrics) -> f64| {
            (axles.iter().map(|m| f(m).powi(2)).sum::<f64>() / axles.len() as f64).sqrt()
        };
        let larger = |f: fn(&Metrics) -> f64| axles.iter().map(f).fold(0.0, f64::max);
        let failed = axles.iter().any(|m| m.failed) || !(heave_rms + pitch_rms).is_finite();
        HalfCarMetrics {
            car: Metrics {
                j1: corner_rms(|m| m.j1),
                j2: corner_rms(|m| m.j2),
                j1_wk: corner_rms(|m| m.j1_wk),
                a_w: seat_a_w,
                travel_rms: larger(|m| m.travel_rms),
                travel_peak: larger(|m| m.travel_peak),
                lift_off_fraction: larger(|m| m.lift_off_fraction),
                steps: axles[FRONT].steps,
                failed,
            },
            heave_rms,
            pitch_rms,
            axles,
        }
    }
}

impl frequency::HalfCarSummary {
    /// The means over the roads of one design's per-road metrics (time domain): the car's terms
    /// as [`Summary::of`] takes them, and each axle's and the body's over the roads that did not
    /// fail (a travel peak the largest of them).
    pub fn of(per_road: &[HalfCarMetrics], weights: &Weights) -> Self {
        let car: Vec<Metrics> = per_road.iter().map(|m| m.car).collect();
        let ok: Vec<&HalfCarMetrics> = per_road.iter().filter(|m| !m.car.failed).collect();
        let mean = |f: &dyn Fn(&HalfCarMetrics) -> f64| match ok.is_empty() {
            true => f64::NAN,
            false => crate::stats::mean(&ok.iter().map(|m| f(m)).collect::<Vec<_>>()),
        };
        let peak = |i: usize| {
            ok.iter()
                .map(|m| m.axles[i].travel_peak)
                .fold(0.0, f64::max)
        };
        frequency::HalfCarSummary {
            summary: Summary::of(&car, weights),
            heave_rms: mean(&|m| m.heave_rms),
            pitch_rms: mean(&|m| m.pitch_rms),
            axles: std::array::from_fn(|i| frequency::AxleSummary {
                body_force_rms: mean(&|m| m.axles[i].j1),
                tyre_load_rms: mean(&|m| m.axles[i].j2),
                travel_rms: mean(&|m| m.axles[i].travel_rms),
                travel_peak: peak(i),
                lift_off_fraction: mean(&|m| m.axles[i].lift_off_fraction),
            }),
        }
    }
}

/// A half car's suspension: one [`Design`] per axle, front then rear. The default is the classic
/// design (16 000 N/m, 1 425 N s/m) at both.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HalfCarDesign {
    pub axles: [Design; 2],
}

impl HalfCarDesign {
    /// Each axle's design, an error naming the axle.
    pub fn validate(&self) -> Result<()> {
        for (design, axle) in self.axles.iter().zip(AXLE_NAMES) {
            design
                .validate()
                .map_err(|e| e.renamed(|name| format!("{axle} {name}")))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_car_carries_its_body_on_both_axles() {
        let car = HalfCar::default();
        car.validate().unwrap();
        assert!((car.wheelbase() - 2.6).abs() < 1e-15);
        let [mf, mr] = car.corner_masses();
        assert!((mf + mr - car.body_mass).abs() < 1e-12);
        // Moments about G balance: m_f a = m_r b.
        assert!((mf * car.a() - mr * car.b()).abs() < 1e-12);
        assert!((car.dynamic_index() - 1_100.0 / (750.0 * 1.2 * 1.4)).abs() < 1e-15);
        let [front, rear] = car.road_delays(20.0);
        assert_eq!(front, 0.0);
        assert_eq!(rear, car.wheelbase() / 20.0);
    }

    #[test]
    fn ride_frequency_is_the_corner_on_spring_and_tyre_in_series() {
        let car = HalfCar::default();
        let design = HalfCarDesign::default();
        let f = car.ride_frequencies(&design);
        let series: f64 = 16_000.0 * 200_000.0 / 216_000.0;
        let mf = 750.0 * 1.4 / 2.6;
        let want = (series / mf).sqrt() / (2.0 * std::f64::consts::PI);
        assert!(
            (f[FRONT] / want - 1.0).abs() < 1e-15,
            "{} vs {want}",
            f[FRONT]
        );
        // The rear carries less body on the same springs: it rides higher.
        assert!(f[REAR] > f[FRONT]);
    }

    #[test]
    fn unit_dynamic_index_leaves_each_corner_its_own_mass() {
        let mut car = HalfCar::default();
        let coupled = car.mobility();
        assert!(coupled[FRONT][REAR] != 0.0 && coupled[FRONT][REAR] == coupled[REAR][FRONT]);
        car.pitch_inertia = car.body_mass * car.a() * car.b();
        let c = car.mobility();
        let [mf, mr] = car.corner_masses();
        assert!(c[FRONT][REAR].abs() < 1e-18, "{}", c[FRONT][REAR]);
        assert!((c[FRONT][FRONT] * mf - 1.0).abs() < 1e-15);
        assert!((c[REAR][REAR] * mr - 1.0).abs() < 1e-15);
    }

    #[test]
    fn an_axle_design_error_names_the_axle() {
        let mut design = HalfCarDesign::default();
        design.axles[REAR].ks = -1.0;
        let e = design.validate().unwrap_err().to_string();
        assert!(e.contains("rear ks"), "{e}");
    }
}
