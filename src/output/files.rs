//! The study's files: results.json, results.csv, schedule.csv, history.csv. Each is written to a
//! uniquely named temporary file beside its target and renamed into place, so an interrupted
//! run never leaves a half-written file, and two processes never share a temporary name.
//!
//! The CSV files are written from serde row structs (shortest round-trip floats); every column
//! name carries its unit, and the columns the files share have the same names.

use crate::config::{Config, Method};
use crate::error::{Error, Result};
use crate::model::half_car::{FRONT, REAR};
use crate::model::iso2631::reaction_text;
use crate::model::space::{DesignGene, VehicleDesign};
use crate::model::{ControlLaw, Design, Model, Objective, Parameter, RoadClass};
use crate::study::laws::LawOptimum;
use crate::study::results::ModelRun;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The shape of results.json, which the file names as `schema`. 1 is the unnamed shape of the
/// files before it: their designs may lack the genes added since (the Spencer damper's voltage,
/// control gain and blend), which read as the defaults.
pub const SCHEMA: u64 = 2;

/// results.json as written: the schema, then the study's output.
#[derive(Serialize)]
struct Versioned<'a> {
    schema: u64,
    #[serde(flatten)]
    out: &'a StudyOutput,
}

/// Everything a study produced; results.json is this, serialised (with [`SCHEMA`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StudyOutput {
    pub tool: String,
    pub version: String,
    /// The command line that ran the study.
    #[serde(default)]
    pub command_line: Vec<String>,
    /// When the study started, RFC 3339, UTC.
    #[serde(default)]
    pub started: String,
    /// Whether the study was interrupted: the runs are those it completed.
    #[serde(default)]
    pub partial: bool,
    pub backend: crate::eval::Backend,
    pub adapter: String,
    /// Why this backend (the selection line).
    pub backend_reason: String,
    /// Realisations every candidate drove on.
    pub realisations: usize,
    /// The MR damper's static preload k1 x0, N: balanced at equilibrium, so it does not enter
    /// the dynamics; reported so that the damper can be checked.
    #[serde(default)]
    pub damper_static_preload: Option<f64>,
    pub config: Config,
    pub wall_s: f64,
    pub runs: Vec<ModelRun>,
    /// `--objective pareto`: the fronts, per model.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pareto: Vec<crate::study::results::ParetoRun>,
    /// A comparison of control laws (`--control` with several): per law the optima, the gains
    /// over the best passive design and the force–velocity loops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub laws: Option<crate::study::laws::LawResults>,
    /// Statements the run makes about its own results (resolution of the schedule).
    pub notes: Vec<String>,
}

/// A failed write of `path`.
pub fn write_error(path: &Path) -> impl FnOnce(std::io::Error) -> Error + '_ {
    move |source| Error::Write {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `contents` to `path` atomically: a temporary file in the same folder, renamed over
/// `path` once complete (removed on any error). Never writes through what is not a regular
/// file (a device such as /dev/null, a folder, a link). The file gets the mode any new file
/// gets (0666 less the umask; a temporary file alone would be 0600).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    write_atomic_with(path, |out| {
        out.write_all(contents).map_err(write_error(path))
    })
}

/// [`write_atomic`] of what `write` writes (buffered), as it writes it: a file too large to
/// hold is written part by part, and still appears whole or not at all.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn std::io::Write) -> Result<()>,
) -> Result<()> {
    if let Ok(m) = std::fs::symlink_metadata(path) {
        if !m.is_file() {
            return Err(Error::invalid(
                "output file",
                path.display(),
                "is not a regular file (a device, a folder or a link): give a file path",
            ));
        }
    }
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".suspgpu-").suffix(".tmp");
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir).map_err(write_error(path))?;
    let mut out = std::io::BufWriter::new(tmp.as_file_mut());
    write(&mut out)?;
    out.flush().map_err(write_error(path))?;
    drop(out);
    tmp.persist(path).map_err(|e| Error::Write {
        path: path.to_path_buf(),
        source: e.error,
    })?;
    Ok(())
}

