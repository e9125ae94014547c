//! The command line: argument parsing and dispatch to one file per command. Owns what is
//! printed and the exit code; the work itself lives in the library modules.

/// `println!` that survives a reader who has gone: when stdout is a closed pipe
/// (`pyrolight info … | head -3`) the process ends quietly with exit code 141 (128 + SIGPIPE,
/// what a shell reports for a command ended by a closed pipe) instead of panicking; any other
/// failure to write stdout ends it with the output error code.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        if let Err(e) = writeln!(std::io::stdout().lock(), $($arg)*) {
            $crate::cli::stdout_failed(e);
        }
    }};
}

/// `eprintln!` that never panics: with stderr closed (its reader gone) the message is dropped
/// and the command goes on to its exit code.
macro_rules! err {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

pub mod bake;
mod batch_observer;
pub mod compare;
mod farm_args;
pub mod info;
pub mod light_rig;
mod lights;
pub mod lights_args;
pub mod render;

use clap::{Parser, Subcommand};

pub use batch_observer::ProgressDialect;
pub use farm_args::{run_flags, thread_pool, FarmArgs};

use crate::error::{exit_code, Error};

#[derive(Parser, Debug)]
#[command(name = "pyrolight", version, about = "Renders self-illuminating explosions from OpenVDB caches")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Show the grids of one or more VDB files (one row per grid).
    Info(info::InfoArgs),
    /// Show what a cache turns into: the lights of each hierarchy level.
    Lights(lights_args::LightsArgs),
    /// Render one frame of a scene file to EXR and a PNG preview.
    Render(render::RenderArgs),
    /// Bake the light the smoke scatters into a VDB beside the cache's grids (grid `scatter`),
    /// for another renderer to render as emission.
    Bake(bake::BakeArgs),
    /// Measure EXRs against a reference EXR (relative RMSE of luminance and RGB, metrics.md).
    Compare(compare::CompareArgs),
}

/// Exit code when stdout's reader has gone (a closed pipe).
pub const CLOSED_PIPE: i32 = 141;

/// Ends the process after a failed write to stdout (see `out!`). Output files are complete by
/// the time anything is printed, so there is nothing to clean up.
pub fn stdout_failed(e: std::io::Error) -> ! {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        std::process::exit(CLOSED_PIPE);
    }
    err!("pyrolight: error: cannot write to stdout: {e}");
    std::process::exit(exit_code::OUTPUT);
}

/// Runs the CLI and returns the process exit code.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { exit_code::USAGE } else { exit_code::OK };
            let _ = e.print();
            return code;
        }
    };
    if let Err(e) = crate::output::remove_temporaries_on_signals() {
        err!("pyrolight: warning: {e}");
    }
    let result: Result<(), Error> = match cli.command {
        Command::Info(args) => info::run(&args),
        Command::Lights(args) => lights::run(&args),
        Command::Render(args) => render::run(&args),
        Command::Bake(args) => bake::run(&args),
        Command::Compare(args) => compare::run(&args),
    };
    match result {
        Ok(()) => exit_code::OK,
        Err(e) => {
            err!("pyrolight: error: {e}");
            e.exit_code()
        }
    }
}
