//! The `trainer` command line: one module per subcommand.

pub mod bound;
pub mod database;
pub mod graded;
pub mod guard;
pub mod line;
pub mod neuro_pi;
pub mod report;
pub mod reproduce;
pub mod rough;
pub mod simulate;
pub mod stability;
pub mod train;

use crate::results::FileError;
use crate::results::ModelKind;
use clap::{Args, Parser, Subcommand};
use maglev_env::{ConfigError, Params};
use std::path::PathBuf;

/// Exit status for bad input (configuration, arguments, files).
pub const EXIT_USAGE: i32 = 2;

/// An error of a subcommand: bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Bad configuration or arguments: exit code 2.
    #[error("{0}")]
    Input(String),
    /// I/O or another runtime failure: exit code 1.
    #[error("{0}")]
    Runtime(String),
    /// The command ran to its end but the simulated passage did not finish `ok` (levitation
    /// lost, not converged): exit code [`EXIT_RUN_FAILED`]; the results were printed.
    #[error("{0}")]
    RunFailed(String),
}

/// Exit code of `trainer simulate` when the passage ended `levitation_lost` or `not_converged`
/// (2 is bad input, 1 a runtime failure).
pub const EXIT_RUN_FAILED: i32 = 3;

impl CliError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => EXIT_USAGE,
            CliError::Runtime(_) => 1,
            CliError::RunFailed(_) => EXIT_RUN_FAILED,
        }
    }
}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError::Input(e.to_string())
    }
}

impl CliError {
    /// Bad input (exit 2) when `is_input`, else a failure while running (exit 1).
    pub fn classify(is_input: bool, e: impl std::fmt::Display) -> Self {
        if is_input {
            CliError::Input(e.to_string())
        } else {
            CliError::Runtime(e.to_string())
        }
    }
}

impl From<crate::study::StudyError> for CliError {
    fn from(e: crate::study::StudyError) -> Self {
        match e {
            crate::study::StudyError::Input(m) => CliError::Input(m),
            crate::study::StudyError::Runtime(m) => CliError::Runtime(m),
        }
    }
}

impl From<FileError> for CliError {
    fn from(e: FileError) -> Self {
        CliError::classify(e.is_input(), e)
    }
}

/// anyhow-style context for a fallible step of a subcommand: the error becomes a one-line
/// [`CliError`] `"{context}: {error}"` of the chosen exit class.
pub trait Context<T> {
    /// Bad input (exit 2), described by `context`.
    fn input<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, CliError>;
    /// A failure while running (exit 1), described by `context`.
    fn runtime<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, CliError>;
}

impl<T, E: std::fmt::Display> Context<T> for Result<T, E> {
    fn input<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, CliError> {
        self.map_err(|e| CliError::Input(format!("{}: {e}", context().into())))
    }

    fn runtime<S: Into<String>>(self, context: impl FnOnce() -> S) -> Result<T, CliError> {
        self.map_err(|e| CliError::Runtime(format!("{}: {e}", context().into())))
    }
}

/// maglev-gym trainer: simulate maglev trains on a flexible guideway, build the learning
/// database, train gain models and report.
#[derive(Debug, Parser)]
#[command(name = "trainer", version, about)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one passage of the train over the span and print the response maxima.
    Simulate(simulate::SimulateArgs),
    /// Eigenvalues of the linearised vehicle for a control law and gains.
    Stability(stability::StabilityArgs),
    /// The clairvoyant bound: the least peak car-body acceleration per vehicle knowing the rail.
    Bound(bound::BoundArgs),
    /// Build the learning database: speeds x Ki grid of closed-loop passages (Section 5.3).
    Database(database::DatabaseArgs),
    /// Train the paper's back-propagation network 3:16:2 (Eq. 23-25).
    Bpn(train::TrainArgs),
    /// Train a modern MLP gain model.
    Mlp(train::TrainArgs),
    /// Train the forward surrogate a_v,max = f(v, a_g,max, Ki) for inverse gain search.
    Surrogate(train::TrainArgs),
    /// Neuro-PI evaluation of every method for prescribed accelerations (Figs. 13-16).
    NeuroPi(neuro_pi::NeuroPiArgs),
    /// Write results/REPORT.md and the PNG figures (Figs. 8-16 analogues, benchmark tables).
    Report(report::ReportArgs),
    /// The main job: database, BPN, alternatives, neuro-PI, report.
    Reproduce(reproduce::ReproduceArgs),
    /// Gains that adapt to the track: the graded database, models and benchmark.
    Graded(graded::GradedArgs),
    /// The rough track: the clairvoyant bound, lqr with train and map preview, and the best
    /// constant feedback setting, chosen on tuning seeds and run on hold-out seeds.
    Rough(rough::RoughArgs),
    /// The gap guard: every setting of the gain box on the printed Av and poorer track,
    /// without and with `control.guard = band`, and the rough study's choices with it.
    Guard(guard::GuardArgs),
    /// A line of spans: the settlement finding of Yau's follow-up (a_v,max with and without
    /// support settlement, per law, gap and speed).
    Line(line::LineArgs),
}

/// The results and models folders of the steps that read or write both.
#[derive(Debug, Clone, Args)]
pub struct Folders {
    /// Results folder: REPORT.md, rl/ and every study's folder (paper/: database.csv,
    /// neuro_pi.csv, fig13_check.csv, histories/ and the figures; graded/; rough/; guard/).
    #[arg(long, default_value = crate::results::RESULTS_DIR)]
    pub results: PathBuf,
    /// Models folder: bpn/, mlp/, surrogate/.
    #[arg(long, default_value = crate::results::ARTIFACTS_DIR)]
    pub artifacts: PathBuf,
}

/// Where the configuration comes from: a preset, a TOML file, `--set` overrides.
#[derive(Debug, Clone, Args)]
pub struct ConfigArgs {
    /// Embedded preset: resonance (Tables 1-2, default), tr06 (Section 5.1), biggs (sprung mass).
    #[arg(long, default_value = "resonance")]
    pub preset: String,
    /// TOML file with [guideway], [vehicle], [train], [control], [irregularity], [solver].
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override one field, e.g. `--set train.speed_kmh=300` (repeatable, applied last).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub sets: Vec<String>,
}

impl ConfigArgs {
    /// Load and validate the configuration.
    pub fn load(&self) -> Result<Params, CliError> {
        let text = match &self.config {
            Some(path) => Some(std::fs::read_to_string(path).input(|| {
                format!(
                    "invalid configuration: --config {}: cannot read",
                    path.display()
                )
            })?),
            None => None,
        };
        Ok(Params::load(&self.preset, text.as_deref(), &self.sets)?)
    }
}

/// Run the parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Simulate(args) => simulate::run(&args),
        Command::Stability(args) => stability::run(&args),
        Command::Bound(args) => bound::run(&args),
        Command::Database(args) => database::run(&args),
        Command::Bpn(args) => train::run(ModelKind::Bpn, &args),
        Command::Mlp(args) => train::run(ModelKind::Mlp, &args),
        Command::Surrogate(args) => train::run(ModelKind::Surrogate, &args),
        Command::NeuroPi(args) => neuro_pi::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Graded(args) => graded::run(&args),
        Command::Rough(args) => rough::run(&args),
        Command::Guard(args) => guard::run(&args),
        Command::Line(args) => line::run(&args),
    }
}
