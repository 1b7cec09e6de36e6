//! Batch evaluation of any set of designs, for any optimiser or design table: the scenario
//! (roads sampled per speed) is prepared once, or chunk by chunk when its road tables exceed
//! [`TABLE_MEMORY`], and the evaluator (GPU buffers, compiled pipelines) kept, so each call is
//! one batch of designs × speeds × roads, split into parts of designs that bound the working
//! memory. A caller that writes each part out as it comes ([`DesignEvaluator::evaluate_parts`],
//! [`frequency_domain_parts`], [`RowWriter`]: `suspgpu eval --designs`) holds one part whatever
//! the table's length; one that keeps the whole evaluation (the Python package) is refused up
//! front where its per-road results exceed [`crate::batch::RESULT_MEMORY`]. [`single`] is one
//! design at every speed, for `eval`.

pub mod half_car;
pub mod single;

use crate::batch::{Chunked, Item, MetricSet, RESULT_MEMORY, TABLE_MEMORY};
use crate::config::{describe, Config};
use crate::error::{Error, Result};
use crate::eval::select::Backend;
use crate::eval::Evaluator;
use crate::model::frequency::{frequency_domain_summary, FreqSum};
use crate::model::half_car::frequency::HalfCarSummary;
use crate::model::objective::Summary;
use crate::model::{
    Design, HalfCarDesign, HalfCarMetrics, Metrics, Model, Parameter, QuarterCar, VehicleKind,
    Weights,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::io::Write;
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

/// Metrics of `designs × speeds` (design-major), and of every road in the time domain: of a
/// whole table, or of one part of it. The quarter car's by default (`S`, `M`: a (design, speed)'s
/// summary and a road's metrics); [`HalfCarEvaluation`] the half car's.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation<S = Summary, M = Metrics> {
    /// Index in the table of the first design evaluated here (0 for a whole table).
    pub first: usize,
    /// Vehicle speeds, m/s.
    pub speeds: Vec<f64>,
    /// Road realisations per (design, speed); 0 in the frequency domain.
    pub roads: usize,
    /// Weights of J.
    pub weights: Weights,
    /// Per (design, speed): the means over the roads.
    pub summaries: Vec<S>,
    /// Per (design, speed, road); empty in the frequency domain.
    pub per_road: Vec<M>,
}

/// A half car's table evaluated: per (design, speed) its [`HalfCarSummary`], per road its
/// [`HalfCarMetrics`].
pub type HalfCarEvaluation = Evaluation<HalfCarSummary, HalfCarMetrics>;

/// A vehicle's design as a design table holds it: the quarter car's [`Design`] or the half car's
/// [`HalfCarDesign`], with what its batch gives per road and per (design, speed). What a table
/// of either goes through (validation, the batch in parts, the means, the memory limit) is
/// written once, over this.
pub trait TableDesign: Copy + Send + Sync + 'static {
    /// The vehicle whose designs these are.
    const KIND: VehicleKind;
    /// One trajectory's metrics.
    type PerRoad: Copy + Default + Send;
    /// A (design, speed)'s means over the roads.
    type Summary;
    /// Checks every design; a bad one is named by its index: `invalid c[3] = -5: ...`.
    fn validate_all(designs: &[Self]) -> Result<()>;
    /// `items` over every road of `prepared` on `evaluator`, every metric.
    fn batch(
        prepared: &Chunked,
        evaluator: &mut dyn Evaluator,
        items: &[Item<Self>],
    ) -> Result<Vec<Self::PerRoad>>;
    /// The means of one (design, speed) over its roads.
    fn summary(per_road: &[Self::PerRoad], weights: &Weights) -> Self::Summary;
    /// The car's J, J1, J2 (and failures) in a summary.
    fn car(summary: &Self::Summary) -> &Summary;
    /// The design as an error names it, under `model`.
    fn describe(&self, model: Model) -> String;
}

