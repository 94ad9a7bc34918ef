//! The `ngdctl` binary: parses the command line, runs the command and exits with the
//! documented code (README, "Exit codes"; `ngdctl::Error::exit_code`).

use std::process::ExitCode;

fn main() -> ExitCode {
    // Every documented code is in 0..=10, so the conversion never saturates.
    ExitCode::from(u8::try_from(ngdctl::cli::main()).unwrap_or(u8::MAX))
}
