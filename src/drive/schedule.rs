//! The stiffness schedule a study wrote (schedule.csv): k_s against speed for one model and
//! objective, read back and interpolated; a half car's gives k_f and k_r, one schedule per axle.

use crate::error::{num, parse_error, read_bounded, Error, Result, MAX_SMALL_INPUT_BYTES};
use crate::model::{ControlLaw, Model, Objective, Parameter};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::path::Path;

/// The quarter car's stiffness column.
pub const QUARTER_CAR_COLUMN: &str = "ks_n_per_m";
/// The half car's stiffness columns, front then rear (`run --vehicle half-car` writes them).
pub const HALF_CAR_COLUMNS: [&str; 2] = ["kf_n_per_m", "kr_n_per_m"];

/// The columns of a half car's schedule.csv that are not genes: the keys, the stiffnesses'
/// intervals and the ride frequencies. Any other column is a gene the drive does not follow.
const HALF_CAR_KNOWN: [&str; 13] = [
    "model",
    "objective",
    "class",
    "control",
    "speed_m_s",
    "kf_n_per_m",
    "kr_n_per_m",
    "kf_ci_low_n_per_m",
    "kf_ci_high_n_per_m",
    "kr_ci_low_n_per_m",
    "kr_ci_high_n_per_m",
    "ride_frequency_front_hz",
    "ride_frequency_rear_hz",
];

/// One row of schedule.csv (the columns `output::files::schedule_csv` writes; a column for a
/// gene the drive does not follow, c or damper_scale, is not read).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct ScheduleRow {
    pub model: Model,
    pub objective: Objective,
    pub speed_m_s: f64,
    pub ks_n_per_m: f64,
    /// The control law of a study under `--control` (empty: the fixed damper).
    #[serde(default)]
    pub control: Option<ControlLaw>,
}

/// One row of a half car's schedule.csv: the columns the drive reads (the other genes, the
/// intervals and the ride frequencies are not read).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub struct HalfCarScheduleRow {
    pub model: Model,
    pub objective: Objective,
    pub speed_m_s: f64,
    pub kf_n_per_m: f64,
    pub kr_n_per_m: f64,
    #[serde(default)]
    pub control: Option<ControlLaw>,
}

/// What the reader needs of a row: its keys and its `N` stiffnesses.
trait Row<const N: usize>: DeserializeOwned + Copy {
    /// The row's columns, for the message of one that does not parse.
    const EXPECTED: &'static str;
    fn model(&self) -> Model;
    fn objective(&self) -> Objective;
    fn speed(&self) -> f64;
    fn control(&self) -> Option<ControlLaw>;
    fn ks(&self) -> [f64; N];
    /// Its speed and stiffnesses as the message of a value that is not finite and > 0 gives
    /// them.
    fn values(&self) -> String;
}

impl Row<1> for ScheduleRow {
    const EXPECTED: &'static str = "model,objective,speed_m_s,ks_n_per_m";
    fn model(&self) -> Model {
        self.model
    }
    fn objective(&self) -> Objective {
        self.objective
    }
    fn speed(&self) -> f64 {
        self.speed_m_s
    }
    fn control(&self) -> Option<ControlLaw> {
        self.control
    }
    fn ks(&self) -> [f64; 1] {
        [self.ks_n_per_m]
    }
    fn values(&self) -> String {
        format!(
            "speed {} m/s, k_s {} N/m: both must be finite and > 0",
            num(self.speed_m_s),
            num(self.ks_n_per_m)
        )
    }
}

impl Row<2> for HalfCarScheduleRow {
    const EXPECTED: &'static str = "model,objective,speed_m_s,kf_n_per_m,kr_n_per_m";
    fn model(&self) -> Model {
        self.model
    }
    fn objective(&self) -> Objective {
        self.objective
    }
    fn speed(&self) -> f64 {
        self.speed_m_s
    }
    fn control(&self) -> Option<ControlLaw> {
        self.control
    }
    fn ks(&self) -> [f64; 2] {
        [self.kf_n_per_m, self.kr_n_per_m]
    }
    fn values(&self) -> String {
        format!(
            "speed {} m/s, k_f {} N/m, k_r {} N/m: each must be finite and > 0",
            num(self.speed_m_s),
            num(self.kf_n_per_m),
            num(self.kr_n_per_m)
        )
    }
}