impl TableDesign for Design {
    const KIND: VehicleKind = VehicleKind::QuarterCar;
    type PerRoad = Metrics;
    type Summary = Summary;
    fn validate_all(designs: &[Self]) -> Result<()> {
        validate(designs)
    }
    fn batch(
        prepared: &Chunked,
        evaluator: &mut dyn Evaluator,
        items: &[Item<Self>],
    ) -> Result<Vec<Metrics>> {
        prepared.evaluate(evaluator, items)
    }
    fn summary(per_road: &[Metrics], weights: &Weights) -> Summary {
        Summary::of(per_road, weights)
    }
    fn car(summary: &Summary) -> &Summary {
        summary
    }
    fn describe(&self, model: Model) -> String {
        describe(model, self)
    }
}

impl TableDesign for HalfCarDesign {
    const KIND: VehicleKind = VehicleKind::HalfCar;
    type PerRoad = HalfCarMetrics;
    type Summary = HalfCarSummary;
    fn validate_all(designs: &[Self]) -> Result<()> {
        half_car::validate(designs)
    }
    fn batch(
        prepared: &Chunked,
        evaluator: &mut dyn Evaluator,
        items: &[Item<Self>],
    ) -> Result<Vec<HalfCarMetrics>> {
        prepared.evaluate_half_car(evaluator, items, MetricSet::All)
    }
    fn summary(per_road: &[HalfCarMetrics], weights: &Weights) -> HalfCarSummary {
        HalfCarSummary::of(per_road, weights)
    }
    fn car(summary: &HalfCarSummary) -> &Summary {
        &summary.summary
    }
    fn describe(&self, model: Model) -> String {
        half_car::describe(model, self)
    }
}

