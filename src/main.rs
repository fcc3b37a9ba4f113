//! The `softgrasp` binary: dispatches to the command line (and from there to the workbench).

use std::process::ExitCode;

fn main() -> ExitCode {
    match softgrasp::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
