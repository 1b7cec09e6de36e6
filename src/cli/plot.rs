//! `suspgpu plot DIR`: redraws the figures and report.html of a study folder from its
//! results.json, without running anything.

use crate::error::Result;
use crate::output::files::{parse_results, StudyOutput};
use crate::output::folder::RunFolder;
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

/// Reads a study's results.json, of this schema or the previous one (see `parse_results`).
pub fn read_results(path: &Path) -> Result<StudyOutput> {
    let text = crate::error::read_bounded(path, crate::error::MAX_TABLE_INPUT_BYTES)?;
    parse_results(&text, path)
}

/// Locks the folder before it reads results.json, and stages the figures and report, renamed
/// into place as a set: never figures of one run beside another's results.
pub fn run(a: PlotArgs) -> Result<()> {
    let folder = RunFolder::redraw(&a.dir)?;
    let out = read_results(&a.dir.join("results.json"))?;
    let written = write_figures_and_report(folder.staging(), &out)?;
    for s in &written.skipped {
        eprintln!("note: {s}");
    }
    println!(
        "wrote {}",
        folder
            .commit()?
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
