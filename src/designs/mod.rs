//! Batch evaluation of any set of designs, for any optimiser or design table: the scenario
//! (roads sampled per speed) is prepared once, or chunk by chunk when its road tables exceed
//! [`TABLE_MEMORY`], and the evaluator (GPU buffers, compiled pipelines) kept, so each call is
//! one batch of designs × speeds × roads, split into chunks of designs that bound the working
//! memory; the per-road results are refused up front beyond [`crate::batch::RESULT_MEMORY`]. `suspgpu eval --designs` and the Python package are thin
//! layers over [`DesignEvaluator`] and [`frequency_domain`]; [`single`] is one design at every
//! speed, for `eval`.

pub mod single;

use crate::batch::{check_results, Chunked, Item, TABLE_MEMORY};
use crate::config::{describe, Config};
use crate::error::{Error, Result};
use crate::eval::select::Backend;
use crate::eval::Evaluator;
use crate::model::frequency::{frequency_domain_summary, FreqSum};
use crate::model::objective::Summary;
use crate::model::{Design, Metrics, Model, Parameter, QuarterCar, Weights};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Most trajectories one evaluator call integrates: bounds the batch's working memory (GPU
/// buffers, CPU task lists, about 100 B a trajectory) whatever the number of designs, and is
/// large enough to keep every GPU lane busy.
const CHUNK_TRAJECTORIES: usize = 1 << 19;

/// The time-domain evaluator of a fixed scenario, for batches of designs.
pub struct DesignEvaluator {
    prepared: Chunked,
    evaluator: Box<dyn Evaluator>,
    weights: Weights,
    backend_line: String,
}

/// Metrics of `designs × speeds` (design-major), and of every road in the time domain.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Vehicle speeds, m/s.
    pub speeds: Vec<f64>,
    /// Road realisations per (design, speed); 0 in the frequency domain.
    pub roads: usize,
    /// Weights of J.
    pub weights: Weights,
    /// Per (design, speed): the means over the roads.
    pub summaries: Vec<Summary>,
    /// Per (design, speed, road); empty in the frequency domain.
    pub per_road: Vec<Metrics>,
}

/// A metric of the batch, as a mean per (design, speed) and per road.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// w1 J1 + w2 J2, N.
    J,
    /// RMS sprung-mass force, N.
    J1,
    /// RMS dynamic tyre load, N.
    J2,
    /// RMS suspension travel, m.
    TravelRms,
    /// Peak |suspension travel|, m (the largest over the roads for a mean).
    TravelPeak,
    /// Fraction of time the tyre would leave the road.
    LiftOffFraction,
}

impl Metric {
    pub const ALL: [Metric; 6] = [
        Metric::J,
        Metric::J1,
        Metric::J2,
        Metric::TravelRms,
        Metric::TravelPeak,
        Metric::LiftOffFraction,
    ];

    /// The name `eval --json` and the Python package use.
    pub fn name(self) -> &'static str {
        match self {
            Metric::J => "J",
            Metric::J1 => "J1",
            Metric::J2 => "J2",
            Metric::TravelRms => "travel_rms",
            Metric::TravelPeak => "travel_peak",
            Metric::LiftOffFraction => "lift_off_fraction",
        }
    }

    fn of_summary(self, s: &Summary) -> f64 {
        match self {
            Metric::J => s.j,
            Metric::J1 => s.j1,
            Metric::J2 => s.j2,
            Metric::TravelRms => s.travel_rms,
            Metric::TravelPeak => s.travel_peak,
            Metric::LiftOffFraction => s.lift_off_fraction,
        }
    }

    fn of_road(self, m: &Metrics, w: &Weights) -> f64 {
        match self {
            Metric::J => w.of(m),
            Metric::J1 => w.j1(m),
            Metric::J2 => m.j2,
            Metric::TravelRms => m.travel_rms,
            Metric::TravelPeak => m.travel_peak,
            Metric::LiftOffFraction => m.lift_off_fraction,
        }
    }
}

impl Evaluation {
    /// `metric` per (design, speed), design-major.
    pub fn summary(&self, metric: Metric) -> Vec<f64> {
        self.summaries
            .iter()
            .map(|s| metric.of_summary(s))
            .collect()
    }

    /// `metric` per (design, speed, road), design-major; empty in the frequency domain.
    pub fn road(&self, metric: Metric) -> Vec<f64> {
        let w = &self.weights;
        self.per_road.iter().map(|m| metric.of_road(m, w)).collect()
    }
}

/// The design of stiffness `ks` (N/m) and, where given, damping `c` (N s/m) and damper scale;
/// the others are the car's damping and the published damper (scale 1).
pub fn design(car: &QuarterCar, ks: f64, c: Option<f64>, damper_scale: Option<f64>) -> Design {
    let base = car.design(ks);
    Design {
        damping: c.unwrap_or(base.damping),
        damper_scale: damper_scale.unwrap_or(base.damper_scale),
        ..base
    }
}

