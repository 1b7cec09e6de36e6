//! The linear half car in the frequency domain (MODEL.md §9). The rear axle meets the front
//! axle's road L/v later, so each output's response to one road is
//! H(ω) = H_f(ω) + H_r(ω) e^{−iωL/v}, exact with the delay; its variance is
//! ∫ |H(2π v Ω)|² S(Ω) dΩ, by the quarter car's quadrature ([`road_variances`]).

use super::{Axle, HalfCar, HalfCarDesign};
use crate::error::Error;
use crate::model::constraints::GAUSSIAN_PEAK_SIGMAS;
use crate::model::frequency::{
    gaussian_exceedance, road_variances, FreqSum, Moments, QuadratureError,
};
use crate::model::iso2631;
pub use crate::model::objective::{AxleSummary, BodySummary};
use crate::model::objective::{Summary, Weights};
use crate::model::road::{Harmonics, RoadPsd};
use crate::model::Design;
use nalgebra::{Complex, Matrix2, Vector2};
use serde::{Deserialize, Serialize};

/// What one axle of the half car puts out. `T` is a complex response per metre of road, its
/// |·|² or a variance, so that the units below are per metre of road or squared.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxleOutputs<T> {
    /// Body acceleration above the axle z̈_bi = z̈ + x_i θ̈ (x_i = a, −b), m/s².
    pub body: T,
    /// The same after ISO 2631-1's Wk weighting, m/s².
    pub body_weighted: T,
    /// Tyre dynamic load k_ti (z_ui − z_ri), N.
    pub tyre: T,
    /// Suspension travel x_i = z_bi − z_ui, m.
    pub travel: T,
}

/// What the half car puts out, `T` as in [`AxleOutputs`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HalfCarOutputs<T> {
    /// Heave acceleration z̈ of the centre of mass G, m/s².
    pub heave: T,
    /// Pitch acceleration θ̈ (nose up), rad/s².
    pub pitch: T,
    /// Seat acceleration z̈ + d_s θ̈, m/s².
    pub seat: T,
    /// The same after Wk: its RMS is the seat's a_w, m/s².
    pub seat_weighted: T,
    /// Front and rear axle.
    pub axles: [AxleOutputs<T>; 2],
}

impl<T: Copy> AxleOutputs<T> {
    fn zip<U: Copy, V>(self, o: AxleOutputs<U>, f: &impl Fn(T, U) -> V) -> AxleOutputs<V> {
        AxleOutputs {
            body: f(self.body, o.body),
            body_weighted: f(self.body_weighted, o.body_weighted),
            tyre: f(self.tyre, o.tyre),
            travel: f(self.travel, o.travel),
        }
    }

    fn values(&self) -> [T; 4] {
        [self.body, self.body_weighted, self.tyre, self.travel]
    }
}

impl<T: Copy> HalfCarOutputs<T> {
    /// `f` of each output.
    pub fn map<U>(self, f: impl Fn(T) -> U) -> HalfCarOutputs<U> {
        self.zip(self, &|x, _| f(x))
    }

    fn zip<U: Copy, V>(self, o: HalfCarOutputs<U>, f: &impl Fn(T, U) -> V) -> HalfCarOutputs<V> {
        HalfCarOutputs {
            heave: f(self.heave, o.heave),
            pitch: f(self.pitch, o.pitch),
            seat: f(self.seat, o.seat),
            seat_weighted: f(self.seat_weighted, o.seat_weighted),
            axles: std::array::from_fn(|i| self.axles[i].zip(o.axles[i], f)),
        }
    }

    fn values(&self) -> impl Iterator<Item = T> + '_ {
        [self.heave, self.pitch, self.seat, self.seat_weighted]
            .into_iter()
            .chain(self.axles.iter().flat_map(AxleOutputs::values))
    }
}

impl Moments for HalfCarOutputs<f64> {
    fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        HalfCarOutputs::zip(self, other, &f)
    }

    fn all(&self, other: &Self, f: impl Fn(f64, f64) -> bool) -> bool {
        self.values().zip(other.values()).all(|(x, y)| f(x, y))
    }
}

