//! `plenosim reproduce`: the paper's Experiments I–V and Fig. 5, one command.
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use plenosim::experiments::reproduce::{reproduce, ReproduceOptions, Scale};

/// Arguments of `plenosim reproduce`.
#[derive(Args)]
pub struct ReproduceArgs {
    /// Small run (paper-small sensor, 43 microlenses, low spp, Sironar and Batis at finite focus).
    #[arg(long, conflicts_with = "full")]
    pub quick: bool,
    /// Paper scale (129 microlenses, all setups). The default.
    #[arg(long)]
    pub full: bool,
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
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the harness and prints a summary.
pub fn run(args: ReproduceArgs) -> anyhow::Result<()> {
    let scale = if args.quick {
        Scale::Quick
    } else {
        Scale::Full
    };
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
    for s in &r.skipped {
        println!("skipped   {}: {}", s.name, s.reason);
    }
    println!("report    {} ({:.1} s)", r.report_md.display(), r.wall_s);
    Ok(())
}