/// The run folder's name for a start time: `run-2026-12-15T22-04-05` (UTC).
pub fn run_folder_name(start: SystemTime) -> String {
    let stamp = humantime::format_rfc3339_seconds(start).to_string();
    format!("run-{}", stamp.trim_end_matches('Z').replace(':', "-"))
}

/// A new folder under ./suspgpu-out/ named after the start time (`-1`, `-2`, ... appended
/// while the name is taken).
pub fn default_out_dir(start: SystemTime) -> PathBuf {
    let name = run_folder_name(start);
    std::iter::once(name.clone())
        .chain((1..).map(|i| format!("{name}-{i}")))
        .map(|n| Path::new("suspgpu-out").join(n))
        .find(|p| !p.exists())
        .expect("an unused folder name")
}

/// One row of results.csv: a model × objective × speed (× road class).
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct ResultRow {
    pub model: Model,
    pub objective: Objective,
    /// The slot's road class, in a study over several classes (no column otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<RoadClass>,
    pub speed_m_s: f64,
    /// The quarter car's optimum (no columns for the half car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_ns_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_scale: Option<f64>,
    /// The half car's optimum, per axle (no columns for the quarter car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kf_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kr_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cf_ns_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cr_ns_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_scale_front: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_scale_rear: Option<f64>,
    /// The MR model's control law (empty: the fixed damper, or the linear model).
    pub control: Option<ControlLaw>,
    /// The control gains where the run optimised them (`--genome stiffness-control`), named
    /// as [`Parameter::column`]; empty otherwise.
    pub voltage_v: Option<f64>,
    pub control_gain_v_s_per_m: Option<f64>,
    pub blend: Option<f64>,
    #[serde(rename = "J_n")]
    pub j_n: f64,
    #[serde(rename = "J1_n")]
    pub j1_n: f64,
    #[serde(rename = "J2_n")]
    pub j2_n: f64,
    #[serde(rename = "J_stderr_n")]
    pub j_stderr_n: f64,
    pub travel_rms_m: f64,
    pub lift_off_fraction: f64,
    /// ISO 2631-1 a_w of the optimum, m/s², and its comfort reaction(s).
    pub a_w_m_s2: f64,
    pub reaction: String,
    /// The half car's RMS heave (m/s²) and pitch (rad/s²) acceleration at the optimum, and
    /// its front and rear ride frequencies, Hz (no columns for the quarter car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heave_rms_m_s2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pitch_rms_rad_s2: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ride_frequency_front_hz: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ride_frequency_rear_hz: Option<f64>,
    /// The classic design's k_s (the half car's at both axles).
    pub ks_classic_n_per_m: f64,
    #[serde(rename = "J_classic_n")]
    pub j_classic_n: f64,
    #[serde(rename = "J1_classic_n")]
    pub j1_classic_n: f64,
    #[serde(rename = "J2_classic_n")]
    pub j2_classic_n: f64,
    pub a_w_classic_m_s2: f64,
    pub reaction_classic: String,
    pub improvement_pct: f64,
    pub improvement_stderr_pct: Option<f64>,
    /// The quarter car's interval of k_s* (empty without one; no columns for the half car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks_ci_low_n_per_m: Option<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks_ci_high_n_per_m: Option<Option<f64>>,
    /// The half car's intervals of k_f* and k_r* (empty without them; no columns for the
    /// quarter car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kf_ci_low_n_per_m: Option<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kf_ci_high_n_per_m: Option<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kr_ci_low_n_per_m: Option<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kr_ci_high_n_per_m: Option<Option<f64>>,
    pub resolved: Option<bool>,
    pub evaluations: usize,
    pub method: Method,
    /// Road realisations behind the optimum (0 in the frequency domain).
    pub realisations: usize,
    /// With --target-ci: whether the interval of k_s* met the target.
    pub target_met: Option<bool>,
    /// Under constraints: whether the optimum keeps every limit (false: the least-violating
    /// design found, no design was feasible).
    pub feasible: Option<bool>,
    /// Under constraints: Σ max(0, g/limit − 1) of the optimum.
    pub violation: Option<f64>,
    /// Under constraints: the limits reached or exceeded, `+`-joined.
    pub active_constraints: Option<String>,
    /// Roads that failed for the optimum and for the classic design (left out of their means),
    /// in a study where some failed (no columns otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed_roads: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failed_roads_classic: Option<usize>,
}