/// Frequency responses of the linear half car to the road heights under its axles.
#[derive(Clone, Debug)]
pub struct HalfCarResponse {
    car: HalfCar,
    design: HalfCarDesign,
}

/// One corner at angular frequency ω: the suspension K = k + iωc and the wheel's dynamic
/// stiffness D = K + k_t − m_u ω².
struct Corner {
    position: f64,
    suspension: Complex<f64>,
    wheel: Complex<f64>,
    tyre_stiffness: f64,
    /// m_u ω², N/m.
    wheel_inertia: f64,
}

impl Corner {
    fn at(axle: &Axle, design: &Design, omega: f64) -> Corner {
        let suspension = Complex::new(design.ks, omega * design.damping);
        let wheel_inertia = axle.unsprung_mass * omega * omega;
        Corner {
            position: axle.position,
            suspension,
            wheel: suspension + axle.tyre_stiffness - wheel_inertia,
            tyre_stiffness: axle.tyre_stiffness,
            wheel_inertia,
        }
    }
}

impl HalfCarResponse {
    pub fn new(car: &HalfCar, design: &HalfCarDesign) -> Self {
        HalfCarResponse {
            car: car.clone(),
            design: *design,
        }
    }

    /// The outputs at ω (rad/s) for the road heights `road` under the axles (complex
    /// amplitudes, m). The unknowns are the travels X_i: with the body's motion
    /// z_bi = Σ_j c_ij K_j X_j / ω² ([`HalfCar::mobility`] c) put into each wheel's equation,
    /// (k_ti − m_ui ω²) z_bi − D_i X_i = k_ti z_ri. The forces K_i X_i then give the
    /// accelerations and the tyre loads without a difference of two heights: at low frequency,
    /// where the body follows the road, the travel is O(ω²) and keeps its digits, and at high
    /// frequency, where the body stands still, so does the body's acceleration. An exactly
    /// singular system (an undamped resonance) gives NaN.
    pub fn response(&self, omega: f64, road: [Complex<f64>; 2]) -> HalfCarOutputs<Complex<f64>> {
        let corners: [Corner; 2] =
            std::array::from_fn(|i| Corner::at(&self.car.axles[i], &self.design.axles[i], omega));
        let (omega2, mobility) = (omega * omega, self.car.mobility());
        let system = Matrix2::from_fn(|i, j| {
            let (ci, cj) = (&corners[i], &corners[j]);
            let body = cj.suspension * (mobility[i][j] / omega2);
            let own = if i == j { ci.wheel } else { Complex::default() };
            body * (ci.tyre_stiffness - ci.wheel_inertia) - own
        });
        let load = Vector2::from_fn(|i, _| road[i] * corners[i].tyre_stiffness);
        let travel = system
            .lu()
            .solve(&load)
            .unwrap_or_else(|| Vector2::repeat(Complex::new(f64::NAN, f64::NAN)));
        let force: [Complex<f64>; 2] = std::array::from_fn(|i| corners[i].suspension * travel[i]);
        // m_b z̈ = −Σ F_i, I_p θ̈ = −Σ x_i F_i.
        let heave = -(force[0] + force[1]) / self.car.body_mass;
        let pitch = -(force[0] * corners[0].position + force[1] * corners[1].position)
            / self.car.pitch_inertia;
        let seat = heave + pitch * self.car.seat_offset;
        let wk = iso2631::wk_response(omega / (2.0 * std::f64::consts::PI));
        HalfCarOutputs {
            heave,
            pitch,
            seat,
            seat_weighted: seat * wk,
            axles: std::array::from_fn(|i| {
                let body = heave + pitch * corners[i].position;
                let wheel = body / -omega2 - travel[i];
                AxleOutputs {
                    body,
                    body_weighted: body * wk,
                    // The wheel's equation: k_t (z_u − z_r) = K x + m_u ω² z_u.
                    tyre: force[i] + wheel * corners[i].wheel_inertia,
                    travel: travel[i],
                }
            }),
        }
    }

