use std::process::ExitCode;

fn main() -> ExitCode {
    let _runtime_dir = suspgpu::eval::ensure_runtime_dir();
    match suspgpu::cli::main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(e.exit_code())
        }
    }
}