/// Every row of results.csv.
pub fn result_rows(out: &StudyOutput) -> Vec<ResultRow> {
    let speeds = || out.runs.iter().flat_map(|r| &r.speeds);
    let failures = speeds().any(|p| p.opt.failed + p.classic.failed > 0);
    out.runs
        .iter()
        .flat_map(|run| {
            run.speeds.iter().map(|p| {
                let gene = |g: Parameter| {
                    // The half car's per-axle gains are in schedule.csv.
                    let d = (run.genes.iter()).find(|d| d.parameter == g && d.axle.is_none())?;
                    Some(p.optimum.get(d))
                };
                let quarter = p.optimum.quarter_car();
                let axles = p.optimum.half_car().map(|h| h.axles);
                let axle = |i: usize, f: fn(&Design) -> f64| corner(&p.optimum, Some(i), f);
                let body = p.opt.body.as_ref();
                let ride = |i: usize| p.ride_frequencies_hz.map(|f| f[i]);
                let ci = |i: usize, end: usize| axles.map(|_| p.axle_ks_ci.map(|c| c[i][end]));
                let ks_ci = |end: usize| quarter.map(|_| p.ks_ci.map(|c| c[end]));
                ResultRow {
                    model: run.model,
                    objective: run.objective,
                    class: p.class,
                    speed_m_s: p.speed,
                    ks_n_per_m: corner(&p.optimum, None, |d| d.ks),
                    c_ns_per_m: corner(&p.optimum, None, |d| d.damping),
                    damper_scale: corner(&p.optimum, None, |d| d.damper_scale),
                    kf_n_per_m: axle(FRONT, |d| d.ks),
                    kr_n_per_m: axle(REAR, |d| d.ks),
                    cf_ns_per_m: axle(FRONT, |d| d.damping),
                    cr_ns_per_m: axle(REAR, |d| d.damping),
                    damper_scale_front: axle(FRONT, |d| d.damper_scale),
                    damper_scale_rear: axle(REAR, |d| d.damper_scale),
                    control: run.law,
                    voltage_v: gene(Parameter::Voltage),
                    control_gain_v_s_per_m: gene(Parameter::ControlGain),
                    blend: gene(Parameter::Blend),
                    j_n: p.opt.j,
                    j1_n: p.opt.j1,
                    j2_n: p.opt.j2,
                    j_stderr_n: p.opt.j_stderr,
                    travel_rms_m: p.opt.travel_rms,
                    lift_off_fraction: p.opt.lift_off_fraction,
                    a_w_m_s2: p.opt.a_w,
                    reaction: reaction_text(p.opt.a_w),
                    heave_rms_m_s2: body.map(|b| b.heave_rms),
                    pitch_rms_rad_s2: body.map(|b| b.pitch_rms),
                    ride_frequency_front_hz: ride(FRONT),
                    ride_frequency_rear_hz: ride(REAR),
                    ks_classic_n_per_m: p.ks_classic,
                    j_classic_n: p.classic.j,
                    j1_classic_n: p.classic.j1,
                    j2_classic_n: p.classic.j2,
                    a_w_classic_m_s2: p.classic.a_w,
                    reaction_classic: reaction_text(p.classic.a_w),
                    improvement_pct: p.improvement_pct,
                    improvement_stderr_pct: p.improvement_stderr_pct,
                    ks_ci_low_n_per_m: ks_ci(0),
                    ks_ci_high_n_per_m: ks_ci(1),
                    kf_ci_low_n_per_m: ci(FRONT, 0),
                    kf_ci_high_n_per_m: ci(FRONT, 1),
                    kr_ci_low_n_per_m: ci(REAR, 0),
                    kr_ci_high_n_per_m: ci(REAR, 1),
                    resolved: p.resolved,
                    evaluations: p.evaluations,
                    method: run.method,
                    realisations: p.realisations,
                    target_met: p.target_met,
                    feasible: p.feasibility.as_ref().map(|f| f.feasible),
                    violation: p.feasibility.as_ref().map(|f| f.violation),
                    active_constraints: p.feasibility.as_ref().map(|f| f.active_names()),
                    failed_roads: failures.then_some(p.opt.failed),
                    failed_roads_classic: failures.then_some(p.classic.failed),
                }
            })
        })
        .collect()
}