/// The designs of gene columns of one length each (`c` and `damper_scale` optional), checked.
pub fn from_columns(
    car: &QuarterCar,
    ks: &[f64],
    c: Option<&[f64]>,
    damper_scale: Option<&[f64]>,
) -> Result<Vec<Design>> {
    for (name, column) in [("c", c), ("damper_scale", damper_scale)] {
        if let Some(g) = column.filter(|g| g.len() != ks.len()) {
            return Err(Error::invalid(
                name,
                format!("{} values", g.len()),
                &format!("needs one value per design ({} in ks)", ks.len()),
            ));
        }
    }
    let designs: Vec<Design> = (0..ks.len())
        .map(|i| design(car, ks[i], c.map(|c| c[i]), damper_scale.map(|s| s[i])))
        .collect();
    validate(&designs)?;
    Ok(designs)
}

/// Checks every design; a bad one is named by its index: `invalid c[3] = -5: ...`.
pub fn validate(designs: &[Design]) -> Result<()> {
    if designs.is_empty() {
        return Err(Error::invalid("designs", 0, "need at least one design"));
    }
    for (i, d) in designs.iter().enumerate() {
        d.validate().map_err(|e| match e {
            Error::Invalid {
                name,
                value,
                allowed,
            } => Error::Invalid {
                name: format!("{name}[{i}]"),
                value,
                allowed,
            },
            other => other,
        })?;
    }
    Ok(())
}

impl DesignEvaluator {
    /// Builds `cfg`'s roads, prepares the scenario of `model` and opens `backend` (`adapter`:
    /// a substring of the GPU adapter's name).
    pub fn open(
        cfg: &Config,
        model: Model,
        backend: Backend,
        adapter: Option<&str>,
    ) -> Result<Self> {
        cfg.validate()?;
        let roads = Arc::new(cfg.road.build()?);
        let prepared = cfg.scenario(model, roads)?.chunked(TABLE_MEMORY)?;
        let (evaluator, backend_line) =
            crate::eval::select::open(backend, adapter, cfg.integration.precision)?;
        Ok(DesignEvaluator {
            prepared,
            evaluator,
            weights: cfg.weights,
            backend_line,
        })
    }

    /// Which backend runs and why (one line).
    pub fn backend_line(&self) -> &str {
        &self.backend_line
    }

    /// Cpu or Gpu (after a GPU failure under `auto`: Cpu).
    pub fn backend(&self) -> Backend {
        self.evaluator.backend()
    }

    /// What runs the batches.
    pub fn device(&self) -> String {
        self.evaluator.device()
    }

    /// Vehicle speeds, m/s.
    pub fn speeds(&self) -> &[f64] {
        &self.prepared.scenario().speeds
    }

    /// Road realisations.
    pub fn roads(&self) -> usize {
        self.prepared.realisations()
    }

    /// Every design at every speed over every road, in chunks of at most
    /// [`CHUNK_TRAJECTORIES`] trajectories; an error names a design whose every road failed.
    pub fn evaluate(&mut self, designs: &[Design]) -> Result<Evaluation> {
        self.evaluate_with(designs, &mut |_, _| {})
    }

