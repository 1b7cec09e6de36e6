//! `suspgpu run`: the study.

use super::args::{load_config, BackendArgs, PhysicsArgs};
use crate::config::{Config, Genome, Method, Models, Objectives};
use crate::error::{Error, Result};
use crate::optim::OptimizerKind;
use crate::output::checkpoint::{Checkpoint, Checkpointer};
use crate::output::files::{default_out_dir, write_error, write_study, StudyOutput};
use crate::output::progress::ProgressLine;
use crate::output::table::study_table;
use crate::study::executor::Both;
use crate::study::journal::Journal;
use crate::study::run::run_study;
use clap::Args;
use signal_hook::consts::{SIGINT, SIGTERM};
use std::path::PathBuf;
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;
use std::time::{Instant, SystemTime};

#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    /// Models to optimise.
    #[arg(long = "model", value_enum)]
    pub models: Option<Models>,
    /// Objective: the paper's mixed J, comfort (J1), tyre (J2), all three, or --weights.
    #[arg(long, value_enum)]
    pub objective: Option<Objectives>,
    /// Optimiser (brent: bracketing search, stiffness genome only).
    #[arg(long, value_enum)]
    pub optimizer: Option<OptimizerKind>,
    /// Parameters optimised.
    #[arg(long, value_enum)]
    pub genome: Option<Genome>,
    /// Bounds of k_s, N/m, as MIN:MAX.
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true)]
    pub ks_bounds: Option<String>,
    /// GA population per speed.
    #[arg(long)]
    pub population: Option<usize>,
    /// GA generations.
    #[arg(long)]
    pub generations: Option<usize>,
    /// GA crossover fraction.
    #[arg(long, allow_hyphen_values = true)]
    pub crossover_fraction: Option<f64>,
    /// GA elite count (default ceil(0.05 population)).
    #[arg(long)]
    pub elite_count: Option<usize>,
    /// GA islands per speed.
    #[arg(long)]
    pub islands: Option<usize>,
    /// GA migration fraction.
    #[arg(long, allow_hyphen_values = true)]
    pub migration_fraction: Option<f64>,
    /// GA migration interval, generations.
    #[arg(long)]
    pub migration_interval: Option<usize>,
    /// Stop after this many generations without improvement.
    #[arg(long)]
    pub stall_generations: Option<usize>,
    /// The linear model's evaluation.
    #[arg(long, value_enum)]
    pub linear_method: Option<Method>,
    /// Add realisations in rounds (doubling, earlier roads kept) until the 95 % interval of k_s*
    /// is within ±PCT % of k_s* at every speed, or --max-roads is reached.
    #[arg(long, value_name = "PCT", allow_hyphen_values = true)]
    pub target_ci: Option<f64>,
    /// Most realisations --target-ci may reach.
    #[arg(long, value_name = "N")]
    pub max_roads: Option<usize>,
    /// Continue the interrupted study in DIR from its checkpoint.json (its configuration, its
    /// output folder; no other flag applies).
    #[arg(long, value_name = "DIR", exclusive = true)]
    pub resume: Option<PathBuf>,
    /// Keep the GA's best as it is: no local refinement by Brent's method on the same roads.
    #[arg(long)]
    pub no_polish: bool,
    /// Bootstrap resamples for the confidence interval of the optimum (0: none).
    #[arg(long)]
    pub bootstrap: Option<usize>,
    /// Output folder (default: a new folder under ./suspgpu-out/).
    #[arg(short, long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// No progress on stderr.
    #[arg(short, long)]
    pub quiet: bool,
}

fn set<T>(slot: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *slot = v;
    }
}

/// Parses MIN:MAX.
fn parse_bounds(name: &str, text: &str) -> Result<[f64; 2]> {
    let bad = || Error::invalid(name, text, "use MIN:MAX with finite numbers, MIN < MAX");
    let (a, b) = text.split_once(':').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    crate::model::vehicle::check_bounds(name, a, b)?;
    Ok([a, b])
}

