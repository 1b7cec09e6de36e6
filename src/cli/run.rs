//! `suspgpu run`: the study.

use super::args::{d, load_study_config, with_default, BackendArgs, PhysicsArgs};
use crate::config::{name, Config, Genome, Method, Models, Objectives, Shard};
use crate::error::{Error, Result};
use crate::eval::select::{self, Backend};
use crate::eval::Evaluator;
use crate::model::objective::ParetoObjective;
use crate::optim::OptimizerKind;
use crate::output::checkpoint::{Checkpoint, Checkpointer, RunOn};
use crate::output::files::{default_out_dir, write_error, write_study, StudyOutput};
use crate::output::folder::RunFolder;
use crate::output::progress::ProgressLine;
use crate::output::table::study_table;
use crate::study::executor::Both;
use crate::study::journal::Journal;
use crate::study::pareto::summary_lines;
use crate::study::{Outcome, Plan};
use clap::Args;
use std::path::PathBuf;
use std::time::{Instant, SystemTime};

#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub physics: PhysicsArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    #[arg(long = "model", value_enum, help_heading = "Study",
          help = with_default("Models to optimise", name(d().study.models)))]
    pub models: Option<Models>,
    #[arg(long, value_enum, help_heading = "Study",
          help = with_default("Objective: the paper's mixed J, comfort (J1), tyre (J2), all three, or --weights", name(d().study.objective)))]
    pub objective: Option<Objectives>,
    #[arg(long, value_enum, help_heading = "Study",
          help = with_default("Optimiser (brent: stiffness genome only)", name(d().search.optimizer)))]
    pub optimizer: Option<OptimizerKind>,
    #[arg(long, value_enum, help_heading = "Study",
          help = with_default("Parameters optimised", name(d().search.genome)))]
    pub genome: Option<Genome>,
    #[arg(long, value_name = "MIN:MAX", allow_hyphen_values = true, value_parser = ks_bounds,
          help_heading = "Study",
          help = with_default("Bounds of k_s, N/m", format!("{}:{}", d().search.ks_bounds[0], d().search.ks_bounds[1])))]
    pub ks_bounds: Option<[f64; 2]>,
    #[arg(long, value_enum, help_heading = "Study",
          help = with_default("The linear model's evaluation", name(d().study.linear_method)))]
    pub linear_method: Option<Method>,
    #[arg(long, help_heading = "Study",
          help = with_default("Bootstrap resamples for the 95 % interval of k_s* (0: none)", d().search.bootstrap))]
    pub bootstrap: Option<usize>,
    /// Add realisations in rounds (doubling, earlier roads kept) until the 95 % interval of k_s*
    /// is within ±PCT % of k_s* at every speed, or --max-roads is reached.
    #[arg(
        long,
        value_name = "PCT",
        allow_hyphen_values = true,
        help_heading = "Study"
    )]
    pub target_ci: Option<f64>,
    #[arg(long, value_name = "N", help_heading = "Study",
          help = with_default("Most realisations --target-ci may reach", d().study.max_roads))]
    pub max_roads: Option<usize>,
    #[arg(long, help_heading = "Genetic algorithm",
          help = with_default("Individuals per speed", d().search.ga.population))]
    pub population: Option<usize>,
    #[arg(long, help_heading = "Genetic algorithm",
          help = with_default("Generations after the initial population", d().search.ga.generations))]
    pub generations: Option<usize>,
    #[arg(long, allow_hyphen_values = true, help_heading = "Genetic algorithm",
          help = with_default("Share of the offspring made by crossover", d().search.ga.crossover_fraction))]
    pub crossover_fraction: Option<f64>,
    /// Individuals carried over unchanged [default: ceil(5 % of the population)].
    #[arg(long, help_heading = "Genetic algorithm")]
    pub elite_count: Option<usize>,
    #[arg(long, help_heading = "Genetic algorithm",
          help = with_default("Islands per speed", d().search.ga.islands))]
    pub islands: Option<usize>,
    #[arg(long, allow_hyphen_values = true, help_heading = "Genetic algorithm",
          help = with_default("Share of an island that migrates", d().search.ga.migration_fraction))]
    pub migration_fraction: Option<f64>,
    #[arg(long, help_heading = "Genetic algorithm",
          help = with_default("Generations between migrations", d().search.ga.migration_interval))]
    pub migration_interval: Option<usize>,
    #[arg(long, help_heading = "Genetic algorithm",
          help = with_default("Stop after this many generations without improvement", d().search.ga.stall_generations))]
    pub stall_generations: Option<usize>,
    /// The two objectives of the Pareto fronts (`--objective pareto`) [default: J1,J2].
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        num_args = 1,
        value_name = "A,B",
        help_heading = "Study"
    )]
    pub pareto_objectives: Option<Vec<ParetoObjective>>,
    /// Largest RMS suspension travel of an optimum, m.
    #[arg(
        long,
        value_name = "M",
        allow_hyphen_values = true,
        help_heading = "Constraints"
    )]
    pub max_travel_rms: Option<f64>,
    /// Largest peak suspension travel (rattle space) of an optimum, m (frequency domain: 3 × the
    /// RMS travel, the Gaussian level |x| exceeds 0.27 % of the time).
    #[arg(
        long,
        value_name = "M",
        allow_hyphen_values = true,
        help_heading = "Constraints"
    )]
    pub max_travel_peak: Option<f64>,
    /// Largest fraction of time the dynamic tyre load may exceed the static wheel load, in (0, 1].
    #[arg(
        long,
        value_name = "F",
        allow_hyphen_values = true,
        help_heading = "Constraints"
    )]
    pub max_lift_off: Option<f64>,
    /// Keep the GA's best as it is: no local refinement by Brent's method on the same roads.
    #[arg(long, help_heading = "Genetic algorithm")]
    pub no_polish: bool,
    /// Continue the interrupted study in DIR from its checkpoint.json: its configuration, its
    /// output folder, and the backend and adapter it ran on (or --backend/--adapter, which may
    /// change the last bits); no other flag applies.
    #[arg(long, value_name = "DIR", help_heading = "Output")]
    pub resume: Option<PathBuf>,
    /// Output folder [default: a new folder suspgpu-out/run-<UTC time>].
    #[arg(short, long, value_name = "DIR", help_heading = "Output")]
    pub out: Option<PathBuf>,
    /// Replace the results of an earlier run in --out.
    #[arg(long, help_heading = "Output")]
    pub force: bool,
    /// Run shard K of N (0 <= K < N) of the study's units (model × objective × speed);
    /// `--shard` alone takes K and N from SLURM_ARRAY_TASK_ID/_MIN/_COUNT, or from
    /// JOB_COMPLETION_INDEX with --shards N (Kubernetes Indexed Jobs). `suspgpu merge` joins them.
    #[arg(long, value_name = "K/N", num_args = 0..=1, default_missing_value = "env", help_heading = "Cluster")]
    pub shard: Option<String>,
    /// The number of shards for --shard with JOB_COMPLETION_INDEX.
    #[arg(long, value_name = "N", help_heading = "Cluster")]
    pub shards: Option<usize>,
    /// No progress or backend line on stderr (notes, warnings and errors stay).
    #[arg(short, long, help_heading = "Output")]
    pub quiet: bool,
}

