//! `plenosim render`: render a raw sensor image (EXR + PNG preview + JSON metadata) through
//! [`plenosim::render::Job`]; this file maps the arguments, shows progress and handles Ctrl-C.
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use plenosim::optics::batch::Precision;
use plenosim::render::{AovSet, Job, JobSettings, RenderError, SceneChoice, Shard};

/// Arguments of `plenosim render`.
#[derive(Args)]
pub struct RenderArgs {
    /// Camera file (TOML), e.g. from `plenosim camera design`.
    #[arg(long)]
    pub camera: PathBuf,
    /// Scene file (TOML); not needed with --white.
    #[arg(long, required_unless_present = "white")]
    pub scene: Option<PathBuf>,
    /// Samples per pixel [default: 64].
    #[arg(long)]
    pub spp: Option<u32>,
    /// Seed of the sample streams.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output EXR (a PNG preview and a .json sidecar are written beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Housing occluders (a scene file, scene frame: lens hood, barrel, camera body): rays leaving
    /// the lens that hit them carry no light. Works with --scene and --white.
    #[arg(long)]
    pub housing: Option<PathBuf>,
    /// Dispersion: trace the main lens at the C, d and F lines (from each glass's Abbe number) for
    /// red, green and blue; off by default (one trace at the index line for all channels, 1/3 the
    /// cost). The microlens array does not disperse.
    #[arg(long)]
    pub dispersion: bool,
    /// Arithmetic of the main-lens trace: f64 (exact) or f32 (about twice the lens throughput;
    /// positions off by ~1e-5 mm, see BENCHMARKS.md).
    /// [default: f64]
    #[arg(long, value_enum)]
    pub trace_precision: Option<TracePrecision>,
    /// Microlens model to render with instead of the camera file's.
    #[arg(long, value_enum)]
    pub microlens: Option<crate::tolerance::MicrolensArg>,
    /// The planner: cheapest settings within a shift tolerance.
    #[command(flatten)]
    pub tolerance: crate::tolerance::ToleranceArgs,
    /// Ground-truth outputs, comma-separated: depth (axial distance from H_scene, mm), normal,
    /// object-id; each written as OUTPUT.<name>.exr (NaN where no sample hit an object).
    #[arg(long, value_parser = AovSet::parse, default_value = "")]
    pub aov: AovSet,
    /// Diffraction at the stop and the microlenses.
    #[command(flatten)]
    pub diffraction: crate::diffraction_args::DiffractionArgs,
    /// White image: a uniform emitter instead of the scene (for vignetting normalisation).
    #[arg(long, conflicts_with = "scene")]
    pub white: bool,
    /// Render only shard K of N (e.g. `2/8`): its share of the tiles (interleaved, see `plenosim
    /// merge`), written to `OUTPUT.shard-K-of-N.exr` + sidecar, with its own checkpoint.
    /// `plenosim merge OUTPUT.shard-*-of-N.exr -o OUTPUT` joins the N shards byte-identically to
    /// the render in one piece.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Continue from the checkpoint `OUTPUT.ckpt` if present.
    #[arg(long)]
    pub resume: bool,
    /// Seconds between checkpoints.
    #[arg(long, default_value_t = 30.0)]
    pub checkpoint_every_s: f64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Print where the time went (MLA, main lens, scene, accumulation).
    #[arg(long)]
    pub stats: bool,
}

/// Runs the render: the arguments become a [`JobSettings`], the library's [`Job`] does the rest.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    if let Some(t) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .ok();
    }
    let scene = match (&args.scene, args.white) {
        (_, true) => SceneChoice::White,
        (Some(s), false) => SceneChoice::File(s.clone()),
        (None, false) => anyhow::bail!("--scene is required unless --white is given"),
    };
    let mut settings = JobSettings {
        housing: args.housing.clone(),
        spp: args.spp(),
        seed: args.seed,
        dispersion: args.dispersion,
        trace_precision: args.trace_precision().into(),
        microlens_model: args.microlens.map(Into::into),
        diffraction: args.diffraction.settings()?,
        output: Some(args.output.clone()),
        checkpoint_interval_s: Some(args.checkpoint_every_s),
        resume: args.resume,
        shard: args.shard,
        aovs: args.aov.clone(),
        ..JobSettings::new(&args.camera, scene)
    };
    let fixed = plenosim::render::tolerance::Fixed {
        spp: args.spp,
        dispersion: args.dispersion.then_some(true),
        precision: args.trace_precision.map(Into::into),
        microlens: args.microlens.map(Into::into),
        ..Default::default()
    };
    crate::tolerance::plan_render(&args.tolerance, &mut settings, fixed)?;
    // Everything is loaded and checked (outputs writable, no stale checkpoint) before any pixel
    // is rendered.
    let job = Job::load(&settings)?;

    let cancel = Arc::new(AtomicBool::new(false));
    {
        let cancel = cancel.clone();
        // A second Ctrl-C while the checkpoint is written is ignored; the first one stops the render.
        let _ = ctrlc::set_handler(move || cancel.store(true, Ordering::Relaxed));
    }
    let total = job.samples_total();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {percent}% {human_pos}/{human_len} samples, {per_sec}, ETA {eta}")
            .expect("valid template"),
    );
    let result = job.run(&|p| bar.set_position(p.samples_done), &cancel);
    bar.finish_and_clear();
    let outcome = match result {
        Ok(outcome) => outcome,
        Err(e @ RenderError::Interrupted { .. }) => {
            eprintln!("{e}");
            std::process::exit(130);
        }
        Err(e) => return Err(e.into()),
    };
    if args.stats {
        eprint!("{}", outcome.stats.report());
    }
    if !args.quiet {
        let seconds = outcome.render_seconds;
        eprintln!(
            "wrote {} ({} × {} px, {} spp, {:.1} s, {:.2} M samples/s)",
            outcome.written.as_deref().unwrap_or(&args.output).display(),
            outcome.image.width,
            outcome.image.height,
            settings.spp,
            seconds,
            total as f64 / seconds / 1e6
        );
    }
    Ok(())
}

impl RenderArgs {
    /// `--spp`, or its default (64).
    pub fn spp(&self) -> u32 {
        self.spp
            .unwrap_or(plenosim::render::tolerance::RENDER_DEFAULT_SPP)
    }

    /// `--trace-precision`, or its default (f64).
    pub fn trace_precision(&self) -> TracePrecision {
        self.trace_precision.unwrap_or(TracePrecision::F64)
    }
}

/// `--trace-precision`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TracePrecision {
    /// Exact f64 block trace.
    F64,
    /// f32 block trace.
    F32,
}

impl From<TracePrecision> for Precision {
    fn from(p: TracePrecision) -> Self {
        match p {
            TracePrecision::F64 => Precision::F64,
            TracePrecision::F32 => Precision::F32,
        }
    }
}