    /// |H(ω)|² of each output per metre of the front axle's road at speed v (m/s): the rear
    /// axle meets the same road L/v later, the factor e^{−iωL/v} on its input.
    pub fn gains(&self, omega: f64, speed: f64) -> HalfCarOutputs<f64> {
        let road = self
            .car
            .road_delays(speed)
            .map(|delay| Complex::from_polar(1.0, -omega * delay));
        self.response(omega, road).map(|h| h.norm_sqr())
    }
}

/// Variances of the outputs at speed v (m/s) over the road `psd`, as the quarter car's
/// [`crate::model::frequency::variances`]. The delay makes |H|² ripple in Ω with period 1/L
/// whatever the speed (the phase is 2πΩL); the band integral's panels (64 a decade) are at most
/// 0.1 cycles/m wide and refined until they converge, which resolves it (tests/suite/half_car.rs
/// measures the accuracy).
pub fn variances(
    response: &HalfCarResponse,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speed: f64,
    form: FreqSum,
) -> Result<HalfCarOutputs<f64>, QuadratureError> {
    road_variances(
        |omega| response.gains(omega, speed),
        psd,
        harmonics,
        speed,
        form,
    )
}

/// A half car's metrics at one speed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HalfCarSummary {
    /// J, J1, J2 and a_w (at the seat) of the car; travel and lift-off of the axle with the
    /// larger, so that a limit the quarter car's constraints hold it to holds at each axle.
    pub summary: Summary,
    /// RMS heave acceleration of G, m/s².
    pub heave_rms: f64,
    /// RMS pitch acceleration, rad/s².
    pub pitch_rms: f64,
    /// Front and rear axle.
    pub axles: [AxleSummary; 2],
}

impl From<HalfCarSummary> for Summary {
    /// The car's terms, with the body's and the axles' in [`Summary::body`].
    fn from(h: HalfCarSummary) -> Summary {
        Summary {
            body: Some(BodySummary {
                heave_rms: h.heave_rms,
                pitch_rms: h.pitch_rms,
                axles: h.axles,
            }),
            ..h.summary
        }
    }
}