/// A design's value `f` for a row's column: the quarter car's (`axle` None) or the half car's
/// at `axle`; None where the design is the other vehicle's (no such column).
fn corner(design: &VehicleDesign, axle: Option<usize>, f: fn(&Design) -> f64) -> Option<f64> {
    match (design, axle) {
        (VehicleDesign::QuarterCar(d), None) => Some(f(d)),
        (VehicleDesign::HalfCar(h), Some(i)) => Some(f(&h.axles[i])),
        _ => None,
    }
}

/// Serialises `rows` as CSV with a header.
pub fn to_csv<R: Serialize>(rows: &[R]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).expect("a row serialises");
    }
    String::from_utf8(w.into_inner().expect("memory writer")).expect("CSV is UTF-8")
}

/// One row of history.csv: the best and mean J of one generation at one speed.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct HistoryRow {
    pub model: Model,
    pub objective: Objective,
    /// As in [`ResultRow::class`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub class: Option<RoadClass>,
    pub speed_m_s: f64,
    pub generation: usize,
    #[serde(rename = "best_J_n")]
    pub best_j_n: f64,
    #[serde(rename = "mean_J_n")]
    pub mean_j_n: f64,
    pub evaluations: usize,
}

/// Every row of history.csv.
pub fn history_rows(out: &StudyOutput) -> Vec<HistoryRow> {
    out.runs
        .iter()
        .flat_map(|run| {
            run.speeds.iter().flat_map(move |p| {
                p.history.iter().map(move |h| HistoryRow {
                    model: run.model,
                    objective: run.objective,
                    class: p.class,
                    speed_m_s: p.speed,
                    generation: h.generation,
                    best_j_n: h.best,
                    mean_j_n: h.mean,
                    evaluations: h.evaluations,
                })
            })
        })
        .collect()
}

