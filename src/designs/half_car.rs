//! A design table of the half car (`eval --vehicle half-car --designs`): columns `kf`, `kr` and
//! optionally each axle's other genes (`cf`, `cr` on the linear model, `damper_scale_front`,
//! `damper_scale_rear` on the MR model, a law's `<gene>_front`, `<gene>_rear`), evaluated part by
//! part in the frequency domain (the linear model) or as batches on the time-domain evaluators
//! ([`super::DesignEvaluator`]), and written as they come, as the quarter car's table is. The
//! Python package's half car is the same designs ([`from_columns`]) and the same evaluation.

use super::{checked_spectrum, column_error, frequency_parts, read_table, HalfCarEvaluation};
use crate::config::Config;
use crate::error::{Error, Result};
use crate::model::frequency::FreqSum;
use crate::model::half_car::frequency::{frequency_domain_summary, AxleSummary, HalfCarSummary};
use crate::model::half_car::{HalfCar, HalfCarMetrics, AXLE_NAMES, FRONT, REAR};
use crate::model::{Design, HalfCarDesign, Metrics, Model, Parameter, Weights};
use serde::{Deserialize, Serialize};

/// One row of a half car's design table: each axle's stiffness, N/m, and optionally its other
/// genes (SI units); a missing one is the car's damping (`--c`) or [`Design::default`]'s.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignRow {
    kf: f64,
    kr: f64,
    cf: Option<f64>,
    cr: Option<f64>,
    damper_scale_front: Option<f64>,
    damper_scale_rear: Option<f64>,
    voltage_front: Option<f64>,
    voltage_rear: Option<f64>,
    control_gain_front: Option<f64>,
    control_gain_rear: Option<f64>,
    blend_front: Option<f64>,
    blend_rear: Option<f64>,
}

impl DesignRow {
    /// Each axle's genes given, front then rear, its stiffness first.
    fn genes(&self) -> [Vec<(Parameter, f64)>; 2] {
        let axle = |ks, c, scale, voltage, gain, blend| {
            [
                (Parameter::Stiffness, Some(ks)),
                (Parameter::Damping, c),
                (Parameter::DamperScale, scale),
                (Parameter::Voltage, voltage),
                (Parameter::ControlGain, gain),
                (Parameter::Blend, blend),
            ]
            .into_iter()
            .filter_map(|(p, v)| v.map(|v| (p, v)))
            .collect()
        };
        [
            axle(
                self.kf,
                self.cf,
                self.damper_scale_front,
                self.voltage_front,
                self.control_gain_front,
                self.blend_front,
            ),
            axle(
                self.kr,
                self.cr,
                self.damper_scale_rear,
                self.voltage_rear,
                self.control_gain_rear,
                self.blend_rear,
            ),
        ]
    }
}

/// The column (and Python keyword) of gene `p` at `axle`: `kf`, `kr`, `cf`, `cr`, else
/// `<gene>_front`, `<gene>_rear` (`damper_scale_rear`).
pub fn column(p: Parameter, axle: usize) -> String {
    match p {
        Parameter::Stiffness => ["kf", "kr"][axle].into(),
        Parameter::Damping => ["cf", "cr"][axle].into(),
        _ => format!("{}_{}", p.name(), AXLE_NAMES[axle]),
    }
}

/// A design error of one axle, whose name is the gene's (`ks`, `c`, ...), renamed to its column.
fn renamed(e: Error, axle: usize) -> Error {
    e.renamed(|name| {
        let gene = Parameter::ALL.into_iter().find(|p| p.name() == name);
        gene.map_or(name.to_string(), |p| column(p, axle))
    })
}

/// The columns a half car's table must have, with what they are.
const REQUIRED: [(&str, &str); 2] = [
    ("kf", "the front stiffness, N/m"),
    ("kr", "the rear stiffness, N/m"),
];

