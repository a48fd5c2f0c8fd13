//! The `rewardbias` binary: a thin shell over the library.

use std::process::ExitCode;

fn main() -> ExitCode {
    match rewardbias::cli::run(std::env::args_os()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let msg = e.to_string();
            if !msg.is_empty() {
                eprintln!("error: {msg}");
            }
            ExitCode::from(e.exit_code())
        }
    }
}