/// Speed → optimal parameters: the table a variable-stiffness controller loads. Its columns
/// are model, objective, class (a study over several road classes only), control (a study under
/// control laws only: the run's law), speed_m_s and one column per gene any run optimised,
/// named as in results.csv (the half car's per axle: kf_n_per_m, kr_n_per_m, ...) and empty
/// for a run that did not optimise it. The half car's add the 95 % intervals of k_f* and k_r*
/// (empty without a bootstrap) and the optimum's front and rear ride frequencies. The columns
/// depend on the study, so the rows are written field by field.
pub fn schedule_csv(out: &StudyOutput) -> String {
    let mut genes: Vec<DesignGene> = Vec::new();
    for g in out.runs.iter().flat_map(|r| &r.genes) {
        if !genes.iter().any(|d| same_gene(d, g)) {
            genes.push(*g);
        }
    }
    let classes = out
        .runs
        .iter()
        .flat_map(|r| &r.speeds)
        .any(|p| p.class.is_some());
    let laws = out.runs.iter().any(|r| r.law.is_some());
    let half_car = genes.iter().any(|g| g.axle.is_some());
    let columns: Vec<String> = genes.iter().map(DesignGene::column).collect();
    let mut w = csv::Writer::from_writer(Vec::new());
    let header = ["model", "objective"]
        .into_iter()
        .chain(classes.then_some("class"))
        .chain(laws.then_some("control"))
        .chain(["speed_m_s"])
        .chain(columns.iter().map(String::as_str))
        .chain(
            half_car
                .then_some(HALF_CAR_SCHEDULE_COLUMNS)
                .into_iter()
                .flatten(),
        );
    w.write_record(header).expect("memory writer");
    for run in &out.runs {
        for p in &run.speeds {
            let mut record = vec![
                run.model.name().to_string(),
                run.objective.name().to_string(),
            ];
            record.extend(p.class.map(|c| format!("{c:?}")));
            if laws {
                record.push(run.law.map_or(String::new(), |l| l.name().to_string()));
            }
            record.push(ryu_f64(p.speed));
            record.extend(
                genes
                    .iter()
                    .map(|g| match run.genes.iter().find(|d| same_gene(d, g)) {
                        Some(d) => ryu_f64(p.optimum.get(d)),
                        None => String::new(),
                    }),
            );
            if half_car {
                let text = |x: Option<f64>| x.map_or(String::new(), ryu_f64);
                let ci = p.axle_ks_ci;
                for axle in [FRONT, REAR] {
                    record.extend((0..2).map(|end| text(ci.map(|c| c[axle][end]))));
                }
                let ride = p.ride_frequencies_hz;
                record.extend([FRONT, REAR].map(|axle| text(ride.map(|f| f[axle]))));
            }
            w.write_record(&record).expect("memory writer");
        }
    }
    String::from_utf8(w.into_inner().expect("memory writer")).expect("CSV is UTF-8")
}

/// What the half car's schedule.csv holds after its genes.
pub const HALF_CAR_SCHEDULE_COLUMNS: [&str; 6] = [
    "kf_ci_low_n_per_m",
    "kf_ci_high_n_per_m",
    "kr_ci_low_n_per_m",
    "kr_ci_high_n_per_m",
    "ride_frequency_front_hz",
    "ride_frequency_rear_hz",
];

/// Whether two genes set the same parameter at the same place (their bounds aside).
fn same_gene(a: &DesignGene, b: &DesignGene) -> bool {
    (a.parameter, a.axle) == (b.parameter, b.axle)
}

/// One row of laws.csv: a control law's optimum at one speed against the best passive design.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct LawRow {
    pub control: ControlLaw,
    pub objective: Objective,
    pub speed_m_s: f64,
    pub ks_n_per_m: f64,
    pub ks_ci_low_n_per_m: Option<f64>,
    pub ks_ci_high_n_per_m: Option<f64>,
    /// The law's gains and their 95 % intervals, empty where the law has no such gene.
    pub voltage_v: Option<f64>,
    pub voltage_ci_low_v: Option<f64>,
    pub voltage_ci_high_v: Option<f64>,
    pub control_gain_v_s_per_m: Option<f64>,
    pub control_gain_ci_low_v_s_per_m: Option<f64>,
    pub control_gain_ci_high_v_s_per_m: Option<f64>,
    pub blend: Option<f64>,
    pub blend_ci_low: Option<f64>,
    pub blend_ci_high: Option<f64>,
    #[serde(rename = "J_n")]
    pub j_n: f64,
    #[serde(rename = "J1_n")]
    pub j1_n: f64,
    #[serde(rename = "J2_n")]
    pub j2_n: f64,
    #[serde(rename = "J_stderr_n")]
    pub j_stderr_n: f64,
    /// (J_passive − J) / J_passive, %, and its paired standard error over the roads.
    pub gain_over_passive_pct: f64,
    pub gain_stderr_pct: Option<f64>,
}

/// Every row of laws.csv (none without a comparison of laws).
pub fn law_rows(out: &StudyOutput) -> Vec<LawRow> {
    out.laws
        .iter()
        .flat_map(|l| &l.optima)
        .map(law_row)
        .collect()
}

