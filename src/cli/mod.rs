//! The command line: flags parsed by clap, resolved into a validated configuration, handed to
//! the library. Thin by design.

pub mod args;
pub mod eval;

use crate::error::Result;
use clap::{Parser, Subcommand};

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
    Eval(eval::EvalArgs),
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Eval(a) => eval::run(a),
    }
}
