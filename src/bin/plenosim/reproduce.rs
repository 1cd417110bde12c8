//! `plenosim reproduce`: the paper's Experiments I–V, Fig. 5 and Fig. 6, one command.
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use plenosim::experiments::reproduce::{reproduce, ReproduceOptions, Scale};
use plenosim::optics::library::find_library_dir;

use crate::lens_library::{run_figure6, Figure6Args};

/// Arguments of `plenosim reproduce`.
#[derive(Args)]
pub struct ReproduceArgs {
    /// Small run (paper-small sensor, 43 microlenses, low spp, Sironar and Batis at finite focus).
    #[arg(long, conflicts_with = "full")]
    pub quick: bool,
    /// Paper scale (129 microlenses, all setups). The default.
    #[arg(long)]
    pub full: bool,
    /// Only Figure 6 (X against f_M over the lens collection), into OUT/figure6. --quick and --full
    /// include it whenever the collection is found.
    #[arg(long)]
    pub figure6: bool,
    /// Lens collection for Figure 6 (any folder with index.json;
    /// default: $PLENOSIM_LIBRARY, else the project's lenses/collection).
    #[arg(long)]
    pub library: Option<PathBuf>,
    /// Run only these setups (repeatable), e.g. `--setup batis-inf`.
    #[arg(long = "setup")]
    pub setups: Vec<String>,
    /// Output directory (REPORT.md, per-experiment folders, cache/).
    #[arg(long, default_value = "results")]
    pub out: PathBuf,
    /// Directory of the lens files.
    #[arg(long, default_value = "lenses")]
    pub lenses: PathBuf,
    /// Override the star images' samples per pixel.
    #[arg(long)]
    pub spp: Option<u32>,
    /// Override the number of target distances.
    #[arg(long)]
    pub distances: Option<usize>,
    /// Gaussian pre-filter σ (px) of the focus measure in Experiments II–IV (default 2: removes
    /// the bias of the star's aliased views); 0: the paper's unfiltered measure.
    #[arg(long, value_name = "SIGMA")]
    pub focus_prefilter_px: Option<f64>,
    /// Skip the speed-against-accuracy study (it runs on the Sironar setup whenever that is
    /// selected).
    #[arg(long)]
    pub no_tradeoff: bool,
    /// Skip the diffraction section (refocused-star MTF off/airy/hurb, small-pixel Experiment II;
    /// it runs on the Sironar setup whenever that is selected).
    #[arg(long)]
    pub no_diffraction: bool,
    /// The planner: the star images' spp for a shift tolerance.
    #[command(flatten)]
    pub tolerance: crate::tolerance::ToleranceArgs,
    /// Skip the focused-plenoptic-camera section (four FPC designs, rendered and measured).
    #[arg(long)]
    pub no_fpc: bool,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
    /// Run on Slurm: one array task per setup × image (the white image and each target
    /// distance's star), then one task per setup, then the report (see README "Running on a
    /// cluster"); with the options below.
    #[arg(long)]
    pub slurm: bool,
    /// Render only image K of SETUP's measurement into OUT/cache and exit (K = 0: the white
    /// image, K = 1…: the star at the K-th target distance, nearest first): what one array task
    /// of `--slurm` does. The measurement then loads it instead of rendering it.
    #[arg(long, value_name = "SETUP:K", conflicts_with = "slurm")]
    pub image: Option<String>,
    #[command(flatten)]
    pub slurm_options: crate::slurm::SlurmOptions,
}

