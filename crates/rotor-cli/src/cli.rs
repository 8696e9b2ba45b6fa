//! The `rotor` command line: the subcommands and their dispatch. Each
//! subcommand lives in its own module under `cmd/`.

use anyhow::Result;
use clap::{Parser, Subcommand};

use crate::cmd::{
    campbell::CampbellArgs,
    check::CheckArgs,
    cmrr::CmrrArgs,
    instability::InstabilityArgs,
    matrices::MatricesArgs,
    modes::ModesArgs,
    noise::NoiseArgs,
    response::ResponseArgs,
    scan::{ScanArgs, ScanMergeArgs},
    selfcenter::SelfcenterArgs,
    sensitivity::SensitivityArgs,
    simulate::SimulateArgs,
    statespace::StatespaceArgs,
    symbolic::SymbolicArgs,
};

/// Small-oscillation dynamics of supercritical rotors: equilibrium, normal
/// modes, Campbell diagrams, instability regions, forced response,
/// common-mode rejection and thermal noise of a model file.
#[derive(Debug, Parser)]
#[command(
    name = "rotor",
    version,
    about = "Small-oscillation dynamics of supercritical rotors: equilibrium, normal modes, Campbell \
             diagrams, instability regions, forced response, common-mode rejection, thermal noise",
    long_about = None,
    max_term_width = 100
)]
pub struct Cli {
    /// What to compute.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// List the bundled models with their coordinates and parameters.
    Models,
    /// Compile a model file and report its diagnostics, or its size and operation counts.
    Check(CheckArgs),
    /// Equilibrium and normal modes at one spin.
    Modes(ModesArgs),
    /// The matrices M, A2, C2, A1, B1 and the state matrix A at the equilibrium.
    Matrices(MatricesArgs),
    /// Campbell diagram: modes tracked over a spin sweep, as CSV and a plot.
    Campbell(CampbellArgs),
    /// Self-centering: each reported centre of mass's distance from the spin axis at equilibrium.
    Selfcenter(SelfcenterArgs),
    /// Linear time response at constant spin (exact propagator exp(A Δt)):
    /// from an offset or an impulse, or under an external force.
    Simulate(SimulateArgs),
    /// Instability regions over a spin range: fine scan, then bisection of each edge.
    Instability(InstabilityArgs),
    /// The state-space form (A, B, C, D with names) at one spin, for python-control or MATLAB.
    Statespace(StatespaceArgs),
    /// Frequency response (Bode) of an output to an input at one spin, in the rotating
    /// frame or for an input fixed in the non-rotating frame.
    Response(ResponseArgs),
    /// Common-mode rejection over a spin sweep: common against differential input.
    Cmrr(CmrrArgs),
    /// Thermal noise of an output by fluctuation–dissipation, split by damping source.
    Noise(NoiseArgs),
    /// Which parameter moves which mode: exact ∂ν/∂p and ∂(Re s)/∂p of every mode at one spin.
    Sensitivity(SensitivityArgs),
    /// A parameter study: an analysis over a grid of parameter values, in parallel, in
    /// chunks that survive an interruption, in shards for a cluster.
    Scan(ScanArgs),
    /// Join the shards of a scan, checking that every grid point is there exactly once.
    ScanMerge(ScanMergeArgs),
    /// A derived quantity (L, T, U, the residual, M, A2, C2, A1, B1, B, C) in closed form,
    /// simplified, in the model-file syntax or as LaTeX.
    Symbolic(SymbolicArgs),
}

/// A count option's value (clap's parser for every whole-number option,
/// `--points`, `--top`, `--jobs`): a whole number ≥ 0, written as digits;
/// anything else (`-5`, `1.5`, `1e3`) said in words, each option then
/// checking its own range.
pub(crate) fn count(text: &str) -> std::result::Result<usize, String> {
    let t = text.trim();
    if t.is_empty() || !t.bytes().all(|b| b.is_ascii_digit()) {
        return Err(format!(
            "`{text}` is not a count: write a whole number of digits, e.g. 400"
        ));
    }
    t.parse()
        .map_err(|_| format!("`{text}` is too large a count"))
}

/// A number option's value (clap's parser for every `f64` option): what
/// Rust's `f64` reads, except that a decimal beyond the range of an `f64`
/// is an error instead of silently becoming `inf` or 0. (`inf` written as
/// such is read; each option then checks its own range.)
pub(crate) fn number(text: &str) -> std::result::Result<f64, String> {
    let t = text.trim().to_ascii_lowercase();
    let v: f64 = t
        .parse()
        .map_err(|_| format!("`{text}` is not a number (write e.g. 2, -0.5, 1e-3 or inf)"))?;
    let unsigned = t.trim_start_matches(['+', '-']);
    if v.is_infinite() && !unsigned.starts_with("inf") {
        return Err(format!(
            "`{text}` is too large for a 64-bit number (the largest is about 1.8e308)"
        ));
    }
    if v == 0.0 && underflows(unsigned) {
        return Err(format!(
            "`{text}` is too small for a 64-bit number: it would be read as 0 (the smallest is about 4.9e-324)"
        ));
    }
    Ok(v)
}

/// Whether the decimal `t` (no sign) has a nonzero digit before its exponent.
fn underflows(t: &str) -> bool {
    t.split(['e', 'E'])
        .next()
        .is_some_and(|m| m.bytes().any(|b| (b'1'..=b'9').contains(&b)))
}

/// Run a parsed command line; output goes to stdout, files are written atomically.
pub fn run(cli: Cli) -> Result<()> {
    use crate::cmd::*;
    match cli.command {
        Command::Models => models::run(),
        Command::Check(a) => check::run(a),
        Command::Modes(a) => modes::run(a),
        Command::Matrices(a) => matrices::run(a),
        Command::Campbell(a) => campbell::run(a),
        Command::Selfcenter(a) => selfcenter::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Instability(a) => instability::run(a),
        Command::Statespace(a) => statespace::run(a),
        Command::Response(a) => response::run(a),
        Command::Cmrr(a) => cmrr::run(a),
        Command::Noise(a) => noise::run(a),
        Command::Sensitivity(a) => sensitivity::run(a),
        Command::Scan(a) => scan::run(a),
        Command::ScanMerge(a) => scan::merge(a),
        Command::Symbolic(a) => symbolic::run(a),
    }
}