impl RunArgs {
    /// The study's configuration: file, then flags.
    pub fn config(&self) -> Result<Config> {
        let mut cfg = load_config(&self.physics)?;
        if self.physics.weights.is_some() {
            cfg.study.objective = Objectives::Custom;
        }
        if self.physics.seed.is_some() {
            set(&mut cfg.search.seed, self.physics.seed);
        }
        set(&mut cfg.study.models, self.models);
        set(&mut cfg.study.objective, self.objective);
        set(&mut cfg.search.optimizer, self.optimizer);
        set(&mut cfg.search.genome, self.genome);
        if let Some(b) = &self.ks_bounds {
            cfg.search.ks_bounds = parse_bounds("ks bounds", b)?;
        }
        let ga = &mut cfg.search.ga;
        set(&mut ga.population, self.population);
        set(&mut ga.generations, self.generations);
        set(&mut ga.crossover_fraction, self.crossover_fraction);
        if self.elite_count.is_some() {
            ga.elite_count = self.elite_count;
        }
        set(&mut ga.islands, self.islands);
        set(&mut ga.migration_fraction, self.migration_fraction);
        set(&mut ga.migration_interval, self.migration_interval);
        set(&mut ga.stall_generations, self.stall_generations);
        set(&mut cfg.study.linear_method, self.linear_method);
        set(&mut cfg.search.bootstrap, self.bootstrap);
        if self.target_ci.is_some() {
            cfg.study.target_ci = self.target_ci;
        }
        set(&mut cfg.study.max_roads, self.max_roads);
        if self.no_polish {
            cfg.search.polish = false;
        }
        if self.out.is_some() {
            cfg.study.out = self.out.clone();
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

/// SIGINT and SIGTERM set the returned flag to their number: the study stops after the batch
/// in flight, with a checkpoint.
fn stop_on_signals() -> Result<Arc<AtomicUsize>> {
    let flag = Arc::new(AtomicUsize::new(0));
    for signal in [SIGINT, SIGTERM] {
        signal_hook::flag::register_usize(signal, flag.clone(), signal as usize).map_err(
            |source| Error::Io {
                path: "<signal handler>".into(),
                source,
            },
        )?;
    }
    Ok(flag)
}

/// The study to run: a new one from the flags, or the one a checkpoint continues.
fn study(a: &RunArgs, started: SystemTime) -> Result<(PathBuf, Checkpoint)> {
    if let Some(dir) = &a.resume {
        return Ok((dir.clone(), Checkpoint::read(dir)?));
    }
    let cfg = a.config()?;
    let dir = cfg
        .study
        .out
        .clone()
        .unwrap_or_else(|| default_out_dir(started));
    Ok((
        dir,
        Checkpoint {
            tool: "suspgpu".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            command_line: std::env::args().collect(),
            started: humantime::format_rfc3339_seconds(started).to_string(),
            config: cfg,
            journal: Journal::default(),
        },
    ))
}

pub fn run(a: RunArgs) -> Result<()> {
    let start = Instant::now();
    let (dir, checkpoint) = study(&a, SystemTime::now())?;
    let cfg = checkpoint.config.clone();
    let roads = Arc::new(cfg.road.build()?);
    std::fs::create_dir_all(&dir).map_err(write_error(&dir))?;
    let (mut evaluator, reason) = a.backend.open(cfg.integration.precision)?;
    if !a.quiet {
        eprintln!("{reason}");
    }
    let journal = checkpoint.journal.clone();
    let mut progress = ProgressLine::new(a.quiet);
    let mut keeper = Checkpointer::new(
        &dir,
        checkpoint,
        cfg.study.checkpoint_every,
        stop_on_signals()?,
    );
    let result = run_study(
        &cfg,
        roads.clone(),
        evaluator.as_mut(),
        &mut Both(&mut progress, &mut keeper),
        &journal,
    );
    let (runs, partial) = match result {
        Ok(runs) => (runs, None),
        Err(e @ Error::Interrupted { .. }) => (keeper.checkpoint.journal.runs.clone(), Some(e)),
        Err(e) => return Err(e),
    };
    let c = &keeper.checkpoint;
    let mut out = StudyOutput {
        tool: "suspgpu".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        command_line: c.command_line.clone(),
        started: c.started.clone(),
        partial: partial.is_some(),
        backend: evaluator.backend(),
        adapter: evaluator.device(),
        backend_reason: reason,
        realisations: roads.len(),
        damper_static_preload: Some(cfg.damper()?.static_preload()),
        config: cfg.clone(),
        wall_s: 0.0,
        runs,
        notes: Vec::new(),
    };
    out.notes = crate::study::notes(&out.runs, roads.len());
    if partial.is_some() {
        out.notes.insert(0, format!("PARTIAL: the study was interrupted; these are its complete runs; continue with `suspgpu run --resume {}`", dir.display()));
    }
    out.wall_s = start.elapsed().as_secs_f64();
    let mut files = write_study(&dir, &out)?;
    files.extend(crate::output::report::write_figures_and_report(&dir, &out)?.files);
    super::emit(&study_table(&out))?;
    super::emit(&format!(
        "wrote {}\n",
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ))?;
    if let Some(e) = partial {
        eprintln!(
            "interrupted: the checkpoint is in {}; continue with `suspgpu run --resume {}`",
            keeper.path().display(),
            dir.display()
        );
        return Err(e);
    }
    std::fs::remove_file(keeper.path()).map_err(write_error(keeper.path()))
}