/// Refuses a table whose header lacks `kf` or `kr`, naming the column (before any row is read,
/// so that a table of a thousand rows says so once).
fn check_header(text: &str, source: &std::path::Path) -> Result<()> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let Ok(header) = reader.headers() else {
        return Ok(()); // read_table names a header it cannot read
    };
    for (name, what) in REQUIRED {
        if !header.iter().any(|h| h == name) {
            let header: Vec<&str> = header.iter().collect();
            return Err(Error::Parse {
                path: source.to_path_buf(),
                line: 1,
                message: format!(
                    "no column {name} ({what}): a half car's table has columns kf, kr and optionally each axle's other genes (cf, cr, damper_scale_front, ...); the header is {}",
                    crate::error::echo(&header.join(","))
                ),
            });
        }
    }
    Ok(())
}

/// Reads a half car's design table of `model` under `cfg` from `text`, named `source` in errors,
/// which name the line and the column: `designs.csv:3: column kr: invalid kr = -5: ...`. A gene
/// the model or its law would not run as given is refused, as in the quarter car's table.
pub fn read_designs(
    text: &str,
    source: &std::path::Path,
    cfg: &Config,
    model: Model,
) -> Result<Vec<HalfCarDesign>> {
    check_header(text, source)?;
    read_table(text, source, |row: DesignRow| {
        let genes = row.genes();
        for (axle, genes) in genes.iter().enumerate() {
            for &(p, v) in genes {
                if let Some(why) = cfg.unrun(model, p, v)? {
                    let name = column(p, axle);
                    return Ok(Err(format!("column {name}: {name} = {v}: {why}")));
                }
            }
        }
        let axles = genes.map(|genes| axle_design(cfg, &genes));
        for (axle, design) in axles.iter().enumerate() {
            if let Err(e) = design.validate() {
                return Ok(Err(column_error(renamed(e, axle))));
            }
        }
        Ok(Ok(HalfCarDesign { axles }))
    })
}

/// An axle's design of `genes` (its stiffness among them) over the car's damping and the
/// default genes.
fn axle_design(cfg: &Config, genes: &[(Parameter, f64)]) -> Design {
    let base = cfg.vehicle.design(Design::default().ks);
    (genes.iter()).fold(base, |d, &(p, v)| d.with(p, v))
}

/// The designs of gene columns of one length each (the Python package's arrays): `kf`, `kr` and
/// `genes`, each (gene, axle, values); a gene `model` or the law would not run as given is
/// refused as the table's column is, and a bad value is named by its index: `invalid kr[3] = -5`.
pub fn from_columns(
    cfg: &Config,
    model: Model,
    kf: &[f64],
    kr: &[f64],
    genes: &[(Parameter, usize, &[f64])],
) -> Result<Vec<HalfCarDesign>> {
    let all = [
        (Parameter::Stiffness, FRONT, kf),
        (Parameter::Stiffness, REAR, kr),
    ];
    let all: Vec<(Parameter, usize, &[f64])> =
        all.into_iter().chain(genes.iter().copied()).collect();
    for &(p, axle, values) in &all {
        if values.len() != kf.len() {
            return Err(Error::invalid(
                &column(p, axle),
                format!("{} values", values.len()),
                &format!("needs one value per design ({} in kf)", kf.len()),
            ));
        }
        for (i, &v) in values.iter().enumerate() {
            if let Some(why) = cfg.unrun(model, p, v)? {
                return Err(Error::invalid(
                    &format!("{}[{i}]", column(p, axle)),
                    v,
                    &why,
                ));
            }
        }
    }
    let designs: Vec<HalfCarDesign> = (0..kf.len())
        .map(|i| HalfCarDesign {
            axles: std::array::from_fn(|axle| {
                let given: Vec<(Parameter, f64)> = (all.iter())
                    .filter(|g| g.1 == axle)
                    .map(|&(p, _, values)| (p, values[i]))
                    .collect();
                axle_design(cfg, &given)
            }),
        })
        .collect();
    validate(&designs)?;
    Ok(designs)
}

