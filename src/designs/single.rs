//! One design evaluated at every speed: in the time domain on the batch evaluators, or, for the
//! linear model, in the frequency domain.

use crate::batch::{Item, MetricSet, Prepared};
use crate::error::Result;
use crate::eval::Evaluator;
use crate::model::frequency::{frequency_domain_summary, FreqSum};
use crate::model::half_car::frequency::{self as half_car_frequency, AxleSummary, HalfCarSummary};
use crate::model::half_car::AXLE_NAMES;
use crate::model::objective::Summary;
use crate::model::road::Harmonics;
use crate::model::{Design, HalfCar, HalfCarDesign, QuarterCar, RoadPsd, Weights};
use serde::Serialize;

/// J1 and J2 of one road realisation.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct RealisationResult {
    #[serde(rename = "J1")]
    pub j1: f64,
    #[serde(rename = "J2")]
    pub j2: f64,
    pub failed: bool,
}

/// The result of one design at one speed.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct SpeedResult {
    /// Vehicle speed, m/s.
    pub speed: f64,
    /// Suspension stiffness, N/m.
    pub ks: f64,
    /// Linear damping, N s/m (linear model).
    pub c: f64,
    /// MR damper force scale (MR model).
    pub damper_scale: f64,
    #[serde(flatten)]
    pub summary: Summary,
    /// Step, s (time domain only).
    pub dt: Option<f64>,
    /// Steps per trajectory (time domain only).
    pub steps: Option<u64>,
    pub realisations: Vec<RealisationResult>,
}

impl SpeedResult {
    fn new(speed: f64, design: &Design, summary: Summary) -> Self {
        SpeedResult {
            speed,
            ks: design.ks,
            c: design.damping,
            damper_scale: design.damper_scale,
            summary,
            dt: None,
            steps: None,
            realisations: Vec::new(),
        }
    }
}

/// `design` at every speed of `prepared`, time domain.
pub fn time_domain(
    evaluator: &mut dyn Evaluator,
    prepared: &Prepared,
    design: &Design,
    weights: &Weights,
) -> Result<Vec<SpeedResult>> {
    let items: Vec<Item> = (0..prepared.grids.len())
        .map(|speed| Item {
            design: *design,
            speed,
        })
        .collect();
    let metrics = evaluator.evaluate(prepared, &items)?;
    let roads = prepared.realisations();
    Ok(items
        .iter()
        .zip(metrics.chunks(roads))
        .map(|(it, m)| {
            let grid = &prepared.grids[it.speed];
            let mut r = SpeedResult::new(
                prepared.scenario.speeds[it.speed],
                design,
                Summary::of(m, weights),
            );
            r.dt = Some(grid.dt);
            r.steps = Some(grid.total_steps());
            r.realisations = m
                .iter()
                .map(|m| RealisationResult {
                    j1: m.j1,
                    j2: m.j2,
                    failed: m.failed,
                })
                .collect();
            r
        })
        .collect())
}

/// `design` at every speed, frequency domain (linear model).
pub fn frequency_domain(
    car: &QuarterCar,
    design: &Design,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speeds: &[f64],
    form: FreqSum,
    weights: &Weights,
) -> Result<Vec<SpeedResult>> {
    speeds
        .iter()
        .map(|&v| {
            Ok(SpeedResult::new(
                v,
                design,
                frequency_domain_summary(car, design, psd, harmonics, v, form, weights)?,
            ))
        })
        .collect()
}

/// The result of one half-car design at one speed: the car's J, J1, J2 and a_w at the seat, its
/// heave and pitch, and each axle's share.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct HalfCarSpeedResult {
    /// Vehicle speed, m/s.
    pub speed: f64,
    /// Front and rear suspension stiffness, N/m.
    pub kf: f64,
    pub kr: f64,
    /// Front and rear linear damping, N s/m (linear model).
    pub cf: f64,
    pub cr: f64,
    /// Front and rear MR damper force scale (MR model).
    pub damper_scale_front: f64,
    pub damper_scale_rear: f64,
    /// J, J1, J2, a_w at the seat; travel and lift-off of the axle where each is larger.
    #[serde(flatten)]
    pub summary: Summary,
    /// RMS heave acceleration of G, m/s².
    pub heave_rms: f64,
    /// RMS pitch acceleration, rad/s².
    pub pitch_rms: f64,
    /// Front then rear.
    pub axles: [AxleResult; 2],
}

/// One axle's share of a half-car result.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct AxleResult {
    /// `front` or `rear`.
    pub axle: &'static str,
    #[serde(flatten)]
    pub summary: AxleSummary,
    /// Ride frequency of the corner, Hz (Olley's flat ride compares rear with front).
    pub ride_frequency_hz: f64,
}

impl HalfCarSpeedResult {
    fn new(speed: f64, car: &HalfCar, design: &HalfCarDesign, s: HalfCarSummary) -> Self {
        let ride = car.ride_frequencies(design);
        let [front, rear] = design.axles;
        HalfCarSpeedResult {
            speed,
            kf: front.ks,
            kr: rear.ks,
            cf: front.damping,
            cr: rear.damping,
            damper_scale_front: front.damper_scale,
            damper_scale_rear: rear.damper_scale,
            summary: s.summary,
            heave_rms: s.heave_rms,
            pitch_rms: s.pitch_rms,
            axles: std::array::from_fn(|i| AxleResult {
                axle: AXLE_NAMES[i],
                summary: s.axles[i],
                ride_frequency_hz: ride[i],
            }),
        }
    }
}

/// The half car's `design` at every speed of `prepared`, time domain: the means over its roads.
pub fn half_car_time_domain(
    evaluator: &mut dyn Evaluator,
    prepared: &Prepared,
    car: &HalfCar,
    design: &HalfCarDesign,
    weights: &Weights,
) -> Result<Vec<HalfCarSpeedResult>> {
    let items: Vec<Item<HalfCarDesign>> = (0..prepared.grids.len())
        .map(|speed| Item {
            design: *design,
            speed,
        })
        .collect();
    let metrics = evaluator.evaluate_half_car(prepared, &items, MetricSet::All)?;
    let roads = prepared.realisations();
    Ok(items
        .iter()
        .zip(metrics.chunks(roads))
        .map(|(it, m)| {
            let v = prepared.scenario.speeds[it.speed];
            HalfCarSpeedResult::new(v, car, design, HalfCarSummary::of(m, weights))
        })
        .collect())
}

/// The half car's `design` at every speed, frequency domain (linear model).
pub fn half_car_frequency_domain(
    car: &HalfCar,
    design: &HalfCarDesign,
    psd: &RoadPsd,
    harmonics: &Harmonics,
    speeds: &[f64],
    form: FreqSum,
    weights: &Weights,
) -> Result<Vec<HalfCarSpeedResult>> {
    speeds
        .iter()
        .map(|&v| {
            let s = half_car_frequency::frequency_domain_summary(
                car, design, psd, harmonics, v, form, weights,
            )?;
            Ok(HalfCarSpeedResult::new(v, car, design, s))
        })
        .collect()
}