/// The defaults the help shows: the configuration's own.
fn set<T>(slot: &mut T, v: Option<T>) {
    if let Some(v) = v {
        *slot = v;
    }
}

/// `--shard K/N`, or (`env`) K and N from Slurm's array variables or a Kubernetes Indexed
/// Job's index with `--shards N`.
fn shard(text: &str, shards: Option<usize>) -> Result<Shard> {
    if text != "env" {
        return Shard::parse(text);
    }
    let var = |name: &str| -> Result<Option<usize>> {
        match std::env::var(name) {
            Err(_) => Ok(None),
            Ok(v) => v
                .trim()
                .parse()
                .map(Some)
                .map_err(|_| Error::invalid(name, &v, "must be a whole number")),
        }
    };
    match (var("SLURM_ARRAY_TASK_ID")?, var("JOB_COMPLETION_INDEX")?) {
        (Some(id), _) => {
            let min = var("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let count = var("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                Error::invalid(
                    "SLURM_ARRAY_TASK_COUNT",
                    "(unset)",
                    "is needed with SLURM_ARRAY_TASK_ID",
                )
            })?;
            Shard::new(id.saturating_sub(min), count)
        }
        (None, Some(index)) => Shard::new(
            index,
            shards.ok_or_else(|| {
                Error::invalid(
                    "shards",
                    "(none)",
                    "give --shards N with JOB_COMPLETION_INDEX",
                )
            })?,
        ),
        (None, None) => Err(Error::invalid(
            "shard",
            "(from the environment)",
            "needs SLURM_ARRAY_TASK_ID (an array job) or JOB_COMPLETION_INDEX, or give --shard K/N",
        )),
    }
}

