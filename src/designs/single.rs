//! One design evaluated at every speed: in the time domain on the batch evaluators, or, for the
//! linear model, in the frequency domain.

use crate::batch::{Item, Prepared};
use crate::error::Result;
use crate::eval::Evaluator;
use crate::model::frequency::{frequency_domain_summary, FreqSum};
use crate::model::objective::Summary;
use crate::model::road::Harmonics;
use crate::model::{Design, QuarterCar, RoadPsd, Weights};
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