fn law_row(o: &LawOptimum) -> LawRow {
    let gene = |p: Parameter| o.genes.iter().find(|g| g.parameter == p);
    let value = |p: Parameter| gene(p).map(|_| o.optimum.get(p));
    let ci = |p: Parameter, end: usize| gene(p).and_then(|g| g.ci).map(|c| c[end]);
    LawRow {
        control: o.law,
        objective: o.objective,
        speed_m_s: o.speed,
        ks_n_per_m: o.optimum.ks,
        ks_ci_low_n_per_m: ci(Parameter::Stiffness, 0),
        ks_ci_high_n_per_m: ci(Parameter::Stiffness, 1),
        voltage_v: value(Parameter::Voltage),
        voltage_ci_low_v: ci(Parameter::Voltage, 0),
        voltage_ci_high_v: ci(Parameter::Voltage, 1),
        control_gain_v_s_per_m: value(Parameter::ControlGain),
        control_gain_ci_low_v_s_per_m: ci(Parameter::ControlGain, 0),
        control_gain_ci_high_v_s_per_m: ci(Parameter::ControlGain, 1),
        blend: value(Parameter::Blend),
        blend_ci_low: ci(Parameter::Blend, 0),
        blend_ci_high: ci(Parameter::Blend, 1),
        j_n: o.opt.j,
        j1_n: o.opt.j1,
        j2_n: o.opt.j2,
        j_stderr_n: o.opt.j_stderr,
        gain_over_passive_pct: o.gain_pct,
        gain_stderr_pct: o.gain_stderr_pct,
    }
}

/// A float as the serde rows write it: shortest round trip.
fn ryu_f64(v: f64) -> String {
    ryu::Buffer::new().format(v).to_string()
}

/// Writes the four files into `dir` (created if needed), and laws.csv after a comparison of
/// control laws; returns their paths.
pub fn write_study(dir: &Path, out: &StudyOutput) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(write_error(dir))?;
    let json = serde_json::to_string_pretty(&Versioned {
        schema: SCHEMA,
        out,
    })
    .expect("study output serialises");
    let files = [
        ("results.json", json),
        ("results.csv", to_csv(&result_rows(out))),
        ("schedule.csv", schedule_csv(out)),
        ("history.csv", to_csv(&history_rows(out))),
    ];
    let laws = out
        .laws
        .as_ref()
        .map(|_| ("laws.csv", to_csv(&law_rows(out))));
    let fronts =
        (!out.pareto.is_empty()).then(|| ("pareto.csv", to_csv(&pareto_rows(&out.pareto))));
    files
        .iter()
        .chain(laws.as_ref())
        .chain(fronts.as_ref())
        .map(|(name, text)| {
            let path = dir.join(name);
            write_atomic(&path, text.as_bytes())?;
            Ok(path)
        })
        .collect()
}

/// One row of pareto.csv: a point of a front, or the weighted optimum or classic design beside
/// it.
#[derive(Debug, Serialize, Deserialize, PartialEq)]
pub struct ParetoRow {
    pub model: Model,
    pub speed_m_s: f64,
    /// `front`, `weighted` (the paper's weighted optimum) or `classic`.
    pub point: String,
    /// The quarter car's design (no columns for the half car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ks_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c_ns_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_scale: Option<f64>,
    /// The half car's design, per axle (no columns for the quarter car).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kf_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kr_n_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cf_ns_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cr_ns_per_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_scale_front: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damper_scale_rear: Option<f64>,
    #[serde(rename = "J1_n")]
    pub j1_n: f64,
    #[serde(rename = "J2_n")]
    pub j2_n: f64,
    pub travel_rms_m: f64,
    pub feasible: bool,
}