/// `--shards N` counts the shards of `--shard` alone (from JOB_COMPLETION_INDEX): anywhere
/// else it does nothing.
fn check_shards(shard: Option<&str>, shards: Option<usize>) -> Result<()> {
    let why = match (shard, shards) {
        (Some("env"), _) | (_, None) => return Ok(()),
        (None, Some(_)) => "counts the shards of --shard (from JOB_COMPLETION_INDEX): give --shard with it, or drop it",
        (Some(_), Some(_)) => "counts the shards of --shard alone (from JOB_COMPLETION_INDEX); --shard K/N gives its own count: drop --shards",
    };
    Err(Error::invalid("shards", shards.unwrap_or(0), why))
}

/// `--ks-bounds MIN:MAX`.
pub(crate) fn ks_bounds(text: &str) -> std::result::Result<[f64; 2], String> {
    let bad = || "use MIN:MAX in N/m with finite numbers, MIN < MAX".to_string();
    let (a, b) = text.split_once(':').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    crate::model::vehicle::check_bounds("ks bounds", a, b).map_err(|e| e.to_string())?;
    Ok([a, b])
}

impl RunArgs {
    /// The study's configuration: file, then flags.
    pub fn config(&self) -> Result<Config> {
        let mut cfg = load_study_config(&self.physics)?;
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
        set(&mut cfg.search.ks_bounds, self.ks_bounds);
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
        check_shards(self.shard.as_deref(), self.shards)?;
        if let Some(text) = &self.shard {
            cfg.study.shard = Some(shard(text, self.shards)?);
        }
        if self.target_ci.is_some() {
            cfg.study.target_ci = self.target_ci;
        }
        set(&mut cfg.study.max_roads, self.max_roads);
        if let Some(list) = &self.pareto_objectives {
            cfg.study.pareto_objectives = <[ParetoObjective; 2]>::try_from(list.as_slice())
                .map_err(|_| {
                    Error::invalid(
                        "pareto-objectives",
                        list.iter().map(|o| o.name()).collect::<Vec<_>>().join(","),
                        "give two objectives, e.g. J1,J2",
                    )
                })?;
        }
        let limits = &mut cfg.constraints;
        for (slot, flag) in [
            (&mut limits.max_travel_rms, self.max_travel_rms),
            (&mut limits.max_travel_peak, self.max_travel_peak),
            (&mut limits.max_lift_off, self.max_lift_off),
        ] {
            if flag.is_some() {
                *slot = flag;
            }
        }
        if self.no_polish {
            cfg.search.polish = false;
        }
        if self.out.is_some() {
            cfg.study.out = self.out.clone();
        }
        cfg.refuse_unused_in_study(&self.given())?;
        Ok(cfg)
    }

    /// The flags given that only some studies use, as [`Config::refuse_unused_in_study`]
    /// names them.
    fn given(&self) -> Vec<&'static str> {
        [
            ("weights", self.physics.weights.is_some()),
            ("control", self.physics.control.is_some()),
            ("c", self.physics.damping.is_some()),
            ("max-roads", self.max_roads.is_some()),
            ("pareto-objectives", self.pareto_objectives.is_some()),
            ("linear-method", self.linear_method.is_some()),
            ("no-polish", self.no_polish),
        ]
        .into_iter()
        .filter_map(|(flag, given)| given.then_some(flag))
        .collect()
    }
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
            backend: None,
        },
    ))
}

/// The flags that apply beside `--resume`: which backend continues, and the progress.
const WITH_RESUME: [&str; 4] = ["resume", "backend", "adapter", "quiet"];

/// Refuses, beside `--resume`, a flag that would change the study (its checkpoint's
/// configuration is the one that runs).
pub fn check_resume_flags(matches: &clap::ArgMatches) -> Result<()> {
    if !matches.contains_id("resume") {
        return Ok(());
    }
    let run = <RunArgs as clap::Args>::augment_args(clap::Command::new("run"));
    let given = run
        .get_arguments()
        .map(|a| a.get_id().as_str())
        .find(|&id| {
            !WITH_RESUME.contains(&id)
                && matches.value_source(id) == Some(clap::parser::ValueSource::CommandLine)
        });
    match given {
        Some(id) => Err(Error::invalid(
            &id.replace('_', "-"),
            "(given with --resume)",
            "a resumed study runs its checkpoint's configuration: beside --resume only --backend, --adapter and --quiet apply",
        )),
        None => Ok(()),
    }
}