/// k_s against speed: linear between the rows, clamped at the ends.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    pub model: Model,
    pub objective: Objective,
    /// Speeds, m/s, strictly increasing.
    pub speeds: Vec<f64>,
    /// k_s at each speed, N/m.
    pub ks: Vec<f64>,
    /// The columns of genes the drive keeps at the configuration's value (c, damper_scale).
    pub unused_columns: Vec<String>,
}

/// The rows of one model and objective, sorted by speed, each with its `N` stiffnesses.
struct Rows<const N: usize> {
    model: Model,
    objective: Objective,
    speeds: Vec<f64>,
    ks: Vec<[f64; N]>,
    /// The file's columns.
    headers: Vec<String>,
    /// The columns with a value in a row read.
    filled: Vec<String>,
}

impl Schedule {
    /// The rows of `model` (default: the first row's model) for the first objective that model
    /// has in the file.
    pub fn read(path: &Path, model: Option<Model>) -> Result<Self> {
        let rows = read_rows::<ScheduleRow, 1>(path, model, |headers| {
            let has = |c: &str| headers.iter().any(|h| h == c);
            if !has(QUARTER_CAR_COLUMN) && HALF_CAR_COLUMNS.iter().any(|c| has(c)) {
                return Err(Error::invalid(
                    "schedule",
                    path.display(),
                    &format!(
                        "its columns {} are a half car's (`suspgpu run --vehicle half-car`), and the quarter car reads {QUARTER_CAR_COLUMN}: drive it with --vehicle half-car",
                        HALF_CAR_COLUMNS.join(", ")
                    ),
                ));
            }
            Ok(())
        })?;
        let unused_columns = [Parameter::Damping, Parameter::DamperScale]
            .iter()
            .map(|p| p.column().to_string())
            .filter(|c| rows.headers.iter().any(|h| h == c))
            .collect();
        Ok(Schedule {
            model: rows.model,
            objective: rows.objective,
            speeds: rows.speeds,
            ks: rows.ks.iter().map(|[k]| *k).collect(),
            unused_columns,
        })
    }

    /// A half car's schedule (`kf_n_per_m`, `kr_n_per_m`) as one schedule per axle, front then
    /// rear, over the same speeds: the rows of `model` (default: the first row's) for the first
    /// objective it has. A gene column other than the stiffnesses with a value in those rows is
    /// in `unused_columns` (the drive keeps the configuration's damping).
    pub fn read_axles(path: &Path, model: Option<Model>) -> Result<[Self; 2]> {
        let rows = read_rows::<HalfCarScheduleRow, 2>(path, model, |headers| {
            let has = |c: &str| headers.iter().any(|h| h == c);
            let missing: Vec<&str> = HALF_CAR_COLUMNS.into_iter().filter(|c| !has(c)).collect();
            if missing.is_empty() {
                return Ok(());
            }
            let why = match has(QUARTER_CAR_COLUMN) {
                true => format!(
                    "its column {QUARTER_CAR_COLUMN} is a quarter car's, and the half car reads {}: drive it without --vehicle half-car, or drive a schedule of `suspgpu run --vehicle half-car`",
                    HALF_CAR_COLUMNS.join(" and ")
                ),
                false => format!(
                    "it has no column {}: the half car's drive reads {} (`suspgpu run --vehicle half-car` writes them)",
                    missing.join(", "),
                    HALF_CAR_COLUMNS.join(" and ")
                ),
            };
            Err(Error::invalid("schedule", path.display(), &why))
        })?;
        let unused: Vec<String> = rows
            .filled
            .iter()
            .filter(|c| !HALF_CAR_KNOWN.contains(&c.as_str()))
            .cloned()
            .collect();
        Ok(std::array::from_fn(|axle| Schedule {
            model: rows.model,
            objective: rows.objective,
            speeds: rows.speeds.clone(),
            ks: rows.ks.iter().map(|k| k[axle]).collect(),
            unused_columns: unused.clone(),
        }))
    }