/// Runs the harness and prints a summary.
pub fn run(args: ReproduceArgs) -> anyhow::Result<()> {
    if args.figure6 && !args.quick && !args.full {
        return run_figure6(Figure6Args {
            library: args.library,
            out: args.out.join("figure6"),
        });
    }
    let scale = if args.quick {
        Scale::Quick
    } else {
        Scale::Full
    };
    if args.slurm {
        if args.tolerance.tolerance_px.is_some() {
            anyhow::bail!("--tolerance-px is not passed to Slurm tasks yet: run it without --slurm to see the plan, then give its --spp");
        }
        return run_on_slurm(&args, scale);
    }
    let o = &args.slurm_options;
    if o.dry_run
        || o.no_wait
        || o.partition.is_some()
        || o.time.is_some()
        || o.cpus.is_some()
        || o.plenosim_bin.is_some()
    {
        anyhow::bail!(
            "--dry-run, --no-wait, --partition, --time, --cpus and --plenosim-bin need --slurm"
        );
    }
    let mut opts = options(&args, scale)?;
    if let Some(spec) = &args.image {
        return render_image(&opts, spec);
    }
    // Figure 6 takes under a second: every run includes it when the collection is there; asked
    // for explicitly (--figure6 or --library), a missing collection is an error.
    match find_library_dir(args.library.as_deref()) {
        Ok(dir) => opts.figure6_library = Some(dir),
        Err(e) if args.figure6 || args.library.is_some() => {
            return Err(e).context("Figure 6 needs the lens collection (pass --library DIR)")
        }
        Err(e) => eprintln!("[figure 6] skipped: {e}"),
    }
    let r = reproduce(&opts, &|line| eprintln!("{line}"))
        .with_context(|| format!("reproduce into {}", args.out.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    if let Some(e2) = &r.exp2 {
        let f = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.4}"));
        println!(
            "Exp. II   mean |S_meas − S(o)| = {} px (paper 0.008)",
            f(e2.shift_all.mean)
        );
        println!(
            "Exp. II   mean |Δo|/o finite = {} %, infinite = {} % (paper 0.13 / 0.72)",
            f(e2.distance_rel_finite.mean.map(|v| v * 100.0)),
            f(e2.distance_rel_infinite.mean.map(|v| v * 100.0))
        );
    }
    if let Some(e3) = &r.exp3 {
        println!(
            "Exp. III  mean |ΔERR_õ| = {} (paper 0.003)",
            e3.all.mean.map_or("–".into(), |v| format!("{v:.4}"))
        );
    }
    if let Some(e4) = &r.exp4 {
        println!(
            "Exp. IV   mean |ΔERR_S̃| = {} (paper 0.004)",
            e4.all.mean.map_or("–".into(), |v| format!("{v:.4}"))
        );
    }
    if let Some(e5) = &r.exp5 {
        for row in &e5.rows {
            println!(
                "Exp. V    {:<14} RMSE Pertuz {} mm, Eq. 32 {} mm, fitted {:.3} mm",
                row.name,
                row.pertuz_rmse_mm
                    .map_or("pole".into(), |v| format!("{v:.3}")),
                row.ours_rmse_mm
                    .map_or("pole".into(), |v| format!("{v:.3}")),
                row.fitted.rmse_mm
            );
        }
    }
    if let Some(f6) = &r.figure6 {
        use plenosim::experiments::figure6::paper as p;
        let s = &f6.design_states;
        println!(
            "Fig. 6    {} lenses: X = {:.4} f_M {:+.2} mm, r = {:.4}; |X|<5%: {}, >25%: {}, >50%: {} (paper {}, {}, {}; {}/{}/{} of {})",
            s.fit.n,
            s.fit.slope,
            s.fit.intercept,
            s.fit.pearson_r,
            s.counts.below_5_percent,
            s.counts.above_25_percent,
            s.counts.above_50_percent,
            p::SLOPE,
            p::INTERCEPT_MM,
            p::PEARSON_R,
            p::BELOW_5_PERCENT,
            p::ABOVE_25_PERCENT,
            p::ABOVE_50_PERCENT,
            p::LENSES
        );
    }
    if let Some(t) = &r.tradeoff {
        println!(
            "Tradeoff  {}: {} variants in {:.1} s, table and chart in {}",
            t.setup,
            t.rows.len(),
            t.wall_s,
            args.out.join("tradeoff").display()
        );
    }
    for s in &r.skipped {
        println!("skipped   {}: {}", s.name, s.reason);
    }
    println!("report    {} ({:.1} s)", r.report_md.display(), r.wall_s);
    Ok(())
}

/// The run's options from the command line (all but Figure 6's library).
fn options(args: &ReproduceArgs, scale: Scale) -> anyhow::Result<ReproduceOptions> {
    let mut opts = ReproduceOptions::new(scale, args.out.clone(), args.lenses.clone());
    if !args.setups.is_empty() {
        opts.setups = args.setups.clone();
    }
    if let Some(spp) = args.spp {
        opts.measure.spp = spp;
        opts.measure.white_spp = 2 * spp;
    }
    if let Some(n) = args.distances {
        opts.measure.n_distances = n;
    }
    if let Some(sigma) = args.focus_prefilter_px {
        if !(sigma.is_finite() && sigma >= 0.0) {
            anyhow::bail!("--focus-prefilter-px {sigma}: must be ≥ 0 (0: no pre-filter)");
        }
        opts.measure.prefilter_sigma_px = (sigma > 0.0).then_some(sigma);
    }
    if args.no_tradeoff {
        opts.tradeoff = None;
    }
    if args.no_diffraction {
        opts.diffraction = None;
    }
    crate::tolerance::plan_reproduce(&args.tolerance, &mut opts, args.spp)?;
    if args.no_fpc {
        opts.fpc = None;
    }
    Ok(opts)
}

/// `--image SETUP:K`: one image of a setup's measurement into the cache.
fn render_image(opts: &ReproduceOptions, spec: &str) -> anyhow::Result<()> {
    let (setup, k) = spec
        .rsplit_once(':')
        .and_then(|(s, k)| Some((s, k.parse::<usize>().ok()?)))
        .with_context(|| {
            format!("--image {spec:?}: expected SETUP:K, e.g. sironar:0 (K = 0 white, 1… stars)")
        })?;
    let (file, rendered) =
        plenosim::experiments::reproduce::render_measurement_image(opts, setup, k)
            .with_context(|| format!("reproduce --image {spec}"))?;
    println!(
        "{} {}",
        if rendered { "wrote " } else { "cached" },
        file.display()
    );
    Ok(())
}

/// `--slurm`: the same run as job arrays + report job (see [`crate::slurm::reproduce`]).
fn run_on_slurm(args: &ReproduceArgs, scale: Scale) -> anyhow::Result<()> {
    let opts = options(args, scale)?;
    let setups = opts.setups.clone();
    let abs = |p: &std::path::Path| std::path::absolute(p).map(|p| p.display().to_string());
    let mut pass = vec!["--lenses".to_string(), abs(&args.lenses)?];
    if let Some(l) = &args.library {
        pass.extend(["--library".into(), abs(l)?]);
    }
    if let Some(spp) = args.spp {
        pass.extend(["--spp".into(), spp.to_string()]);
    }
    if let Some(n) = args.distances {
        pass.extend(["--distances".into(), n.to_string()]);
    }
    if let Some(sigma) = args.focus_prefilter_px {
        pass.extend(["--focus-prefilter-px".into(), sigma.to_string()]);
    }
    if args.no_tradeoff {
        pass.push("--no-tradeoff".into());
    }
    if args.no_diffraction {
        pass.push("--no-diffraction".into());
    }
    if args.no_fpc {
        pass.push("--no-fpc".into());
    }
    let flag = match scale {
        Scale::Quick => "--quick",
        Scale::Full => "--full",
    };
    crate::slurm::reproduce(&args.slurm_options, &opts, flag, &setups, &pass, &args.out)
}
