//! `trainer database`: the arguments of the learning database of Section 5.3, handed to
//! [`crate::studies::paper::database::DatabaseMeta::build`].

use super::{CliError, ConfigArgs, Context};
use crate::results;
use crate::studies::paper::database::{DatabaseMeta, Grid};
use clap::{Args, ValueEnum};
use maglev_env::benchmark::{parse_range, DATABASE_SEEDS, PAPER_KIS, PAPER_SPEEDS, ZETA};
use std::path::PathBuf;

/// Guideway condition of the database runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Irregularity {
    /// As configured (the presets: smooth guideway).
    Config,
    /// The PSD guideway of Eq. 26, one realisation per `--seeds` value.
    Psd,
}

/// Arguments of `trainer database`.
#[derive(Debug, Clone, Args)]
pub struct DatabaseArgs {
    /// Preset, config file and overrides of the base configuration.
    #[command(flatten)]
    pub config: ConfigArgs,
    /// Output CSV: speed_kmh, a_v_max, a_g_max, kp, ki, status.
    #[arg(long, default_value_os_t = results::default_database())]
    pub out: PathBuf,
    /// Speeds (km/h): start:stop:step or a,b,c.
    #[arg(long, default_value = PAPER_SPEEDS)]
    pub speeds: String,
    /// Integral gains Ki: start:stop:step or a,b,c.
    #[arg(long, default_value = PAPER_KIS)]
    pub kis: String,
    /// Damping ratio of the Kp rule Kp = 2 zeta sqrt(Gamma0 Ki).
    #[arg(long, default_value_t = ZETA)]
    pub zeta: f64,
    /// Guideway irregularity of the runs.
    #[arg(long, value_enum, default_value_t = Irregularity::Config)]
    pub irregularity: Irregularity,
    /// Irregularity seeds (with `--irregularity psd`), e.g. `1,2,3`.
    #[arg(long, value_delimiter = ',', default_values_t = DATABASE_SEEDS)]
    pub seeds: Vec<u64>,
}

impl DatabaseArgs {
    /// The grid and the seeds these arguments describe.
    pub fn grid(&self) -> Result<(Grid, Vec<Option<u64>>), CliError> {
        let speeds = parse_range(&self.speeds).input(|| "--speeds")?;
        let kis = parse_range(&self.kis).input(|| "--kis")?;
        if !(self.zeta.is_finite() && self.zeta >= 0.0) {
            return Err(CliError::Input(format!(
                "--zeta {}: a finite number >= 0",
                self.zeta
            )));
        }
        let seeds = match self.irregularity {
            Irregularity::Config => vec![None],
            Irregularity::Psd => self.seeds.iter().map(|&s| Some(s)).collect(),
        };
        Ok((
            Grid {
                speeds,
                kis,
                zeta: self.zeta,
            },
            seeds,
        ))
    }
}

/// Entry point of `trainer database`: build and write the database and its metadata.
pub fn run(args: &DatabaseArgs) -> Result<(), CliError> {
    let params = args.config.load()?;
    let (grid, seeds) = args.grid()?;
    DatabaseMeta {
        params,
        grid,
        seeds,
    }
    .build(&args.out)?;
    Ok(())
}
