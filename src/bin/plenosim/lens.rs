//! `plenosim lens ...` subcommands.
use clap::Subcommand;

/// Main-lens subcommands.
#[derive(Subcommand)]
pub enum LensCommand {
    /// Print first-order data of a lens.
    Info {
        /// Lens file (TOML).
        lens: std::path::PathBuf,
    },
}

/// Runs one lens subcommand.
pub fn run(cmd: LensCommand) -> anyhow::Result<()> {
    match cmd {
        LensCommand::Info { lens } => {
            anyhow::bail!("lens info {}: not implemented yet", lens.display())
        }
    }
}
