use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let _runtime_dir = suspgpu::eval::ensure_runtime_dir();
    let cli = suspgpu::cli::Cli::parse();
    match suspgpu::cli::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
