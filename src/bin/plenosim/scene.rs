//! `plenosim scene ...` subcommands and the default main job.
use clap::Subcommand;

/// Scene subcommands.
#[derive(Subcommand)]
pub enum SceneCommand {
    /// Validate a scene file and print a summary.
    Check {
        /// Scene file (TOML).
        file: std::path::PathBuf,
    },
}

/// Runs one scene subcommand.
pub fn run(cmd: SceneCommand) -> anyhow::Result<()> {
    match cmd {
        SceneCommand::Check { file } => {
            anyhow::bail!("scene check {}: not implemented yet", file.display())
        }
    }
}

/// The main job on its built-in default (no arguments).
pub fn run_default() -> anyhow::Result<()> {
    anyhow::bail!("the default job is not implemented yet")
}
