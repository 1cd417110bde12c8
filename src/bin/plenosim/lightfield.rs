//! Light-field subcommands: `decode`, `refocus`, `focus-search`.
use clap::Subcommand;

/// Light-field subcommands (top level).
#[derive(Subcommand)]
pub enum LightFieldCommand {
    /// Decode a raw SPC image into a 4D light field.
    Decode {
        /// Raw image (EXR).
        raw: std::path::PathBuf,
    },
}

/// Runs one light-field subcommand.
pub fn run(cmd: LightFieldCommand) -> anyhow::Result<()> {
    match cmd {
        LightFieldCommand::Decode { raw } => {
            anyhow::bail!("decode {}: not implemented yet", raw.display())
        }
    }
}
