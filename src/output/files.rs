//! The study's files: results.json, results.csv, schedule.csv, history.csv. Each is written to a
//! temporary file beside its target and renamed into place, so an interrupted run never leaves
//! a half-written file.

use crate::config::Config;
use crate::error::{Error, Result};
use crate::study::run::ModelRun;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Everything a study produced; results.json is this, serialised.
#[derive(Debug, Serialize, Deserialize)]
pub struct StudyOutput {
    pub tool: String,
    pub version: String,
    pub backend: String,
    pub adapter: String,
    /// Why this backend (the selection line).
    pub backend_reason: String,
    /// Realisations every candidate drove on.
    pub realisations: usize,
    /// The MR damper's static preload k1 x0, N: balanced at equilibrium, so it does not enter
    /// the dynamics (MODEL.md §2); reported so that the damper can be checked.
    #[serde(default)]
    pub damper_static_preload: Option<f64>,
    pub config: Config,
    pub wall_s: f64,
    pub runs: Vec<ModelRun>,
    /// Statements the run makes about its own results (resolution of the schedule).
    pub notes: Vec<String>,
}

/// Writes `contents` to `path` atomically.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<()> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, contents).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// A new folder under ./suspgpu-out/ named after the start time (unix seconds).
pub fn default_out_dir() -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let base = PathBuf::from("suspgpu-out");
    (0..)
        .map(|i| {
            base.join(if i == 0 {
                format!("run-{secs}")
            } else {
                format!("run-{secs}-{i}")
            })
        })
        .find(|p| !p.exists())
        .expect("an unused folder name")
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

/// One row per model × objective × speed.
pub fn results_csv(out: &StudyOutput) -> String {
    let mut s = String::from(
        "model,objective,speed,ks_opt,J_opt,J1_opt,J2_opt,ks_classic,J_classic,J1_classic,J2_classic,improvement_pct,improvement_stderr_pct,ks_ci_low,ks_ci_high,J_stderr,c_opt,damper_scale_opt,travel_rms_opt,lift_off_fraction_opt,resolved,evaluations,method\n",
    );
    for run in &out.runs {
        for p in &run.speeds {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                run.model.name(),
                run.objective,
                p.speed,
                p.optimum.ks,
                p.opt.j,
                p.opt.j1,
                p.opt.j2,
                p.ks_classic,
                p.classic.j,
                p.classic.j1,
                p.classic.j2,
                p.improvement_pct,
                opt(p.improvement_stderr_pct),
                opt(p.ks_ci.map(|c| c[0])),
                opt(p.ks_ci.map(|c| c[1])),
                p.opt.j_stderr,
                p.optimum.damping,
                p.optimum.damper_scale,
                p.opt.travel_rms,
                p.opt.lift_off_fraction,
                p.resolved.map_or(String::new(), |r| r.to_string()),
                p.evaluations,
                run.method,
            );
        }
    }
    s
}

/// Speed → optimal parameters: the table a variable-stiffness controller loads.
pub fn schedule_csv(out: &StudyOutput) -> String {
    let mut s = String::from("model,objective,speed_m_s");
    let genes: Vec<String> = out
        .runs
        .iter()
        .flat_map(|r| r.genes.iter().map(|g| g.name.clone()))
        .fold(Vec::new(), |mut acc, g| {
            if !acc.contains(&g) {
                acc.push(g);
            }
            acc
        });
    for g in &genes {
        let unit = match g.as_str() {
            "ks" => "ks_n_per_m",
            "c" => "c_ns_per_m",
            _ => "damper_scale",
        };
        s.push(',');
        s.push_str(unit);
    }
    s.push('\n');
    for run in &out.runs {
        for p in &run.speeds {
            let _ = write!(s, "{},{},{}", run.model.name(), run.objective, p.speed);
            for g in &genes {
                let v = crate::study::run::gene_value(&p.optimum, g);
                let _ = write!(s, ",{v}");
            }
            s.push('\n');
        }
    }
    s
}

/// Best and mean J per generation and speed.
pub fn history_csv(out: &StudyOutput) -> String {
    let mut s = String::from("model,objective,speed,generation,best_J,mean_J,evaluations\n");
    for run in &out.runs {
        for p in &run.speeds {
            for h in &p.history {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{}",
                    run.model.name(),
                    run.objective,
                    p.speed,
                    h.generation,
                    h.best,
                    h.mean,
                    h.evaluations
                );
            }
        }
    }
    s
}

/// Writes the four files into `dir` (created if needed); returns their paths.
pub fn write_study(dir: &Path, out: &StudyOutput) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let json = serde_json::to_string_pretty(out).expect("study output serialises");
    let files = [
        ("results.json", json),
        ("results.csv", results_csv(out)),
        ("schedule.csv", schedule_csv(out)),
        ("history.csv", history_csv(out)),
    ];
    files
        .iter()
        .map(|(name, text)| {
            let path = dir.join(name);
            write_atomic(&path, text.as_bytes())?;
            Ok(path)
        })
        .collect()
}
