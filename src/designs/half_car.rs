//! A design table of the half car (`eval --vehicle half-car --designs`): columns `kf`, `kr` and
//! optionally `cf`, `cr`, evaluated in the frequency domain (the linear model) part by part and
//! written as they come, as the quarter car's table is.

use super::{checked_spectrum, column_error, design, frequency_parts, read_table};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::model::frequency::FreqSum;
use crate::model::half_car::frequency::{frequency_domain_summary, HalfCarSummary};
use crate::model::half_car::{FRONT, REAR};
use crate::model::HalfCarDesign;
use serde::{Deserialize, Serialize};

/// One row of a half car's design table: each axle's stiffness, N/m, and optionally its linear
/// damping, N s/m (default the car's, `--c`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignRow {
    kf: f64,
    kr: f64,
    cf: Option<f64>,
    cr: Option<f64>,
}

/// The columns of each axle's stiffness and damping, front then rear.
const COLUMNS: [[&str; 2]; 2] = [["kf", "cf"], ["kr", "cr"]];

/// Reads a half car's design table under `cfg` from `text`, named `source` in errors, which name
/// the line and the column: `designs.csv:3: column kr: invalid kr = -5: ...`.
pub fn read_designs(
    text: &str,
    source: &std::path::Path,
    cfg: &Config,
) -> Result<Vec<HalfCarDesign>> {
    read_table(text, source, |row: DesignRow| {
        let axles =
            [(row.kf, row.cf), (row.kr, row.cr)].map(|(ks, c)| design(&cfg.vehicle, ks, c, None));
        for (design, columns) in axles.iter().zip(COLUMNS) {
            if let Err(e) = design.validate() {
                return Ok(Err(column_error(e.renamed(|name| column(name, columns)))));
            }
        }
        Ok(Ok(HalfCarDesign { axles }))
    })
}

/// An axle's design parameter `name` (`ks`, `c`) as its table's column.
fn column(name: &str, [stiffness, damping]: [&str; 2]) -> String {
    match name {
        "ks" => stiffness,
        "c" => damping,
        other => other,
    }
    .to_string()
}

/// One row of a half car's design-table results: a (design, speed). SI units, named in the
/// columns; per-axle values front then rear.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// Index of the design (0-based, in input order).
    pub design: usize,
    pub speed_m_s: f64,
    #[serde(rename = "kf_N_m")]
    pub kf_n_m: f64,
    #[serde(rename = "kr_N_m")]
    pub kr_n_m: f64,
    #[serde(rename = "cf_N_s_m")]
    pub cf_n_s_m: f64,
    #[serde(rename = "cr_N_s_m")]
    pub cr_n_s_m: f64,
    #[serde(rename = "J_N")]
    pub j_n: f64,
    #[serde(rename = "J1_N")]
    pub j1_n: f64,
    #[serde(rename = "J2_N")]
    pub j2_n: f64,
    /// a_w at the seat.
    pub a_w_m_s2: f64,
    pub heave_rms_m_s2: f64,
    pub pitch_rms_rad_s2: f64,
    pub travel_rms_front_m: f64,
    pub travel_rms_rear_m: f64,
    pub lift_off_fraction_front: f64,
    pub lift_off_fraction_rear: f64,
    pub ride_frequency_front_hz: f64,
    pub ride_frequency_rear_hz: f64,
}

impl Row {
    fn new(
        design: usize,
        d: &HalfCarDesign,
        ride: [f64; 2],
        speed: f64,
        s: &HalfCarSummary,
    ) -> Self {
        let [front, rear] = d.axles;
        let [f, r] = s.axles;
        Row {
            design,
            speed_m_s: speed,
            kf_n_m: front.ks,
            kr_n_m: rear.ks,
            cf_n_s_m: front.damping,
            cr_n_s_m: rear.damping,
            j_n: s.summary.j,
            j1_n: s.summary.j1,
            j2_n: s.summary.j2,
            a_w_m_s2: s.summary.a_w,
            heave_rms_m_s2: s.heave_rms,
            pitch_rms_rad_s2: s.pitch_rms,
            travel_rms_front_m: f.travel_rms,
            travel_rms_rear_m: r.travel_rms,
            lift_off_fraction_front: f.lift_off_fraction,
            lift_off_fraction_rear: r.lift_off_fraction,
            ride_frequency_front_hz: ride[FRONT],
            ride_frequency_rear_hz: ride[REAR],
        }
    }
}

/// `designs` at `cfg`'s speeds from the road PSD, in parts of about
/// [`super::FREQ_CHUNK_ITEMS`] (design, speed) pairs, each part's rows told to `each` in order
/// with the index after its last design (the designs done).
pub fn frequency_domain_parts(
    cfg: &Config,
    designs: &[HalfCarDesign],
    form: FreqSum,
    each: &mut dyn FnMut(Vec<Row>, usize) -> Result<()>,
) -> Result<()> {
    cfg.validate()?;
    if designs.is_empty() {
        return Err(Error::invalid("designs", 0, "need at least one design"));
    }
    designs.iter().try_for_each(HalfCarDesign::validate)?;
    let psd = checked_spectrum(cfg)?;
    let (car, speeds) = (&cfg.half_car, &cfg.speeds.values);
    let h = &cfg.road.harmonics;
    let summary = |d: &HalfCarDesign, v: f64| {
        frequency_domain_summary(car, d, &psd, h, v, form, &cfg.weights)
    };
    frequency_parts(designs, speeds, summary, |first, summaries| {
        let rows: Vec<Row> = (summaries.iter().enumerate())
            .map(|(k, s)| {
                let i = first + k / speeds.len();
                let d = &designs[i];
                Row::new(i, d, car.ride_frequencies(d), speeds[k % speeds.len()], s)
            })
            .collect();
        each(rows, first + summaries.len() / speeds.len())
    })
}
