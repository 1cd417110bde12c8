//! `plenosim camera truth CAMERA --object-mm O`: the exact-ray ground truth of the sub-aperture
//! shift beside the paper's Eq. 6 (see `plenosim::camera::truth`).
use std::path::PathBuf;

use clap::Args;
use plenosim::camera::mla::MicrolensModel;
use plenosim::camera::truth::{
    camera_truth_sampled, distance_exact_mm, Estimator, Sampling, TruthOptions, FIELD_FRACTIONS,
    SAMPLING_TERM, SUB_POINTS,
};
use plenosim::camera::Camera;
use plenosim::model::refocus;

/// Arguments of `camera truth`.
#[derive(Args)]
pub struct TruthArgs {
    /// Camera file (TOML): a standard (SPC) or focused (FPC) plenoptic camera.
    pub camera: PathBuf,
    /// Object distance from H_scene in mm, or `infinity`.
    #[arg(long, value_parser = parse_distance)]
    pub object_mm: f64,
    /// Grid points across the sampled entrance pupil (≈ 0.79·n² rays per sub-point).
    #[arg(long, default_value_t = 100)]
    pub rays_across: u32,
    /// Sub-points spread over one microlens cell (even: antithetic pairs).
    #[arg(long, default_value_t = SUB_POINTS)]
    pub sub_points: usize,
    /// Centroid fitted for S_exact: sample (default: displacement plus the microlens-sampling
    /// term), displacement, crossing, or sample-raw (the sample centroid of one run).
    #[arg(long, default_value = "sample")]
    pub estimator: String,
    /// Sampling of the microlens-sampling term: RAYS_ACROSS,SUB_POINTS.
    #[arg(long, value_delimiter = ',', default_values_t = [SAMPLING_TERM.0 as usize, SAMPLING_TERM.1])]
    pub sampling_term: Vec<usize>,
    /// Views per axis (odd); default: the largest odd integer ≤ the MIC pitch in pixels.
    #[arg(long)]
    pub views: Option<usize>,
    /// Field fractions of the field map (paraxial image height / sensor half-width), comma separated.
    #[arg(long, value_delimiter = ',', default_values_t = FIELD_FRACTIONS.to_vec())]
    pub field: Vec<f64>,
    /// Trace the microlenses with this model instead of the camera file's (thick or thin).
    #[arg(long)]
    pub microlens: Option<String>,
    /// Also invert: o_exact(S) and o(S) by Eq. 7 for this shift (px, paper sign).
    #[arg(long, allow_hyphen_values = true)]
    pub shift_px: Option<f64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn parse_distance(s: &str) -> Result<f64, String> {
    if s.eq_ignore_ascii_case("infinity") || s.eq_ignore_ascii_case("inf") {
        return Ok(f64::INFINITY);
    }
    s.parse::<f64>()
        .map_err(|e| format!("`{s}`: {e} (a distance in mm or `infinity`)"))
}

/// Runs `camera truth`.
pub fn run(args: TruthArgs) -> anyhow::Result<()> {
    let mut camera = Camera::load(&args.camera)?;
    if camera.kind.is_fpc() {
        return crate::camera_fpc::truth(&camera, &args.camera, args.object_mm, args.json);
    }
    if let Some(m) = &args.microlens {
        let model = match m.as_str() {
            "thick" => MicrolensModel::Thick,
            "thin" => MicrolensModel::Thin,
            other => anyhow::bail!("--microlens: `{other}` is not one of thick, thin"),
        };
        let placed = camera.mla.as_mut().ok_or_else(|| {
            anyhow::anyhow!("{}: no [mla]: a conventional camera", args.camera.display())
        })?;
        placed.mla.model = model;
    }
    let opts = TruthOptions {
        rays_across: args.rays_across,
        views: args.views,
    };
    let (estimator, raw) = match args.estimator.as_str() {
        "displacement" => (Estimator::Displacement, false),
        "crossing" => (Estimator::Crossing, false),
        "sample" => (Estimator::Sample, false),
        "sample-raw" => (Estimator::Sample, true),
        other => anyhow::bail!(
            "--estimator: `{other}` is not one of sample, sample-raw, displacement, crossing"
        ),
    };
    let term = match args.sampling_term.as_slice() {
        [ra, sp] => (u32::try_from(*ra)?, *sp),
        _ => anyhow::bail!("--sampling-term: give RAYS_ACROSS,SUB_POINTS"),
    };
    let sampling = Sampling {
        sub_points: args.sub_points,
        estimator,
        sampling_term: (!raw).then_some(term),
    };
    let object = (args.object_mm != f64::INFINITY).then_some(args.object_mm);
    let truth = camera_truth_sampled(&camera, object, &args.field, &opts, &sampling)
        .map_err(|e| anyhow::anyhow!("{}: {e}", args.camera.display()))?;
    let inverse = match args.shift_px {
        Some(s) => {
            let o_model = refocus::distance_mm(&truth.params, s)?;
            let o_exact = distance_exact_mm(&camera, s, 1e-4, &opts)?;
            Some((s, o_model, o_exact))
        }
        None => None,
    };
    if args.json {
        let mut v = serde_json::to_value(&truth)?;
        if let Some((s, om, oe)) = inverse {
            v["inverse"] = serde_json::json!({
                "shift_px": s, "o_model_mm": om, "o_exact_mm": oe,
                "relative_difference": (om - oe) / oe,
            });
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!("{}", truth.camera);
    println!(
        "object at {} from H_scene; microlenses {:?}; {} × {} views; {} rays across the pupil",
        object.map_or("infinity".to_string(), |o| format!("{o} mm")),
        truth.microlens_model,
        truth.views,
        truth.views,
        truth.rays_across
    );
    println!("S_model  (Eq. 6)  {:+.5} px", truth.s_model_px);
    println!("S̃_model (Eq. 9)  {:+.5} px", truth.s_model_x0_px);
    println!("S_exact (on axis) {:+.5} px", truth.s_exact_px);
    println!("S_exact − S_model {:+.5} px", truth.optics_error_px);
    if let Some(o) = truth.o_model_of_s_exact_mm {
        println!("o(S_exact) by Eq. 7: {o:.3} mm");
    }
    println!(
        "\n| field | S_exact (px) | S_x (px) | S_y (px) | − S_model (px) | crossing | displacement | sample | views lit | rays used |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for p in &truth.field {
        println!(
            "| {:.0} % | {:+.5} | {:+.5} | {:+.5} | {:+.5} | {:+.5} | {:+.5} | {:+.5} | {} | {} |",
            p.field_fraction * 100.0,
            p.s_exact_px,
            p.s_x_px,
            p.s_y_px,
            p.s_exact_px - truth.s_model_px,
            p.s_crossing_px,
            p.s_displacement_px,
            p.s_sample_px,
            p.views_lit,
            p.rays_used
        );
    }
    if let Some((s, om, oe)) = inverse {
        println!(
            "\nS = {s} px: o(S) by Eq. 7 {om:.3} mm, o_exact {oe:.3} mm ({:+.3} %)",
            100.0 * (om - oe) / oe
        );
    }
    Ok(())
}
