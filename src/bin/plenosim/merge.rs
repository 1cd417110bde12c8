//! `plenosim merge`: join the shards of a render into its one-piece output through
//! [`plenosim::render::merge::merge`].
use std::path::PathBuf;

use clap::Args;

/// Arguments of `plenosim merge`.
#[derive(Args)]
pub struct MergeArgs {
    /// The shard EXRs, all N of one render (e.g. `raw.shard-*-of-8.exr`); their sidecars
    /// `NAME.exr.json` must be beside them.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// The merged EXR (its PNG preview and .json sidecar are written beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// No PNG preview (most of the merge's time for large sensors; an older preview beside the
    /// output is removed).
    #[arg(long)]
    pub no_png: bool,
    /// No summary line.
    #[arg(long)]
    pub quiet: bool,
}

/// Merges and prints one summary line.
pub fn run(args: MergeArgs) -> anyhow::Result<()> {
    let m = plenosim::render::merge::merge_with(&args.shards, &args.output, !args.no_png)?;
    if !args.quiet {
        eprintln!(
            "merged {} shards into {} ({} × {} px, {} layer(s), shards' render time {:.1} s, merge {:.2} s: join {:.2} s, PNG {:.2} s; EXR blocks {} copied, {} re-encoded)",
            m.shards,
            m.output.display(),
            m.width,
            m.height,
            m.layers,
            m.render_seconds,
            m.merge_seconds,
            m.join_seconds,
            m.png_seconds,
            m.blocks_copied,
            m.blocks_recompressed
        );
    }
    Ok(())
}