/// The linear half car's metrics at speed v from the road PSD (MODEL.md §9). Each corner keeps
/// the quarter car's meaning: J1 = sqrt(½ Σ_i m_i² ⟨z̈_bi²⟩) (Wk-weighted z̈_bi under
/// [`crate::model::objective::Comfort::Wk`]), J2 = sqrt(½ Σ_i ⟨F_ti²⟩), m_i the static corner
/// masses; lift-off per axle is the Gaussian tail beyond that corner's static wheel load.
pub fn frequency_domain_summary(
    car: &HalfCar,
    design: &HalfCarDesign,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speed: f64,
    form: FreqSum,
    weights: &Weights,
) -> crate::error::Result<HalfCarSummary> {
    let v = variances(&HalfCarResponse::new(car, design), psd, harmonics, speed, form).map_err(
        |e| {
            let [f, r] = design.axles;
            Error::invalid(
                "half-car linear-model inputs",
                format!(
                    "v = {speed:?} m/s, ks = {:?}/{:?} N/m, c = {:?}/{:?} N s/m (front/rear), S(Ω0) = {:?} m³",
                    f.ks, r.ks, f.damping, r.damping, psd.s0
                ),
                &format!("{e}: the inputs are out of the range the frequency domain can evaluate"),
            )
        },
    )?;
    let corners = car.corners(design);
    let corner_mean = |term: &dyn Fn(usize) -> f64| {
        (0..corners.len()).map(term).sum::<f64>() / corners.len() as f64
    };
    let force = |i: usize, variance: f64| corners[i].sprung_mass.powi(2) * variance;
    let j1_raw = corner_mean(&|i| force(i, v.axles[i].body)).sqrt();
    let j1_wk = corner_mean(&|i| force(i, v.axles[i].body_weighted)).sqrt();
    let j1 = weights.comfort_measure.pick(j1_raw, j1_wk);
    let j2 = corner_mean(&|i| v.axles[i].tyre).sqrt();
    let axles: [AxleSummary; 2] = std::array::from_fn(|i| {
        let (tyre, travel) = (v.axles[i].tyre.sqrt(), v.axles[i].travel.sqrt());
        AxleSummary {
            body_force_rms: force(i, v.axles[i].body).sqrt(),
            tyre_load_rms: tyre,
            travel_rms: travel,
            travel_peak: GAUSSIAN_PEAK_SIGMAS * travel,
            lift_off_fraction: gaussian_exceedance(corners[i].static_wheel_load(), tyre),
        }
    });
    let larger = |f: fn(&AxleSummary) -> f64| axles.iter().map(f).fold(0.0, f64::max);
    Ok(HalfCarSummary {
        summary: Summary {
            j: weights.combine(j1, j2),
            j1,
            j2,
            a_w: v.seat_weighted.sqrt(),
            j_stderr: 0.0,
            travel_rms: larger(|a| a.travel_rms),
            travel_peak: larger(|a| a.travel_peak),
            lift_off_fraction: larger(|a| a.lift_off_fraction),
            failed: 0,
            body: None,
        },
        heave_rms: v.heave.sqrt(),
        pitch_rms: v.pitch.sqrt(),
        axles,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Far below the body's modes the car follows the road: for a unit front road alone the
    /// body sits on the line through the road heights (z = b/L, θ = 1/L), and the springs carry
    /// only the inertia of that motion: the front suspension force ω² (I_p + m_b b²)/L² (the
    /// body's moment balance about the rear axle), and the tyre that plus the wheel's m_u ω².
    /// At 1e-6 rad/s the travel is 1e-14 of the road: formed as a difference of heights near 1
    /// it would keep two digits.
    #[test]
    fn at_low_frequency_the_body_follows_the_road() {
        let car = HalfCar::default();
        let design = HalfCarDesign::default();
        let response = HalfCarResponse::new(&car, &design);
        let omega = 1e-6;
        let out = response.response(omega, [Complex::from(1.0), Complex::from(0.0)]);
        let w2 = omega * omega;
        let l = car.wheelbase();
        let near = |got: Complex<f64>, want: f64| (got / want - 1.0).norm() < 1e-6;
        assert!(near(out.heave / -w2, car.b() / l));
        assert!(near(out.pitch / -w2, 1.0 / l));
        let force = w2 * (car.pitch_inertia + car.body_mass * car.b().powi(2)) / (l * l);
        let front = out.axles[0];
        assert!(
            near(front.travel, force / design.axles[0].ks),
            "{}",
            front.travel
        );
        assert!(
            near(front.tyre, force + car.axles[0].unsprung_mass * w2),
            "{}",
            front.tyre
        );
    }

    /// Far above the wheel mode the body stands still and the wheel rides the road on its tyre
    /// alone: for a unit front road the travel tends to k_t/(m_u ω²) and the body's heave to
    /// −i c k_t/(m_u m_b ω), 6e-3 m/s² at 10⁶ rad/s while its displacement is 6e-15 m (formed as
    /// road plus body-above-road it would keep no digit).
    #[test]
    fn at_high_frequency_the_body_stands_still() {
        let car = HalfCar::default();
        let design = HalfCarDesign::default();
        let response = HalfCarResponse::new(&car, &design);
        let omega = 1e6;
        let out = response.response(omega, [Complex::from(1.0), Complex::from(0.0)]);
        let (mu, kt, c) = (60.0, 200_000.0, design.axles[0].damping);
        let heave = out.heave * (car.body_mass * mu * omega / (c * kt));
        assert!((heave - Complex::new(0.0, -1.0)).norm() < 1e-4, "{heave}");
        let travel = out.axles[0].travel * (mu * omega * omega / kt);
        assert!((travel - 1.0).norm() < 1e-4, "{travel}");
    }
}
