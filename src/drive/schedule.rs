//! The stiffness schedule a study wrote (schedule.csv): k_s against speed for one model and
//! objective, read back and interpolated.

use crate::error::{num, parse_error, read_bounded, Error, Result, MAX_SMALL_INPUT_BYTES};
use crate::model::{ControlLaw, Model, Objective, Parameter};
use serde::Deserialize;
use std::path::Path;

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

impl Schedule {
    /// The rows of `model` (default: the first row's model) for the first objective that model
    /// has in the file.
    pub fn read(path: &Path, model: Option<Model>) -> Result<Self> {
        let text = read_bounded(path, MAX_SMALL_INPUT_BYTES)?;
        let parse = |line: usize, message: String| parse_error(path, line, message);
        let mut reader = csv::Reader::from_reader(text.as_bytes());
        let headers = reader
            .headers()
            .map_err(|e| parse(1, format!("no header: {e}")))?
            .clone();
        let unused_columns = [Parameter::Damping, Parameter::DamperScale]
            .iter()
            .map(|p| p.column().to_string())
            .filter(|c| headers.iter().any(|h| h == c))
            .collect();
        let mut rows: Vec<(usize, ScheduleRow)> = Vec::new();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(1, |p| p.line() as usize);
                parse(line, format!("unreadable row: {e}"))
            })?;
            let line = record.position().map_or(1, |p| p.line() as usize);
            let row: ScheduleRow = record.deserialize(Some(&headers)).map_err(|e| {
                parse(
                    line,
                    format!("expected a schedule row model,objective,speed_m_s,ks_n_per_m: {e}"),
                )
            })?;
            let positive = |x: f64| x.is_finite() && x > 0.0;
            if !(positive(row.speed_m_s) && positive(row.ks_n_per_m)) {
                return Err(parse(
                    line,
                    format!(
                        "speed {} m/s, k_s {} N/m: both must be finite and > 0",
                        num(row.speed_m_s),
                        num(row.ks_n_per_m)
                    ),
                ));
            }
            rows.push((line, row));
        }
        let Some((_, first)) = rows.first() else {
            return Err(parse(1, "no rows: the schedule is empty".into()));
        };
        let model = model.unwrap_or(first.model);
        let Some(objective) = rows
            .iter()
            .find(|(_, r)| r.model == model)
            .map(|(_, r)| r.objective)
        else {
            let mut found: Vec<&str> = rows.iter().map(|(_, r)| r.model.name()).collect();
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
        let mut mine: Vec<(usize, ScheduleRow)> = rows
            .into_iter()
            .filter(|(_, r)| r.model == model && r.objective == objective)
            .collect();
        if let Some(law) = mine.iter().find_map(|(_, r)| r.control) {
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
        mine.sort_by(|(_, a), (_, b)| a.speed_m_s.total_cmp(&b.speed_m_s));
        if let Some(w) = mine
            .windows(2)
            .find(|w| w[0].1.speed_m_s == w[1].1.speed_m_s)
        {
            return Err(parse(
                w[1].0,
                format!(
                    "a second row of {} {} at {} m/s (line {}): one k_s per speed",
                    model.name(),
                    objective.name(),
                    num(w[0].1.speed_m_s),
                    w[0].0
                ),
            ));
        }
        Ok(Schedule {
            model,
            objective,
            speeds: mine.iter().map(|(_, r)| r.speed_m_s).collect(),
            ks: mine.iter().map(|(_, r)| r.ks_n_per_m).collect(),
            unused_columns,
        })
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