    /// k_s at speed v (m/s), N/m: linear in speed between rows, the end rows' value outside.
    pub fn ks_at(&self, v: f64) -> f64 {
        let last = self.speeds.len() - 1;
        if v <= self.speeds[0] {
            return self.ks[0];
        }
        if v >= self.speeds[last] {
            return self.ks[last];
        }
        let i = self.speeds.partition_point(|&s| s <= v) - 1;
        let f = (v - self.speeds[i]) / (self.speeds[i + 1] - self.speeds[i]);
        self.ks[i] + f * (self.ks[i + 1] - self.ks[i])
    }

    /// Lowest and highest speed of the schedule, m/s.
    pub fn speed_range(&self) -> [f64; 2] {
        [self.speeds[0], self.speeds[self.speeds.len() - 1]]
    }
}

/// The rows of `model` (default: the first row's model) for the first objective that model has
/// in the file at `path`, read as `R`, after `check_header` has seen the header.
fn read_rows<R: Row<N>, const N: usize>(
    path: &Path,
    model: Option<Model>,
    check_header: impl FnOnce(&csv::StringRecord) -> Result<()>,
) -> Result<Rows<N>> {
    let text = read_bounded(path, MAX_SMALL_INPUT_BYTES)?;
    let parse = |line: usize, message: String| parse_error(path, line, message);
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| parse(1, format!("no header: {e}")))?
        .clone();
    check_header(&headers)?;
    let mut rows: Vec<(usize, R, csv::StringRecord)> = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(1, |p| p.line() as usize);
            parse(line, format!("unreadable row: {e}"))
        })?;
        let line = record.position().map_or(1, |p| p.line() as usize);
        let row: R = record.deserialize(Some(&headers)).map_err(|e| {
            parse(
                line,
                format!("expected a schedule row {}: {e}", R::EXPECTED),
            )
        })?;
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !(positive(row.speed()) && row.ks().iter().all(|&k| positive(k))) {
            return Err(parse(line, row.values()));
        }
        rows.push((line, row, record));
    }
    let Some((_, first, _)) = rows.first() else {
        return Err(parse(1, "no rows: the schedule is empty".into()));
    };
    let model = model.unwrap_or(first.model());
    let Some(objective) = rows
        .iter()
        .find(|(_, r, _)| r.model() == model)
        .map(|(_, r, _)| r.objective())
    else {
        let mut found: Vec<&str> = rows.iter().map(|(_, r, _)| r.model().name()).collect();
        found.dedup();
        return Err(Error::invalid(
            "model",
            model.name(),
            &format!(
                "{} has rows of model {} only",
                path.display(),
                found.join(", ")
            ),
        ));
    };
    let mut mine: Vec<(usize, R, csv::StringRecord)> = rows
        .into_iter()
        .filter(|(_, r, _)| r.model() == model && r.objective() == objective)
        .collect();
    if let Some(law) = mine.iter().find_map(|(_, r, _)| r.control()) {
        // Its k_s was optimised for Spencer's damper under that law; the drive runs the
        // fixed damper.
        return Err(Error::invalid(
            "schedule",
            path.display(),
            &format!(
                "its {} rows are of control law {}: the drive follows k_s on the paper's fixed damper only",
                model.name(),
                law.name()
            ),
        ));
    }
    // Stable: of two rows at one speed, the later is named.
    mine.sort_by(|(_, a, _), (_, b, _)| a.speed().total_cmp(&b.speed()));
    if let Some(w) = mine.windows(2).find(|w| w[0].1.speed() == w[1].1.speed()) {
        return Err(parse(
            w[1].0,
            format!(
                "a second row of {} {} at {} m/s (line {}): one k_s per speed",
                model.name(),
                objective.name(),
                num(w[0].1.speed()),
                w[0].0
            ),
        ));
    }
    let filled = (headers.iter().enumerate())
        .filter(|&(i, _)| {
            mine.iter()
                .any(|(_, _, rec)| rec.get(i).is_some_and(|v| !v.trim().is_empty()))
        })
        .map(|(_, h)| h.to_string())
        .collect();
    Ok(Rows {
        model,
        objective,
        headers: headers.iter().map(str::to_string).collect(),
        speeds: mine.iter().map(|(_, r, _)| r.speed()).collect(),
        ks: mine.iter().map(|(_, r, _)| r.ks()).collect(),
        filled,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule() -> Schedule {
        Schedule {
            model: Model::Mr,
            objective: Objective::Mixed,
            speeds: vec![10.0, 20.0, 40.0],
            ks: vec![30_000.0, 20_000.0, 10_000.0],
            unused_columns: Vec::new(),
        }
    }

    #[test]
    fn interpolates_linearly_and_clamps() {
        let s = schedule();
        assert_eq!(s.ks_at(5.0), 30_000.0);
        assert_eq!(s.ks_at(50.0), 10_000.0);
        assert_eq!(s.ks_at(20.0), 20_000.0);
        // A quarter of the way from 20 to 40 m/s.
        let v = 25.0;
        let expected = 20_000.0 + (v - 20.0) / 20.0 * (10_000.0 - 20_000.0);
        assert!((s.ks_at(v) - expected).abs() < 1e-9);
    }

    /// A study under a control law writes its law per row: the drive, which runs the fixed
    /// damper, reads the fixed-damper rows and refuses the law's.
    #[test]
    fn refuses_the_rows_of_a_control_law() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("schedule.csv");
        std::fs::write(
            &path,
            "model,objective,control,speed_m_s,ks_n_per_m,control_gain_v_s_per_m\n\
             linear,mixed,,10.0,30000,\nmr,mixed,skyhook,10.0,32000,\n\
             mr,mixed,hybrid,10.0,31000,2.5\n",
        )
        .unwrap();
        let linear = Schedule::read(&path, Some(Model::Linear)).unwrap();
        assert_eq!(linear.ks, vec![30_000.0]);
        let e = Schedule::read(&path, Some(Model::Mr))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("control law skyhook") && e.contains("fixed damper"),
            "{e}"
        );
    }

    #[test]
    fn reads_the_model_asked_for() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("schedule.csv");
        std::fs::write(
            &path,
            "model,objective,speed_m_s,ks_n_per_m,c_ns_per_m\n\
             linear,mixed,20.0,25000,1000\nlinear,mixed,10.0,30000,1000\n\
             mr,mixed,10.0,32000,1000\nmr,tyre,10.0,15000,1000\n",
        )
        .unwrap();
        let first = Schedule::read(&path, None).unwrap();
        assert_eq!(first.model, Model::Linear);
        assert_eq!(first.speeds, vec![10.0, 20.0]);
        assert_eq!(first.ks, vec![30_000.0, 25_000.0]);
        assert_eq!(first.unused_columns, vec!["c_ns_per_m".to_string()]);
        let mr = Schedule::read(&path, Some(Model::Mr)).unwrap();
        assert_eq!(
            (mr.objective, mr.ks.clone()),
            (Objective::Mixed, vec![32_000.0])
        );
        std::fs::write(
            &path,
            "model,objective,speed_m_s,ks_n_per_m\nlinear,mixed,10,1e4\n",
        )
        .unwrap();
        let e = Schedule::read(&path, Some(Model::Mr))
            .unwrap_err()
            .to_string();
        assert!(e.contains("mr") && e.contains("linear only"), "{e}");
    }
}
