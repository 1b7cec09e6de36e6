//! `suspgpu plot DIR`: redraws the figures and report.html of a study folder from its
//! results.json, without running anything.

use crate::error::{Error, Result};
use crate::output::files::StudyOutput;
use crate::output::report::write_figures_and_report;
use clap::Args;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Args)]
pub struct PlotArgs {
    /// Study folder (what `suspgpu run --out DIR` wrote); its results.json is read and the
    /// figures and report.html are written beside it.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
}

/// Reads a study's results.json (a `null` where a J or a gain belongs reads as the +inf or
/// NaN it was written from: see `serde_float`); anything that does not match names the file,
/// the line and what is wrong.
pub fn read_results(path: &Path) -> Result<StudyOutput> {
    let text = crate::error::read_text(path)?;
    serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        line: e.line().max(1),
        message: if e.is_syntax() || e.is_eof() {
            format!("not valid JSON: {e}")
        } else {
            format!(
                "not the results of a suspgpu {} study: {e}",
                env!("CARGO_PKG_VERSION")
            )
        },
    })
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