/// Checks every design; a bad one is named by its column and index: `invalid kr[3] = -5: ...`.
pub fn validate(designs: &[HalfCarDesign]) -> Result<()> {
    if designs.is_empty() {
        return Err(Error::invalid("designs", 0, "need at least one design"));
    }
    for (i, d) in designs.iter().enumerate() {
        for (axle, design) in d.axles.iter().enumerate() {
            design
                .validate()
                .map_err(|e| renamed(e, axle).renamed(|name| format!("{name}[{i}]")))?;
        }
    }
    Ok(())
}

/// A half car's design as an error names it: both axles' stiffness and the genes `model` reads
/// besides.
pub fn describe(model: Model, d: &HalfCarDesign) -> String {
    let [f, r] = d.axles;
    let genes = match model {
        Model::Linear => format!("c_f = {:e}, c_r = {:e} N s/m", f.damping, r.damping),
        Model::Mr => format!(
            "damper scale {:e} front, {:e} rear",
            f.damper_scale, r.damper_scale
        ),
    };
    format!(
        "the half car's design k_f = {:e}, k_r = {:e} N/m, {genes}",
        f.ks, r.ks
    )
}

/// What a row of a half car's table gives of a (design, speed) or of one road: the car's J, J1,
/// J2, a_w at the seat, heave and pitch, and each axle's terms (front then rear).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Values {
    /// w1 J1 + w2 J2, N.
    pub j: f64,
    /// N: of the raw or the Wk-weighted corner forces, as the weights' comfort measure says.
    pub j1: f64,
    pub j2: f64,
    /// a_w at the seat, m/s².
    pub a_w: f64,
    /// RMS heave acceleration of G, m/s².
    pub heave_rms: f64,
    /// RMS pitch acceleration, rad/s².
    pub pitch_rms: f64,
    /// Each axle's m_i RMS(z̈_bi), tyre load, travel (RMS, peak) and lift-off.
    pub axles: [AxleSummary; 2],
    /// Failed roads (of one road: 0 or 1).
    pub failed: usize,
}

impl Values {
    /// The means over the roads (or the frequency domain's values).
    pub fn of_summary(s: &HalfCarSummary) -> Self {
        Values {
            j: s.summary.j,
            j1: s.summary.j1,
            j2: s.summary.j2,
            a_w: s.summary.a_w,
            heave_rms: s.heave_rms,
            pitch_rms: s.pitch_rms,
            axles: s.axles,
            failed: s.summary.failed,
        }
    }

    /// One road's, J and J1 under `weights` (the terms [`HalfCarSummary::of`] averages).
    pub fn of_road(m: &HalfCarMetrics, weights: &Weights) -> Self {
        let axle = |a: &Metrics| AxleSummary {
            body_force_rms: a.j1,
            tyre_load_rms: a.j2,
            travel_rms: a.travel_rms,
            travel_peak: a.travel_peak,
            lift_off_fraction: a.lift_off_fraction,
        };
        Values {
            j: weights.of(&m.car),
            j1: weights.j1(&m.car),
            j2: m.car.j2,
            a_w: m.car.a_w,
            heave_rms: m.heave_rms,
            pitch_rms: m.pitch_rms,
            axles: m.axles.each_ref().map(axle),
            failed: m.car.failed as usize,
        }
    }
}

impl HalfCarEvaluation {
    /// [`Values`] per (design, speed), design-major.
    pub fn summary_values(&self) -> Vec<Values> {
        self.summaries.iter().map(Values::of_summary).collect()
    }

    /// [`Values`] per (design, speed, road), design-major; empty in the frequency domain.
    pub fn road_values(&self) -> Vec<Values> {
        let w = &self.weights;
        self.per_road
            .iter()
            .map(|m| Values::of_road(m, w))
            .collect()
    }

