//! `undulate`: the command-line interface. A thin layer: each subcommand parses its arguments,
//! calls the library and writes files.

pub mod cmd;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Simulate the minimal reaction-diffusion CPG model of C. elegans undulation: a head oscillator
/// of two mutually inhibiting FitzHugh-Nagumo neurons driving a descending chain of dorsal/ventral
/// excitable pairs through rectified gap junctions.
#[derive(Parser, Debug)]
#[command(name = "undulate", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Solve a model and write its trajectory (CSV or NPZ) and run.json.
    Simulate(cmd::simulate::Args),
    /// Show or check model files.
    #[command(subcommand)]
    Model(cmd::model::ModelCommand),
    /// Render the dashboard, the phase-plane figure and the moving worm (GIF, MP4 with ffmpeg).
    Render(cmd::render::Args),
    /// Export a simulation for other tools (WCON, XPPAUT).
    #[command(subcommand)]
    Export(cmd::export::ExportCommand),
    /// Read WCON files (worm trackers' format): `wcon read FILE [--json]`.
    #[command(subcommand)]
    Wcon(cmd::wcon::WconCommand),
    /// Laser-diffraction patterns of the moving worm and detector time series.
    Diffraction(cmd::diffraction::Args),
    /// Measure the wave: periods, locking, phase lags, wavelength, Lyapunov exponent, eigenworms.
    Analyze(cmd::analyze::Args),
    /// Single-neuron dynamics: equilibria, Hopf point, oscillation boundary.
    Dynamics(cmd::dynamics::Args),
    /// Largest Lyapunov exponent of a measured time series (Rosenstein).
    Lyapunov(cmd::lyapunov::Args),
    /// Markers of chaos of a measured series: exponents, dimensions, surrogates, 0-1 test, RQA.
    Chaos(cmd::chaos::Args),
    /// The analog (Keener op-amp) implementation: netlists, experiments, oscilloscope data.
    #[command(subcommand)]
    Circuit(cmd::circuit::CircuitCommand),
    /// Parameter sweeps, lesions and ensembles.
    Sweep(cmd::sweep::Args),
    /// Estimate model parameters from measurements (CMA-ES; docs/fit.md).
    Fit(cmd::fit::Args),
    /// The model live in the browser: a page with sliders, the moving worm and the metrics.
    Serve(cmd::serve::Args),
}

/// On SIGINT, SIGTERM or SIGHUP: removes the staging folders of outputs not yet committed, then
/// ends the process as the signal would have.
#[cfg(unix)]
fn clean_up_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            undulate_core::output::remove_pending_outputs();
            let _ = signal_hook::low_level::emulate_default_handler(sig);
            std::process::exit(128 + sig);
        }
    });
}

#[cfg(not(unix))]
fn clean_up_on_signals() {}

/// Output into a closed pipe (`undulate analyze | head -3`) ends the program quietly, as for
/// every Unix tool, instead of with Rust's panic on a failed `println!`: the default action of
/// SIGPIPE, which the Rust runtime ignores. The one place a broken pipe is handled.
#[cfg(unix)]
fn end_quietly_on_broken_pipe() {
    // SAFETY: resetting a signal's disposition to its default before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// A server writes to sockets that its clients may close at any moment (a page that cancels a
/// request, a tab closed mid-answer); a write there must fail for that connection only, not end
/// the server, so `serve` ignores SIGPIPE again, as the Rust runtime does by default.
#[cfg(unix)]
fn keep_serving_on_broken_pipe() {
    // SAFETY: setting a signal's disposition before any thread is started.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
}

#[cfg(not(unix))]
fn end_quietly_on_broken_pipe() {}

#[cfg(not(unix))]
fn keep_serving_on_broken_pipe() {}

/// The command line: parses `args` (the program name first, as `std::env::args_os` gives them),
/// runs the subcommand and returns the exit status. The binary's `main` and the Python package's
/// `undulate` entry point (the same source, compiled into the library as `undulate::main_from`)
/// both call it, so that either gives the same command line and the same version.
pub fn main_from<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    end_quietly_on_broken_pipe();
    let cli = Cli::parse_from(args);
    if matches!(cli.command, Command::Serve(_)) {
        keep_serving_on_broken_pipe();
    }
    clean_up_on_signals();
    let result = match cli.command {
        Command::Simulate(a) => cmd::simulate::run(a),
        Command::Model(c) => cmd::model::run(c),
        Command::Render(a) => cmd::render::run(a),
        Command::Export(c) => cmd::export::run(c),
        Command::Wcon(c) => cmd::wcon::run_command(c),
        Command::Diffraction(a) => cmd::diffraction::run(a),
        Command::Analyze(a) => cmd::analyze::run(a),
        Command::Dynamics(a) => cmd::dynamics::run(a),
        Command::Lyapunov(a) => cmd::lyapunov::run(a),
        Command::Chaos(a) => cmd::chaos::run(a),
        Command::Circuit(c) => cmd::circuit::run(c),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::Fit(a) => cmd::fit::run(a),
        Command::Serve(a) => cmd::serve::run(a),
    };
    // A signal being handled ends the process as the signal does, not with this result.
    undulate_core::output::wait_if_interrupted();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", cmd::common::one_line(&e));
            ExitCode::FAILURE
        }
    }
}

#[allow(dead_code)] // in the library (src/lib.rs), which offers main_from only
fn main() -> ExitCode {
    main_from(std::env::args_os())
}
