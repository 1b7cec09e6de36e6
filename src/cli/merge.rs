//! `suspgpu merge DIR... -o OUT`: the shards of one study (`run --shard K/N`) joined into the
//! result files, figures and report of the unsharded study.

use super::plot::read_results;
use crate::config::Config;
use crate::error::{Error, Result};
use crate::output::files::{write_study, StudyOutput};
use crate::output::folder::RunFolder;
use crate::output::report::write_figures_and_report;
use crate::output::table::study_table;
use crate::study::merge::{merge_fronts, merge_runs};
use clap::Args;
use std::path::PathBuf;

#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// The shards' output folders (each has a results.json).
    #[arg(value_name = "DIR", required = true)]
    pub shards: Vec<PathBuf>,
    /// The merged study's output folder.
    #[arg(short, long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the results of an earlier run in --out.
    #[arg(long)]
    pub force: bool,
}

/// The study a shard belongs to: its configuration without the shard and the output folder.
fn study_of(config: &Config) -> Config {
    let mut c = config.clone();
    c.study.shard = None;
    c.study.out = None;
    c
}

/// Every shard of one study, once, each complete.
fn check(parts: &[(PathBuf, StudyOutput)]) -> Result<Config> {
    let (first_dir, first) = &parts[0];
    let study = study_of(&first.config);
    let count = first.config.study.shard.map_or(1, |s| s.count);
    let mut seen = vec![false; count];
    for (dir, p) in parts {
        let bad = |why: &str| Error::invalid("shard", dir.display(), why);
        if p.version != first.version || study_of(&p.config) != study {
            return Err(bad(&format!(
                "is not a shard of the study in {}",
                first_dir.display()
            )));
        }
        if p.partial {
            return Err(bad("was interrupted: resume it first (run --resume)"));
        }
        let index = match p.config.study.shard {
            Some(s) if s.count == count => s.index,
            None if count == 1 => 0,
            _ => return Err(bad(&format!("is not one of {count} shards"))),
        };
        if std::mem::replace(&mut seen[index], true) {
            return Err(bad(&format!("repeats shard {index}/{count}")));
        }
    }
    match seen.iter().position(|s| !s) {
        Some(missing) => Err(Error::invalid(
            "shards",
            parts.len(),
            &format!("shard {missing}/{count} is missing"),
        )),
        None => Ok(study),
    }
}

pub fn run(a: MergeArgs) -> Result<()> {
    let parts: Vec<(PathBuf, StudyOutput)> = a
        .shards
        .iter()
        .map(|d| Ok((d.clone(), read_results(&d.join("results.json"))?)))
        .collect::<Result<_>>()?;
    let config = check(&parts)?;
    let runs: Vec<_> = parts.iter().map(|(_, p)| p.runs.clone()).collect();
    let runs = merge_runs(&config, &runs)?;
    let fronts: Vec<_> = parts.iter().map(|(_, p)| p.pareto.clone()).collect();
    let pareto = merge_fronts(&config, &fronts)?;
    // Only a merge that holds up makes or takes the folder.
    let folder = RunFolder::open(&a.out, false, a.force)?;
    // The first shard's header (version, backend, start, realisations) stands for the study.
    let mut out = StudyOutput {
        command_line: std::env::args().collect(),
        config,
        wall_s: parts.iter().map(|(_, p)| p.wall_s).fold(0.0, f64::max),
        pareto,
        notes: Vec::new(),
        runs,
        ..parts[0].1.clone()
    };
    out.notes = crate::study::notes(&out.runs, out.realisations);
    write_study(folder.staging(), &out)?;
    write_figures_and_report(folder.staging(), &out)?;
    let files = folder.commit()?;
    super::emit(&study_table(&out))?;
    super::emit(&format!(
        "merged {} shards into {} ({} files)\n",
        parts.len(),
        a.out.display(),
        files.len()
    ))
}