    /// The rows of the designs evaluated here (of the table `designs`, on `car`), with the genes
    /// `genes` at each axle (those the model and its law read, [`Config::genes_read`]): per
    /// (design, speed) the mean, followed with `per_road` by one row per road.
    pub fn rows(
        &self,
        car: &HalfCar,
        designs: &[HalfCarDesign],
        genes: &[Parameter],
        per_road: bool,
    ) -> Vec<Row> {
        let speeds = self.speeds.len();
        let mut rows =
            Vec::with_capacity(self.summaries.len() * (1 + per_road as usize * self.roads));
        for (k, s) in self.summaries.iter().enumerate() {
            let i = self.first + k / speeds;
            let (d, speed) = (&designs[i], self.speeds[k % speeds]);
            let ride = car.ride_frequencies(d);
            let row = |road, values: &Values, j_stderr| {
                Row::new(i, d, genes, ride, speed, road, values, j_stderr)
            };
            rows.push(row(None, &Values::of_summary(s), Some(s.summary.j_stderr)));
            if per_road {
                let roads = &self.per_road[k * self.roads..(k + 1) * self.roads];
                for (r, m) in roads.iter().enumerate() {
                    rows.push(row(Some(r), &Values::of_road(m, &self.weights), None));
                }
            }
        }
        rows
    }
}

/// One row of a half car's design-table results: a (design, speed), or with `road` one road of
/// it. SI units, named in the columns; per-axle values front then rear. The genes are those the
/// model and its law read, as in the quarter car's table.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Row {
    /// Index of the design (0-based, in input order).
    pub design: usize,
    pub speed_m_s: f64,
    #[serde(rename = "kf_N_m")]
    pub kf_n_m: f64,
    #[serde(rename = "kr_N_m")]
    pub kr_n_m: f64,
    /// Linear damping (the linear model).
    #[serde(rename = "cf_N_s_m", skip_serializing_if = "Option::is_none")]
    pub cf_n_s_m: Option<f64>,
    #[serde(rename = "cr_N_s_m", skip_serializing_if = "Option::is_none")]
    pub cr_n_s_m: Option<f64>,
    /// Factor on the MR damper's α, c0 and c1 (the MR model).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damper_scale_front: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damper_scale_rear: Option<f64>,
    /// The passive law's voltage.
    #[serde(rename = "voltage_front_V", skip_serializing_if = "Option::is_none")]
    pub voltage_front_v: Option<f64>,
    #[serde(rename = "voltage_rear_V", skip_serializing_if = "Option::is_none")]
    pub voltage_rear_v: Option<f64>,
    /// The continuous laws' gain.
    #[serde(
        rename = "control_gain_front_V_s_m",
        skip_serializing_if = "Option::is_none"
    )]
    pub control_gain_front_v_s_m: Option<f64>,
    #[serde(
        rename = "control_gain_rear_V_s_m",
        skip_serializing_if = "Option::is_none"
    )]
    pub control_gain_rear_v_s_m: Option<f64>,
    /// The hybrid law's blend.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blend_front: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blend_rear: Option<f64>,
    /// The road (0-based); empty for the mean over the roads (and in the frequency domain).
    pub road: Option<usize>,
    #[serde(rename = "J_N")]
    pub j_n: f64,
    #[serde(rename = "J1_N")]
    pub j1_n: f64,
    #[serde(rename = "J2_N")]
    pub j2_n: f64,
    /// Standard error of J over the roads (means only; 0 in the frequency domain).
    #[serde(rename = "J_stderr_N")]
    pub j_stderr_n: Option<f64>,
    /// a_w at the seat.
    pub a_w_m_s2: f64,
    pub heave_rms_m_s2: f64,
    pub pitch_rms_rad_s2: f64,
    /// m_i RMS(z̈_bi): the axle's J1 term.
    #[serde(rename = "body_force_rms_front_N")]
    pub body_force_rms_front_n: f64,
    #[serde(rename = "body_force_rms_rear_N")]
    pub body_force_rms_rear_n: f64,
    /// RMS tyre dynamic load: the axle's J2 term.
    #[serde(rename = "tyre_load_rms_front_N")]
    pub tyre_load_rms_front_n: f64,
    #[serde(rename = "tyre_load_rms_rear_N")]
    pub tyre_load_rms_rear_n: f64,
    pub travel_rms_front_m: f64,
    pub travel_rms_rear_m: f64,
    /// Peak |travel| (the largest over the roads for a mean; 3 σ in the frequency domain).
    pub travel_peak_front_m: f64,
    pub travel_peak_rear_m: f64,
    pub lift_off_fraction_front: f64,
    pub lift_off_fraction_rear: f64,
    pub ride_frequency_front_hz: f64,
    pub ride_frequency_rear_hz: f64,
    /// Failed trajectories (0 or 1 for one road).
    pub failed: usize,
}