/// Every row of pareto.csv: per model and speed, the front then the two marked designs.
pub fn pareto_rows(runs: &[crate::study::results::ParetoRun]) -> Vec<ParetoRow> {
    let row =
        |model: Model, speed: f64, point: &str, p: &crate::study::results::FrontPoint| ParetoRow {
            model,
            speed_m_s: speed,
            point: point.to_string(),
            ks_n_per_m: corner(&p.design, None, |d| d.ks),
            c_ns_per_m: corner(&p.design, None, |d| d.damping),
            damper_scale: corner(&p.design, None, |d| d.damper_scale),
            kf_n_per_m: corner(&p.design, Some(FRONT), |d| d.ks),
            kr_n_per_m: corner(&p.design, Some(REAR), |d| d.ks),
            cf_ns_per_m: corner(&p.design, Some(FRONT), |d| d.damping),
            cr_ns_per_m: corner(&p.design, Some(REAR), |d| d.damping),
            damper_scale_front: corner(&p.design, Some(FRONT), |d| d.damper_scale),
            damper_scale_rear: corner(&p.design, Some(REAR), |d| d.damper_scale),
            j1_n: p.summary.j1,
            j2_n: p.summary.j2,
            travel_rms_m: p.summary.travel_rms,
            feasible: p.feasible,
        };
    runs.iter()
        .flat_map(|r| {
            r.speeds.iter().flat_map(move |s| {
                s.front
                    .iter()
                    .map(move |p| row(r.model, s.speed, "front", p))
                    .chain([
                        row(r.model, s.speed, "weighted", &s.weighted),
                        row(r.model, s.speed, "classic", &s.classic),
                    ])
            })
        })
        .collect()
}

/// Reads results.json's `text` (from `path`, named in errors) of schema 1 or [`SCHEMA`]; a
/// `null` where a J or a gain belongs reads as the +inf or NaN it was written from (see
/// `serde_float`). Anything else names the file, the line and what is wrong.
pub fn parse_results(text: &str, path: &Path) -> Result<StudyOutput> {
    #[derive(Deserialize)]
    struct Schema {
        schema: Option<serde_json::Value>,
    }
    let parse_error = |e: serde_json::Error| Error::Parse {
        path: path.to_path_buf(),
        line: e.line().max(1),
        message: if e.is_syntax() || e.is_eof() {
            format!("not valid JSON: {e}")
        } else {
            format!(
                "not the results of a suspgpu {} study (schema {SCHEMA}): {e}",
                env!("CARGO_PKG_VERSION")
            )
        },
    };
    let schema = serde_json::from_str::<Schema>(text)
        .map_err(parse_error)?
        .schema;
    match schema.as_ref().map(|s| s.as_u64()) {
        Some(Some(SCHEMA)) => serde_json::from_str(text).map_err(parse_error),
        None => {
            let mut value = serde_json::from_str(text).map_err(parse_error)?;
            default_new_genes(&mut value);
            serde_json::from_value(value).map_err(parse_error)
        }
        _ => Err(Error::invalid(
            "results.json schema",
            crate::error::echo(&schema.map_or(String::new(), |s| s.to_string())),
            &format!(
                "this suspgpu {} reads schema 1 (no schema named) and {SCHEMA}: plot it with the suspgpu that wrote it",
                env!("CARGO_PKG_VERSION")
            ),
        )),
    }
}

/// Gives every design in a schema-1 `value` (an object with `ks`, `damping` and
/// `damper_scale`) the default of each gene it lacks.
fn default_new_genes(value: &mut serde_json::Value) {
    match value {
        serde_json::Value::Object(map) => {
            if ["ks", "damping", "damper_scale"]
                .iter()
                .all(|k| map.contains_key(*k))
            {
                if let Ok(serde_json::Value::Object(defaults)) =
                    serde_json::to_value(crate::model::Design::default())
                {
                    for (k, v) in defaults {
                        map.entry(k).or_insert(v);
                    }
                }
            }
            map.values_mut().for_each(default_new_genes);
        }
        serde_json::Value::Array(items) => items.iter_mut().for_each(default_new_genes),
        _ => {}
    }
}
