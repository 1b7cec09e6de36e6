//! `suspgpu plot DIR`: redraws the figures and report.html of a study folder from its
//! results.json, without running anything.

use crate::error::{Error, Result};
use crate::output::files::StudyOutput;
use crate::output::report::write_figures_and_report;
use clap::Args;
use serde_json::Value;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Args)]
pub struct PlotArgs {
    /// Study folder (what `suspgpu run --out DIR` wrote); its results.json is read and the
    /// figures and report.html are written beside it.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// Fields that hold +inf (J of a design whose every realisation failed, the GA's best or mean
/// of a generation with no finite cost) or NaN (the gain against such a classic value):
/// serde_json writes both as null.
const MAY_BE_INF: &[&str] = &["J", "J1", "J2", "best", "mean"];
const MAY_BE_NAN: &[&str] = &["improvement_pct"];

/// Stands in for a null in those fields while the JSON is typed.
const SENTINEL: f64 = f64::MAX;

fn replace_nulls(v: &mut Value) {
    match v {
        Value::Object(map) => {
            for (k, x) in map.iter_mut() {
                if x.is_null()
                    && (MAY_BE_INF.contains(&k.as_str()) || MAY_BE_NAN.contains(&k.as_str()))
                {
                    *x = Value::from(SENTINEL);
                } else {
                    replace_nulls(x);
                }
            }
        }
        Value::Array(items) => items.iter_mut().for_each(replace_nulls),
        _ => {}
    }
}

fn restore(x: &mut f64, to: f64) {
    if *x == SENTINEL {
        *x = to;
    }
}

/// Reads a study's results.json. A null where a number belongs is taken as what serde_json
/// wrote it from: +inf in J, J1, J2 and the generation's best/mean, NaN in improvement_pct.
/// Anything else that does not match names the file, the line and what is wrong.
pub fn read_results(path: &Path) -> Result<StudyOutput> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let typed_err = match serde_json::from_str::<StudyOutput>(&text) {
        Ok(out) => return Ok(out),
        Err(e) => e,
    };
    let parse = |line: usize, message: String| Error::Parse {
        path: path.to_path_buf(),
        line: line.max(1),
        message,
    };
    let mut value: Value =
        serde_json::from_str(&text).map_err(|e| parse(e.line(), format!("not valid JSON: {e}")))?;
    replace_nulls(&mut value);
    let mut out: StudyOutput = serde_json::from_value(value).map_err(|_| {
        parse(
            typed_err.line(),
            format!(
                "not the results of a suspgpu {} study: {typed_err}",
                env!("CARGO_PKG_VERSION")
            ),
        )
    })?;
    for r in &mut out.runs {
        for s in &mut r.speeds {
            for sum in [&mut s.opt, &mut s.classic] {
                restore(&mut sum.j, f64::INFINITY);
                restore(&mut sum.j1, f64::INFINITY);
                restore(&mut sum.j2, f64::INFINITY);
            }
            restore(&mut s.improvement_pct, f64::NAN);
            for h in &mut s.history {
                restore(&mut h.best, f64::INFINITY);
                restore(&mut h.mean, f64::INFINITY);
            }
        }
    }
    Ok(out)
}

pub fn run(a: PlotArgs) -> Result<()> {
    let out = read_results(&a.dir.join("results.json"))?;
    let written = write_figures_and_report(&a.dir, &out)?;
    for s in &written.skipped {
        eprintln!("note: {s}");
    }
    println!(
        "wrote {}",
        written
            .files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