impl Row {
    #[allow(clippy::too_many_arguments)]
    fn new(
        design: usize,
        d: &HalfCarDesign,
        genes: &[Parameter],
        ride: [f64; 2],
        speed: f64,
        road: Option<usize>,
        v: &Values,
        j_stderr: Option<f64>,
    ) -> Self {
        let gene = |p: Parameter, axle: usize| genes.contains(&p).then(|| d.axles[axle].get(p));
        let [f, r] = &v.axles;
        Row {
            design,
            speed_m_s: speed,
            kf_n_m: d.axles[FRONT].ks,
            kr_n_m: d.axles[REAR].ks,
            cf_n_s_m: gene(Parameter::Damping, FRONT),
            cr_n_s_m: gene(Parameter::Damping, REAR),
            damper_scale_front: gene(Parameter::DamperScale, FRONT),
            damper_scale_rear: gene(Parameter::DamperScale, REAR),
            voltage_front_v: gene(Parameter::Voltage, FRONT),
            voltage_rear_v: gene(Parameter::Voltage, REAR),
            control_gain_front_v_s_m: gene(Parameter::ControlGain, FRONT),
            control_gain_rear_v_s_m: gene(Parameter::ControlGain, REAR),
            blend_front: gene(Parameter::Blend, FRONT),
            blend_rear: gene(Parameter::Blend, REAR),
            road,
            j_n: v.j,
            j1_n: v.j1,
            j2_n: v.j2,
            j_stderr_n: j_stderr,
            a_w_m_s2: v.a_w,
            heave_rms_m_s2: v.heave_rms,
            pitch_rms_rad_s2: v.pitch_rms,
            body_force_rms_front_n: f.body_force_rms,
            body_force_rms_rear_n: r.body_force_rms,
            tyre_load_rms_front_n: f.tyre_load_rms,
            tyre_load_rms_rear_n: r.tyre_load_rms,
            travel_rms_front_m: f.travel_rms,
            travel_rms_rear_m: r.travel_rms,
            travel_peak_front_m: f.travel_peak,
            travel_peak_rear_m: r.travel_peak,
            lift_off_fraction_front: f.lift_off_fraction,
            lift_off_fraction_rear: r.lift_off_fraction,
            ride_frequency_front_hz: ride[FRONT],
            ride_frequency_rear_hz: ride[REAR],
            failed: v.failed,
        }
    }
}

/// The linear half car's `designs` at `cfg`'s speeds from the road PSD (no roads, no backend).
pub fn frequency_domain(
    cfg: &Config,
    designs: &[HalfCarDesign],
    form: FreqSum,
) -> Result<HalfCarEvaluation> {
    super::joined(designs.len(), |each| {
        frequency_domain_parts(cfg, designs, form, each)
    })
}

/// [`frequency_domain`] in parts of about [`super::FREQ_CHUNK_ITEMS`] (design, speed) pairs,
/// each told to `each` in order once computed.
pub fn frequency_domain_parts(
    cfg: &Config,
    designs: &[HalfCarDesign],
    form: FreqSum,
    each: &mut dyn FnMut(HalfCarEvaluation) -> Result<()>,
) -> Result<()> {
    cfg.validate()?;
    validate(designs)?;
    let psd = checked_spectrum(cfg)?;
    let (car, speeds) = (&cfg.half_car, &cfg.speeds.values);
    let h = &cfg.road.harmonics;
    let summary = |d: &HalfCarDesign, v: f64| {
        frequency_domain_summary(car, d, &psd, h, v, form, &cfg.weights)
    };
    frequency_parts(designs, speeds, summary, |first, summaries| {
        each(HalfCarEvaluation {
            first,
            speeds: speeds.clone(),
            roads: 0,
            weights: cfg.weights,
            summaries,
            per_road: Vec::new(),
        })
    })
}