/// Refuses an evaluation kept whole of `items` (design, speed) pairs over `roads` roads where
/// what it holds would not fit [`RESULT_MEMORY`]: each road's metrics (`M`) and `road_extra`
/// bytes made of them, each pair's summary (`S`) and `item_extra` bytes (a caller's copies: the
/// Python package's arrays).
fn check_held<S, M>(
    items: usize,
    roads: usize,
    road_extra: usize,
    item_extra: usize,
) -> Result<()> {
    let per_item = roads as f64 * (std::mem::size_of::<M>() + road_extra) as f64
        + (std::mem::size_of::<S>() + item_extra) as f64;
    let need = items as f64 * per_item;
    if need <= RESULT_MEMORY as f64 {
        return Ok(());
    }
    Err(Error::invalid(
        "roads",
        roads,
        &format!(
            "the designs at every speed (evaluate them in parts): {items} items × {roads} roads of per-road metrics and what is made of them need {:.2} GB, above the limit of {:.2} GB: use fewer roads, speeds or items",
            need / 1e9,
            RESULT_MEMORY as f64 / 1e9
        ),
    ))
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

impl<S, M> Evaluation<S, M> {
    /// Index in the table after the last design evaluated here: the designs done once this
    /// part is told.
    pub fn end(&self) -> usize {
        self.first + self.summaries.len() / self.speeds.len()
    }

    /// Ok unless every road of a (design, speed) failed: that is an error naming the design (of
    /// `model`, in the table `designs`) and the speed, never a row of inf.
    pub fn require<D: TableDesign<Summary = S, PerRoad = M>>(
        &self,
        designs: &[D],
        model: Model,
    ) -> Result<()> {
        let speeds = self.speeds.len();
        for (k, s) in self.summaries.iter().enumerate() {
            let (i, v) = (self.first + k / speeds, self.speeds[k % speeds]);
            let what = || format!("design {i} ({}) at {v} m/s", designs[i].describe(model));
            D::car(s).require(what)?;
        }
        Ok(())
    }
}

/// The parts of a table of `designs` that `run` tells, in order, joined into one evaluation,
/// its space reserved once the first part gives the shape.
fn joined<S, M>(
    designs: usize,
    run: impl FnOnce(&mut dyn FnMut(Evaluation<S, M>) -> Result<()>) -> Result<()>,
) -> Result<Evaluation<S, M>> {
    let mut all: Option<Evaluation<S, M>> = None;
    run(&mut |part| {
        match &mut all {
            Some(all) => {
                all.summaries.extend(part.summaries);
                all.per_road.extend(part.per_road);
            }
            None => {
                let mut first = part;
                let pairs = designs * first.speeds.len();
                first.summaries.reserve_exact(pairs - first.summaries.len());
                let roads = pairs * first.roads;
                first.per_road.reserve_exact(roads - first.per_road.len());
                all = Some(first);
            }
        }
        Ok(())
    })?;
    Ok(all.expect("a validated table has a design"))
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
        d.validate()
            .map_err(|e| e.renamed(|name| format!("{name}[{i}]")))?;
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

    /// Every design at every speed over every road, as one evaluation; refused up front where
    /// what it holds exceeds [`RESULT_MEMORY`] (a table that large goes part by part,
    /// [`Self::evaluate_parts`]). An error names a design whose every road failed.
    pub fn evaluate<D: TableDesign>(
        &mut self,
        designs: &[D],
    ) -> Result<Evaluation<D::Summary, D::PerRoad>> {
        self.evaluate_holding(designs, 0, 0)
    }

    /// [`Self::evaluate`] for a caller that makes `road_extra` bytes of each road's metrics and
    /// `item_extra` of each (design, speed)'s while it holds them (the Python package's arrays):
    /// the memory limit counts them too.
    pub fn evaluate_holding<D: TableDesign>(
        &mut self,
        designs: &[D],
        road_extra: usize,
        item_extra: usize,
    ) -> Result<Evaluation<D::Summary, D::PerRoad>> {
        let items = designs.len().saturating_mul(self.speeds().len());
        check_held::<D::Summary, D::PerRoad>(items, self.roads(), road_extra, item_extra)?;
        joined(designs.len(), |each| self.evaluate_parts(designs, each))
    }

    /// Every design at every speed over every road, in parts of at most
    /// [`CHUNK_TRAJECTORIES`] trajectories, each told to `each` in order once it ran: what is
    /// held is one part, whatever the number of designs. An error names a design whose every
    /// road failed; the parts before it were told. The designs are the scenario's vehicle's (a
    /// half car's on a half car's configuration): another kind is refused.
    pub fn evaluate_parts<D: TableDesign>(
        &mut self,
        designs: &[D],
        each: &mut dyn FnMut(Evaluation<D::Summary, D::PerRoad>) -> Result<()>,
    ) -> Result<()> {
        let kind = self.prepared.scenario().vehicle.kind();
        if kind != D::KIND {
            return Err(Error::invalid(
                "designs",
                format!("the {}'s", D::KIND.name()),
                &format!(
                    "the evaluator was opened for the {}: give its designs",
                    kind.name()
                ),
            ));
        }
        D::validate_all(designs)?;
        let (speeds, roads) = (self.speeds().len(), self.roads());
        let chunk = (CHUNK_TRAJECTORIES / (speeds * roads)).max(1);
        for (i, part) in designs.chunks(chunk).enumerate() {
            let items: Vec<Item<D>> = part
                .iter()
                .flat_map(|&design| (0..speeds).map(move |speed| Item { design, speed }))
                .collect();
            let per_road = D::batch(&self.prepared, &mut *self.evaluator, &items)?;
            let evaluation = Evaluation {
                first: i * chunk,
                speeds: self.speeds().to_vec(),
                roads,
                weights: self.weights,
                summaries: (per_road.chunks(roads))
                    .map(|m| D::summary(m, &self.weights))
                    .collect(),
                per_road,
            };
            evaluation.require(designs, self.prepared.scenario().model)?;
            each(evaluation)?;
        }
        Ok(())
    }
}

/// (design, speed) pairs of one frequency-domain part between two progress reports: about a
/// second of work on a few cores, enough that the parts' ends cost nothing.
const FREQ_CHUNK_ITEMS: usize = 1 << 14;

/// The linear model's designs at `cfg`'s speeds from the road PSD (no roads, no backend).
pub fn frequency_domain(cfg: &Config, designs: &[Design], form: FreqSum) -> Result<Evaluation> {
    joined(designs.len(), |each| {
        frequency_domain_parts(cfg, designs, form, each)
    })
}

/// [`frequency_domain`] in parts of about [`FREQ_CHUNK_ITEMS`] (design, speed) pairs, each told
/// to `each` in order once computed.
pub fn frequency_domain_parts(
    cfg: &Config,
    designs: &[Design],
    form: FreqSum,
    each: &mut dyn FnMut(Evaluation) -> Result<()>,
) -> Result<()> {
    cfg.validate()?;
    validate(designs)?;
    let psd = checked_spectrum(cfg)?;
    let h = &cfg.road.harmonics;
    let speeds = &cfg.speeds.values;
    let summary = |d: &Design, v: f64| {
        frequency_domain_summary(&cfg.vehicle, d, &psd, h, v, form, &cfg.weights)
    };
    frequency_parts(designs, speeds, summary, |first, summaries| {
        let evaluation = Evaluation {
            first,
            speeds: speeds.clone(),
            roads: 0,
            weights: cfg.weights,
            summaries,
            per_road: Vec::new(),
        };
        evaluation.require(designs, Model::Linear)?;
        each(evaluation)
    })
}

/// The road PSD of `cfg`'s frequency domain, checked with its harmonics.
fn checked_spectrum(cfg: &Config) -> Result<crate::model::RoadPsd> {
    let psd = cfg.road.spectrum();
    psd.validate()?;
    cfg.road.harmonics.validate()?;
    Ok(psd)
}

/// `summary` of every design at every speed (design-major), computed in parallel in parts of
/// about [`FREQ_CHUNK_ITEMS`] (design, speed) pairs, each told to `each` in order with the index
/// of its first design; a signal stops it between two pairs.
fn frequency_parts<D: Sync, S: Send>(
    designs: &[D],
    speeds: &[f64],
    summary: impl Fn(&D, f64) -> Result<S> + Sync,
    mut each: impl FnMut(usize, Vec<S>) -> Result<()>,
) -> Result<()> {
    let chunk = (FREQ_CHUNK_ITEMS / speeds.len().max(1)).max(1);
    for (i, part) in designs.chunks(chunk).enumerate() {
        let summaries = part
            .par_iter()
            .flat_map_iter(|d| {
                speeds.iter().map(|&v| {
                    crate::signal::check()?;
                    summary(d, v)
                })
            })
            .collect::<Result<_>>()?;
        each(i * chunk, summaries)?;
    }
    Ok(())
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
    /// The genes below are the model's and its law's only: a column the model does not read
    /// would read as if it had run. Linear damping (the linear model).
    #[serde(rename = "c_N_s_m", default, skip_serializing_if = "Option::is_none")]
    pub c_n_s_m: Option<f64>,
    /// Factor on the MR damper's α, c0 and c1 (the MR model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_scale: Option<f64>,
    /// The passive law's voltage.
    #[serde(rename = "voltage_V", default, skip_serializing_if = "Option::is_none")]
    pub voltage_v: Option<f64>,
    /// The continuous laws' gain.
    #[serde(
        rename = "control_gain_V_s_m",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub control_gain_v_s_m: Option<f64>,
    /// The hybrid law's blend.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blend: Option<f64>,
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
    /// The rows of the designs evaluated here (of the table `designs`), with the genes `genes`
    /// (those the model and its law read, [`Config::genes_read`]): per (design, speed) the
    /// mean, followed with `per_road` by one row per road.
    pub fn rows(&self, designs: &[Design], genes: &[Parameter], per_road: bool) -> Vec<Row> {
        let speeds = self.speeds.len();
        let mut rows =
            Vec::with_capacity(self.summaries.len() * (1 + per_road as usize * self.roads));
        for (k, s) in self.summaries.iter().enumerate() {
            let i = self.first + k / speeds;
            let (d, speed) = (&designs[i], self.speeds[k % speeds]);
            let gene = |p: Parameter| genes.contains(&p).then(|| d.get(p));
            let row = |road: Option<usize>, value: &dyn Fn(Metric) -> f64| Row {
                design: i,
                speed_m_s: speed,
                ks_n_m: d.ks,
                c_n_s_m: gene(Parameter::Damping),
                damper_scale: gene(Parameter::DamperScale),
                voltage_v: gene(Parameter::Voltage),
                control_gain_v_s_m: gene(Parameter::ControlGain),
                blend: gene(Parameter::Blend),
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

/// Rows written as they come, in one format, under one header: a table's parts one after
/// another, so that only one part is held. Floats in their shortest form that reads back to the
/// same number.
pub enum RowWriter<W: Write> {
    Csv(Box<csv::Writer<W>>),
    Jsonl(W),
}

impl<W: Write> RowWriter<W> {
    pub fn new(out: W, format: Format) -> Self {
        match format {
            Format::Csv => RowWriter::Csv(Box::new(csv::Writer::from_writer(out))),
            Format::Jsonl => RowWriter::Jsonl(out),
        }
    }

    /// Writes `rows` (the header before the first) and flushes them: a reader of a pipe gets
    /// each part as soon as it ran.
    pub fn write<R: Serialize>(&mut self, rows: &[R]) -> std::io::Result<()> {
        match self {
            RowWriter::Csv(w) => {
                (rows.iter()).try_for_each(|r| w.serialize(r).map_err(io_error))?;
                w.flush()
            }
            RowWriter::Jsonl(w) => {
                rows.iter().try_for_each(|r| {
                    serde_json::to_writer(&mut *w, r)?;
                    w.write_all(b"\n")
                })?;
                w.flush()
            }
        }
    }
}

/// The I/O error inside a CSV one (so that a closed pipe stays one), or the CSV error as I/O.
fn io_error(e: csv::Error) -> std::io::Error {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => e,
        kind => std::io::Error::other(format!("{kind:?}")),
    }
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

/// Most designs of type `D` (a quarter car's, a half car's) a table may hold: their genes are
/// what grows with it when it is evaluated part by part, and they stay within [`RESULT_MEMORY`].
const fn most_designs<D>() -> usize {
    RESULT_MEMORY / std::mem::size_of::<D>()
}

/// Refuses a table of more lines (its header included) than [`most_designs`] of `D`, counted
/// before any row is parsed: a table that large is refused at once, not once its designs fill
/// the memory.
fn check_design_count<D>(text: &str) -> Result<()> {
    let lines = text.lines().count();
    let most = most_designs::<D>();
    if lines <= most {
        return Ok(());
    }
    Err(Error::invalid(
        "designs",
        format!("{lines} lines"),
        &format!(
            "at most {most} designs fit the limit of {:.2} GB ({} B each): split the table",
            RESULT_MEMORY as f64 / 1e9,
            std::mem::size_of::<D>()
        ),
    ))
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
    read_table(text, source, |row: DesignRow| {
        for (p, v) in row.genes() {
            if let Some(why) = cfg.unrun(model, p, v)? {
                let name = p.name();
                return Ok(Err(format!("column {name}: {name} = {v}: {why}")));
            }
        }
        let design = (row.genes()).fold(cfg.vehicle.design(row.ks), |d, (p, v)| d.with(p, v));
        Ok(design.validate().map(|()| design).map_err(column_error))
    })
}

/// A design's validation error as a table's row names it: `column c: invalid c = -5: ...`.
fn column_error(e: Error) -> String {
    let column = match &e {
        Error::Invalid { name, .. } => format!("column {name}: "),
        _ => String::new(),
    };
    format!("{column}{e}")
}

/// The designs of a table (CSV with a header, `#` starts a comment line) from `text`, named
/// `source` in errors: each row read as a `T` and made a design by `design`, whose message
/// (`Ok(Err(..))`) is put at the row's line; a table without rows is refused.
fn read_table<T: serde::de::DeserializeOwned, D>(
    text: &str,
    source: &std::path::Path,
    mut design: impl FnMut(T) -> Result<std::result::Result<D, String>>,
) -> Result<Vec<D>> {
    let at = |line: u64, message: String| Error::Parse {
        path: source.to_path_buf(),
        line: line as usize,
        message,
    };
    check_design_count::<D>(text)?;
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
        let row: T = record
            .deserialize(Some(&header))
            .map_err(|e| at(line, cell_error(&e, &header, &record)))?;
        designs.push(design(row)?.map_err(|message| at(line, message))?);
    }
    if designs.is_empty() {
        return Err(at(
            1,
            "no designs (the table has a header and no rows)".into(),
        ));
    }
    Ok(designs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_table_of_more_designs_than_fit_is_refused_before_it_is_parsed() {
        let most = "\n".repeat(most_designs::<Design>());
        assert!(check_design_count::<Design>(&most).is_ok());
        let e = (check_design_count::<Design>(&(most + "\n")))
            .unwrap_err()
            .to_string();
        let lines = format!("invalid designs = {} lines", most_designs::<Design>() + 1);
        assert!(e.contains(&lines) && e.contains("split the table"), "{e}");
    }
}
