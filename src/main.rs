//! `poselab`: the workbench (no subcommand) or a headless subcommand.

use clap::Parser;
use poselab::cli::{self, Cli};

fn main() {
    restore_default_sigpipe();
    let args = Cli::parse();
    let status = match &args.command {
        Some(command) => match cli::run(command) {
            Ok(()) => 0,
            Err(e) => {
                eprintln!("poselab: {}", e.message);
                e.status
            }
        },
        None => open_workbench(args.project),
    };
    std::process::exit(status);
}

#[cfg(feature = "gui")]
fn open_workbench(project: Option<std::path::PathBuf>) -> i32 {
    match poselab::app::run(project) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("poselab: {e:#}");
            1
        }
    }
}

#[cfg(not(feature = "gui"))]
fn open_workbench(_project: Option<std::path::PathBuf>) -> i32 {
    eprintln!("poselab: this build has no workbench (built without the `gui` feature); see --help for the headless subcommands");
    cli::EXIT_BAD_INPUT
}

/// Rust ignores SIGPIPE, so printing into a closed pipe (`| head`) would
/// panic; the default action ends the process quietly, as Unix tools do.
#[cfg(unix)]
fn restore_default_sigpipe() {
    // SAFETY: called once at start-up before any thread exists; setting a
    // signal's disposition to SIG_DFL has no other preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn restore_default_sigpipe() {}