    /// [`Self::evaluate`], telling `progress` (designs done, designs) after each chunk.
    pub fn evaluate_with(
        &mut self,
        designs: &[Design],
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Evaluation> {
        validate(designs)?;
        let (speeds, roads) = (self.speeds().len(), self.roads());
        let per_design = speeds * roads;
        check_results(
            designs.len().saturating_mul(speeds),
            roads,
            1,
            "the designs at every speed (evaluate them in parts)",
        )?;
        let chunk = (CHUNK_TRAJECTORIES / per_design).max(1);
        let mut per_road = Vec::with_capacity(designs.len() * per_design);
        progress(0, designs.len());
        for part in designs.chunks(chunk) {
            let items: Vec<Item> = part
                .iter()
                .flat_map(|&design| (0..speeds).map(move |speed| Item { design, speed }))
                .collect();
            per_road.extend(self.prepared.evaluate(&mut *self.evaluator, &items)?);
            progress(per_road.len() / per_design, designs.len());
        }
        let summaries = per_road
            .chunks(roads)
            .map(|m| Summary::of(m, &self.weights))
            .collect();
        let evaluation = Evaluation {
            speeds: self.speeds().to_vec(),
            roads,
            weights: self.weights,
            summaries,
            per_road,
        };
        evaluation.require(designs, self.prepared.scenario().model)?;
        Ok(evaluation)
    }
}

/// (design, speed) pairs of one frequency-domain part between two progress reports: about a
/// second of work on a few cores, enough that the parts' ends cost nothing.
const FREQ_CHUNK_ITEMS: usize = 1 << 14;

/// The linear model's designs at `cfg`'s speeds from the road PSD (no roads, no backend).
pub fn frequency_domain(cfg: &Config, designs: &[Design], form: FreqSum) -> Result<Evaluation> {
    frequency_domain_with(cfg, designs, form, &mut |_, _| {})
}

/// [`frequency_domain`], telling `progress` (designs done, designs) after each part.
pub fn frequency_domain_with(
    cfg: &Config,
    designs: &[Design],
    form: FreqSum,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Evaluation> {
    cfg.validate()?;
    validate(designs)?;
    let psd = cfg.road.spectrum();
    psd.validate()?;
    cfg.road.harmonics.validate()?;
    let speeds = &cfg.speeds.values;
    let chunk = (FREQ_CHUNK_ITEMS / speeds.len().max(1)).max(1);
    let mut summaries = Vec::with_capacity(designs.len() * speeds.len());
    progress(0, designs.len());
    for part in designs.chunks(chunk) {
        let part: Vec<Summary> = part
            .par_iter()
            .flat_map_iter(|d| {
                speeds.iter().map(|&v| {
                    let h = &cfg.road.harmonics;
                    crate::signal::check()?;
                    frequency_domain_summary(&cfg.vehicle, d, &psd, h, v, form, &cfg.weights)
                })
            })
            .collect::<Result<_>>()?;
        summaries.extend(part);
        progress(summaries.len() / speeds.len(), designs.len());
    }
    let evaluation = Evaluation {
        speeds: speeds.clone(),
        roads: 0,
        weights: cfg.weights,
        summaries,
        per_road: Vec::new(),
    };
    evaluation.require(designs, Model::Linear)?;
    Ok(evaluation)
}

/// One row of a design table's results: a (design, speed), or with `road` one road of it.
/// The names carry the units (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Index of the design (0-based, in input order).
    pub design: usize,
    pub speed_m_s: f64,
    #[serde(rename = "ks_N_m")]
    pub ks_n_m: f64,
    #[serde(rename = "c_N_s_m")]
    pub c_n_s_m: f64,
    pub damper_scale: f64,
    /// The road (0-based); empty for the mean over the roads.
    pub road: Option<usize>,
    #[serde(rename = "J_N")]
    pub j_n: f64,
    #[serde(rename = "J1_N")]
    pub j1_n: f64,
    #[serde(rename = "J2_N")]
    pub j2_n: f64,
    /// Standard error of J over the roads (means only).
    #[serde(rename = "J_stderr_N")]
    pub j_stderr_n: Option<f64>,
    pub travel_rms_m: f64,
    pub travel_peak_m: f64,
    pub lift_off_fraction: f64,
    /// Failed trajectories (0 or 1 for one road).
    pub failed: usize,
}

impl Evaluation {
    /// Ok unless every road of a (design, speed) failed: that is an error naming the design (of
    /// `model`) and the speed, never a row of inf.
    pub fn require(&self, designs: &[Design], model: Model) -> Result<()> {
        let speeds = self.speeds.len();
        for (k, s) in self.summaries.iter().enumerate() {
            let (i, v) = (k / speeds, self.speeds[k % speeds]);
            s.require(|| format!("design {i} ({}) at {v} m/s", describe(model, &designs[i])))?;
        }
        Ok(())
    }

    /// The rows of `designs` (those evaluated): per (design, speed) the mean, followed with
    /// `per_road` by one row per road.
    pub fn rows(&self, designs: &[Design], per_road: bool) -> Vec<Row> {
        let speeds = self.speeds.len();
        let mut rows =
            Vec::with_capacity(self.summaries.len() * (1 + per_road as usize * self.roads));
        for (k, s) in self.summaries.iter().enumerate() {
            let (d, speed) = (&designs[k / speeds], self.speeds[k % speeds]);
            let row = |road: Option<usize>, value: &dyn Fn(Metric) -> f64| Row {
                design: k / speeds,
                speed_m_s: speed,
                ks_n_m: d.ks,
                c_n_s_m: d.damping,
                damper_scale: d.damper_scale,
                road,
                j_n: value(Metric::J),
                j1_n: value(Metric::J1),
                j2_n: value(Metric::J2),
                j_stderr_n: road.is_none().then_some(s.j_stderr),
                travel_rms_m: value(Metric::TravelRms),
                travel_peak_m: value(Metric::TravelPeak),
                lift_off_fraction: value(Metric::LiftOffFraction),
                failed: 0,
            };
            rows.push(Row {
                failed: s.failed,
                ..row(None, &|m| m.of_summary(s))
            });
            if per_road {
                let roads = &self.per_road[k * self.roads..(k + 1) * self.roads];
                for (r, m) in roads.iter().enumerate() {
                    rows.push(Row {
                        failed: m.failed as usize,
                        ..row(Some(r), &|x| x.of_road(m, &self.weights))
                    });
                }
            }
        }
        rows
    }
}

/// How result rows are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Comma-separated with a header whose names carry the units.
    Csv,
    /// One JSON object per line, with the same names.
    Jsonl,
}

