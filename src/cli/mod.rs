//! The command line: flags parsed by clap, resolved into a validated configuration, handed to
//! the library. Thin by design.

pub mod args;
pub mod bench;
pub mod drive;
pub mod eval;
pub mod merge;
pub mod plot;
pub mod road;
pub mod run;

use crate::error::Result;
use clap::{CommandFactory, Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "suspgpu",
    version,
    about = "Speed-dependent optimisation of quarter-car suspension stiffness and damping on random roads"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Evaluate one design at every speed on given roads.
    #[command(allow_negative_numbers = true)]
    Eval(Box<eval::EvalArgs>),
    /// Optimise the suspension per speed (the study).
    #[command(allow_negative_numbers = true)]
    Run(Box<run::RunArgs>),
    /// List the GPU adapters wgpu sees, with the limits that matter.
    Adapters,
    /// Print the configuration as TOML.
    Config(ConfigArgs),
    /// Measure throughput (trajectory-steps per second) on a standard workload.
    #[command(allow_negative_numbers = true)]
    Bench(bench::BenchArgs),
    /// Redraw the figures and report.html of a study folder from its results.json.
    Plot(plot::PlotArgs),
    /// Export one road realisation at one speed as CSV (t_s,x_m,z_m), with its PSD figure.
    Road(Box<road::RoadArgs>),
    /// Drive a study's stiffness schedule at a changing speed, against the best fixed k_s.
    #[command(allow_negative_numbers = true)]
    Drive(Box<drive::DriveArgs>),
    /// Join the output folders of a study's shards (`run --shard K/N`) into the whole study's.
    Merge(merge::MergeArgs),
    /// Print a shell completion script (e.g. `suspgpu completions bash > ~/.local/share/bash-completion/completions/suspgpu`).
    Completions(CompletionsArgs),
}

#[derive(Debug, clap::Args)]
pub struct CompletionsArgs {
    /// The shell to complete for.
    #[arg(value_enum)]
    pub shell: clap_complete::Shell,
}

#[derive(Debug, clap::Args)]
pub struct ConfigArgs {
    /// Print the defaults, commented (what `--config` accepts).
    #[arg(long)]
    pub default: bool,
}

/// Writes `text` to stdout; a closed pipe (`suspgpu ... | head`) ends the output quietly.
pub fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    match std::io::stdout().lock().write_all(text.as_bytes()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(crate::error::Error::Write {
            path: "<stdout>".into(),
            source: e,
        }),
        _ => Ok(()),
    }
}

/// `line` on stderr unless `quiet`: what runs (the backend, the drive), not what was found,
/// which notes, warnings and errors say whatever `quiet` is.
pub fn tell(quiet: bool, line: &str) {
    if !quiet {
        eprintln!("{line}");
    }
}

/// Parses the command line (exit 2 with clap's message on bad flags) and runs the command.
pub fn main() -> Result<()> {
    use clap::FromArgMatches;
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let Some(("run", run)) = matches.subcommand() {
        run::check_resume_flags(run)?;
    }
    crate::signal::register()?;
    self::run(cli)
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Eval(a) => eval::run(*a),
        Command::Run(a) => run::run(*a),
        Command::Adapters => emit(&crate::eval::select::adapter_table(
            &crate::eval::select::list_adapters(),
        )),
        Command::Config(a) => emit(&crate::output::commented_default_config(a.default)),
        Command::Bench(a) => bench::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Road(a) => road::run(*a),
        Command::Drive(a) => drive::run(*a),
        Command::Merge(a) => merge::run(a),
        Command::Completions(a) => {
            let mut text = Vec::new();
            clap_complete::generate(a.shell, &mut Cli::command(), "suspgpu", &mut text);
            emit(&String::from_utf8_lossy(&text))
        }
    }
}
