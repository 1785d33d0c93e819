//! The `gyrofuse` command-line tool; everything lives in `gyrofuse_model::cli`.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = gyrofuse_model::cli::Cli::parse();
    match gyrofuse_model::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gyrofuse: error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}