/// The rows as text; floats in their shortest form that reads back to the same number.
pub fn write_rows(rows: &[Row], format: Format) -> String {
    let bytes = match format {
        Format::Csv => {
            let mut w = csv::Writer::from_writer(Vec::new());
            for r in rows {
                w.serialize(r).expect("a row serialises to memory");
            }
            w.into_inner().expect("an in-memory writer flushes")
        }
        Format::Jsonl => rows
            .iter()
            .flat_map(|r| {
                let mut line = serde_json::to_vec(r).expect("a row serialises");
                line.push(b'\n');
                line
            })
            .collect(),
    };
    String::from_utf8(bytes).expect("numbers and ASCII names are UTF-8")
}

/// One row of a design table: the genes, SI units; a missing one is the car's (c) or
/// [`Design::default`]'s.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DesignRow {
    /// Suspension stiffness, N/m.
    ks: f64,
    /// Linear damping, N s/m.
    c: Option<f64>,
    /// Factor on the MR damper's α, c0 and c1.
    damper_scale: Option<f64>,
    /// The passive law's voltage, V.
    voltage: Option<f64>,
    /// The continuous laws' gain, V s/m.
    control_gain: Option<f64>,
    /// The hybrid law's blend.
    blend: Option<f64>,
}

impl DesignRow {
    /// The genes given, k_s first.
    fn genes(&self) -> impl Iterator<Item = (Parameter, f64)> {
        [
            (Parameter::Stiffness, Some(self.ks)),
            (Parameter::Damping, self.c),
            (Parameter::DamperScale, self.damper_scale),
            (Parameter::Voltage, self.voltage),
            (Parameter::ControlGain, self.control_gain),
            (Parameter::Blend, self.blend),
        ]
        .into_iter()
        .filter_map(|(p, v)| v.map(|v| (p, v)))
    }
}

/// What a design row's deserialisation error says, naming the column and the bad value.
fn cell_error(e: &csv::Error, header: &csv::StringRecord, record: &csv::StringRecord) -> String {
    let csv::ErrorKind::Deserialize { err, .. } = e.kind() else {
        return e.to_string();
    };
    match err.field().map(|f| f as usize) {
        Some(f) => format!(
            "column {}: '{}' is not a number ({})",
            crate::error::echo(header.get(f).unwrap_or("?")),
            crate::error::echo(record.get(f).unwrap_or("")),
            err.kind()
        ),
        None => err.kind().to_string(),
    }
}

/// Reads a design table of `model` under `cfg` (CSV with a header of genes `ks`, and optionally
/// `c`, `damper_scale`, `voltage`, `control_gain`, `blend`; `#` starts a comment line) from
/// `text`, named `source` in errors, which name the line and the column: `designs.csv:4: column
/// c: invalid c = -5: ...`. A gene the model or its law would not run as given is refused.
pub fn read_designs(
    text: &str,
    source: &std::path::Path,
    cfg: &Config,
    model: Model,
) -> Result<Vec<Design>> {
    let at = |line: u64, message: String| Error::Parse {
        path: source.to_path_buf(),
        line: line as usize,
        message,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(text.as_bytes());
    let header = reader.headers().map_err(|e| at(1, e.to_string()))?.clone();
    let mut designs = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(1, |p| p.line());
            match e.kind() {
                csv::ErrorKind::UnequalLengths {
                    expected_len, len, ..
                } => at(
                    line,
                    format!("{len} columns, but the header has {expected_len}"),
                ),
                _ => at(line, e.to_string()),
            }
        })?;
        let line = record.position().map_or(1, |p| p.line());
        let row: DesignRow = record
            .deserialize(Some(&header))
            .map_err(|e| at(line, cell_error(&e, &header, &record)))?;
        for (p, v) in row.genes() {
            if let Some(why) = cfg.unrun(model, p, v)? {
                let name = p.name();
                return Err(at(line, format!("column {name}: {name} = {v}: {why}")));
            }
        }
        let design = (row.genes()).fold(cfg.vehicle.design(row.ks), |d, (p, v)| d.with(p, v));
        design.validate().map_err(|e| {
            let column = match &e {
                Error::Invalid { name, .. } => format!("column {name}: "),
                _ => String::new(),
            };
            at(line, format!("{column}{e}"))
        })?;
        designs.push(design);
    }
    if designs.is_empty() {
        return Err(at(
            1,
            "no designs (the table has a header and no rows)".into(),
        ));
    }
    Ok(designs)
}