/// The evaluator: the flags' backend for a new study; for a resumed one the backend and adapter
/// its checkpoint names, or, with `--backend`, the one asked for, with a note that the bits may
/// differ from an uninterrupted run.
fn evaluator(a: &RunArgs, checkpoint: &mut Checkpoint) -> Result<(Box<dyn Evaluator>, String)> {
    let precision = checkpoint.config.integration.precision;
    let Some(ran) = checkpoint.backend.clone().filter(|_| a.resume.is_some()) else {
        let (evaluator, reason) = a.backend.open(precision)?;
        checkpoint.backend = Some(RunOn::of(evaluator.as_ref()));
        return Ok((evaluator, reason));
    };
    if a.backend.backend.is_some() || a.backend.adapter.is_some() {
        let (evaluator, reason) = a.backend.open(precision)?;
        let now = RunOn::of(evaluator.as_ref());
        if now != ran {
            eprintln!(
                "note: the study started on {}; it continues on {}: its results may differ in the last bits from an uninterrupted run's",
                ran.device, now.device
            );
        }
        return Ok((evaluator, reason));
    }
    let filter = (ran.backend == Backend::Gpu).then(|| ran.adapter_name());
    select::open(ran.backend, filter, precision)
        .map(|(evaluator, reason)| (evaluator, format!("{reason} (as the checkpoint ran)")))
        .map_err(|e| {
            Error::invalid(
                "resume",
                &ran.device,
                &format!(
                    "is the backend this study ran on, and it cannot open here ({e}): resume where it is, or give --backend (cpu, or gpu with --adapter) to continue elsewhere; the results may then differ in the last bits"
                ),
            )
        })
}

pub fn run(a: RunArgs) -> Result<()> {
    let start = Instant::now();
    let (dir, mut checkpoint) = study(&a, SystemTime::now())?;
    // A resume takes its folder at once (another process may hold it); a new study is checked
    // before it makes one.
    let resumed = a
        .resume
        .is_some()
        .then(|| RunFolder::open(&dir, true, a.force))
        .transpose()?;
    let plan = crate::study::plan(&checkpoint.config)?;
    let folder = match resumed {
        Some(folder) => folder,
        None => RunFolder::open(&dir, false, a.force)?,
    };
    let (mut evaluator, reason) = evaluator(&a, &mut checkpoint)?;
    super::tell(a.quiet, &reason);
    let journal = checkpoint.journal.clone();
    let mut progress = ProgressLine::new(a.quiet);
    let every = plan.config.study.checkpoint_every;
    let mut keeper = Checkpointer::new(&dir, checkpoint, every);
    let observer = &mut Both(&mut progress, &mut keeper);
    let outcome = crate::study::run(&plan, evaluator.as_mut(), observer, &journal)?;
    let interrupted = outcome.interrupted;
    if interrupted.is_some() {
        keeper.save()?;
    }
    let out = study_output(
        &plan,
        outcome,
        &keeper.checkpoint,
        evaluator.as_ref(),
        reason,
        &dir,
        start,
    )?;
    for line in crate::study::infeasible_notes(&out.runs) {
        eprintln!("warning: {line}");
    }
    write_study(folder.staging(), &out)?;
    let written = crate::output::report::write_figures_and_report(folder.staging(), &out)?;
    for s in &written.skipped {
        eprintln!("note: {s}");
    }
    let files = folder.commit()?;
    super::emit(&study_table(&out))?;
    for line in summary_lines(&out.pareto) {
        super::emit(&format!("pareto: {line}\n"))?;
    }
    super::emit(&format!(
        "wrote {}\n",
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ))?;
    if let Some(signal) = interrupted {
        eprintln!(
            "interrupted: the checkpoint is in {}; continue with `suspgpu run --resume {}`",
            keeper.path().display(),
            dir.display()
        );
        return Err(Error::Interrupted { signal });
    }
    std::fs::remove_file(keeper.path()).map_err(write_error(keeper.path()))
}

/// results.json of `outcome`: what ran, on what, and what it found.
fn study_output(
    plan: &Plan,
    outcome: Outcome,
    checkpoint: &Checkpoint,
    evaluator: &dyn Evaluator,
    backend_reason: String,
    dir: &std::path::Path,
    start: Instant,
) -> Result<StudyOutput> {
    let mut notes = outcome.notes;
    if outcome.interrupted.is_some() {
        notes.insert(0, format!("PARTIAL: the study was interrupted; these are its complete runs and fronts; continue with `suspgpu run --resume {}`", dir.display()));
    }
    Ok(StudyOutput {
        tool: "suspgpu".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        command_line: checkpoint.command_line.clone(),
        started: checkpoint.started.clone(),
        partial: outcome.interrupted.is_some(),
        backend: evaluator.backend(),
        adapter: evaluator.device(),
        backend_reason,
        realisations: plan.roads.len(),
        damper_static_preload: Some(plan.baseline.mr_damper()?.static_preload()),
        config: plan.config.clone(),
        wall_s: start.elapsed().as_secs_f64(),
        runs: outcome.runs,
        pareto: outcome.fronts,
        laws: outcome.laws,
        notes,
    })
}
