//! The `tempo` command line.

mod cli;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = cli::Cli::parse();
    record_interruptions();
    match cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if e.is::<cli::SimulationFailed>() => {
            std::process::ExitCode::from(cli::SimulationFailed::EXIT_CODE)
        }
        Err(e) => {
            // The whole chain on one line, without a backtrace: these are the user's errors.
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// On SIGINT, SIGTERM or SIGHUP the run in progress writes in its run.json which signal
/// stopped it and how many rows it had finished, then the process exits as the signal would
/// have it (128 + the signal's number). Finished rows are on disk already.
fn record_interruptions() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return; // without the handler a signal still stops the process, unrecorded
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let name = match signal {
                SIGINT => "SIGINT",
                SIGTERM => "SIGTERM",
                _ => "SIGHUP",
            };
            let _no_more_writes = tempo::output::provenance::mark_interrupted(name);
            std::process::exit(128 + signal);
        }
    });
}
