//! Light-field subcommands: `decode`, `refocus`, `focus-search`, `focus-stack`.
use anyhow::Context;
use clap::Subcommand;
use plenosim::lightfield::decode::decode_raw;
use plenosim::lightfield::{
    search_shift, sharpest_of_stack, DecodeOptions, FocusMeasure, Interpolation, LightField,
    PlanarImage, RefocusMethod, Refocuser, SearchOptions, ShiftRange,
};
use std::path::PathBuf;

/// Light-field subcommands (top level).
#[derive(Subcommand)]
pub enum LightFieldCommand {
    /// Decode a raw SPC image into a 4D light field (white normalisation, MIC grid fit, extraction).
    Decode {
        /// Raw image (EXR f32, or PNG/TIFF).
        raw: PathBuf,
        /// White image rendered/captured with the same camera (same size).
        #[arg(long)]
        white: PathBuf,
        /// Output light field: `.lf` (binary), `.exr` (sub-aperture mosaic) or `.png` (mosaic, export only).
        #[arg(short, long)]
        output: PathBuf,
        /// Angular samples per axis (odd; default: largest odd ≤ pitch).
        #[arg(long)]
        views: Option<usize>,
        /// Resampling: auto (exact when MICs are on pixel centres), bilinear, bicubic.
        #[arg(long, default_value = "auto")]
        interpolation: Interpolation,
        /// White floor relative to the white maximum.
        #[arg(long, default_value_t = 0.05)]
        white_floor: f32,
        /// Approximate microlens pitch in pixels (guides the lattice estimate).
        #[arg(long)]
        pitch_hint: Option<f64>,
        /// Ground-truth depth (`render --aov depth`'s NAME.depth.exr): decoded per view into
        /// OUTPUT's `NAME.depth.EXT` (mm from H_scene, NaN where unknown).
        #[arg(long)]
        depth: Option<PathBuf>,
        /// Camera file: with --depth, also writes the disparity S(o) of Eq. 6 per view sample
        /// into `NAME.disparity.EXT` (px).
        #[arg(long, requires = "depth")]
        camera: Option<PathBuf>,
        /// With --camera: the disparity by the paper's Eq. 6 (`model`, default: no ray tracing,
        /// the file stays the documented Eq. 6) or the exact-ray shift of `camera truth`
        /// tabulated over the depth range (`exact`, a few seconds of tracing; see
        /// `plenosim::lightfield::exact_disparity`).
        #[arg(long, default_value = "model")]
        disparity: plenosim::lightfield::exact_disparity::DisparityModel,
        /// Print the result as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Refocus a light field at sub-aperture shift S (px between neighbouring views).
    Refocus {
        /// Light field (`.lf` or `.exr` mosaic).
        lf: PathBuf,
        /// Shift S in px (view (k,l) sampled at +S·(k−kc, l−lc)).
        #[arg(long, allow_hyphen_values = true)]
        shift: f64,
        /// Output image (`.png` 8-bit, `.exr` f32, or `.tiff` f32 RGB).
        #[arg(short, long)]
        output: PathBuf,
        /// Refocusing method: phase-shift (default) or bilinear.
        #[arg(long, default_value = "phase-shift")]
        method: RefocusMethod,
        /// PNG exposure: values are multiplied by this before clamping to 0..1.
        #[arg(long, default_value_t = 1.0)]
        scale: f32,
    },
    /// Search the sharpest shift over a range (coarse grid + golden-section refinement).
    FocusSearch {
        /// Light field (`.lf` or `.exr` mosaic).
        lf: PathBuf,
        /// Shift range `A:B` in px.
        #[arg(long, allow_hyphen_values = true)]
        range: ShiftRange,
        /// Focus measure: laplacian (default), tenengrad, normalized-variance.
        #[arg(long, default_value = "laplacian")]
        measure: FocusMeasure,
        /// Refocusing method: phase-shift (default) or bilinear.
        #[arg(long, default_value = "phase-shift")]
        method: RefocusMethod,
        /// Coarse grid step in px.
        #[arg(long, default_value_t = 0.05)]
        step: f64,
        /// Print the result as JSON (includes the coarse curve).
        #[arg(long)]
        json: bool,
    },
    /// Inverse search (Experiment II, o(S)): which of several light fields is sharpest at one shift.
    FocusStack {
        /// Light fields (same shape), e.g. a target at increasing distances.
        #[arg(required = true)]
        lfs: Vec<PathBuf>,
        /// Shift S in px.
        #[arg(long, allow_hyphen_values = true)]
        shift: f64,
        /// Focus measure.
        #[arg(long, default_value = "laplacian")]
        measure: FocusMeasure,
        /// Refocusing method.
        #[arg(long, default_value = "phase-shift")]
        method: RefocusMethod,
        /// Print the result as JSON.
        #[arg(long)]
        json: bool,
    },
}

fn load_lf(p: &std::path::Path) -> anyhow::Result<LightField> {
    LightField::load(p).with_context(|| format!("loading light field {}", p.display()))
}

/// Runs one light-field subcommand.
pub fn run(cmd: LightFieldCommand) -> anyhow::Result<()> {
    match cmd {
        LightFieldCommand::Decode {
            raw,
            white,
            output,
            views,
            interpolation,
            white_floor,
            pitch_hint,
            depth,
            camera,
            disparity,
            json,
        } => {
            if disparity == plenosim::lightfield::exact_disparity::DisparityModel::Exact
                && camera.is_none()
            {
                anyhow::bail!("--disparity exact needs --depth and --camera (the camera traced)");
            }
            let raw_img = PlanarImage::load(&raw)?;
            let white_img = PlanarImage::load(&white)?;
            let opts = DecodeOptions {
                white_floor,
                views,
                interpolation,
                pitch_hint_px: pitch_hint,
                ..Default::default()
            };
            let (lf, dec) = decode_raw(&raw_img, &white_img, &opts).with_context(|| {
                format!("decoding {} with white {}", raw.display(), white.display())
            })?;
            let mut extra = Vec::new();
            let mut exact = None;
            if let Some(depth_path) = &depth {
                use plenosim::lightfield::depth::{
                    companion_path, decode_depth, disparity_field, load_depth_exr,
                };
                use plenosim::lightfield::exact_disparity::{
                    depth_range_mm, exact_disparity_field, DisparityModel, ExactShiftTable,
                    DEFAULT_NODES, DEFAULT_TRUTH_RAYS,
                };
                let z = load_depth_exr(depth_path)?;
                let z_lf = decode_depth(&dec, &z)
                    .with_context(|| format!("decoding depth {}", depth_path.display()))?;
                if let Some(cam_path) = &camera {
                    let cam = plenosim::camera::Camera::load(cam_path)
                        .with_context(|| format!("camera file {}", cam_path.display()))?;
                    let params =
                        plenosim::experiments::demo::spc_params(&cam).ok_or_else(|| {
                            anyhow::anyhow!("{}: the camera has no [mla] table", cam_path.display())
                        })?;
                    let p = companion_path(&output, "disparity");
                    match disparity {
                        DisparityModel::Model => disparity_field(&z_lf, &params)?.save(&p)?,
                        DisparityModel::Exact => {
                            let range = depth_range_mm(z_lf.data()).ok_or_else(|| {
                                anyhow::anyhow!(
                                    "--disparity exact: {} has no finite depth",
                                    depth_path.display()
                                )
                            })?;
                            let table = ExactShiftTable::new(
                                &cam,
                                range,
                                DEFAULT_NODES,
                                DEFAULT_TRUTH_RAYS,
                                z_lf.n_k(),
                            )
                            .with_context(|| {
                                format!("exact disparity of {}", cam_path.display())
                            })?;
                            exact_disparity_field(&z_lf, &table)?.save(&p)?;
                            exact = Some(table);
                        }
                    }
                    extra.push(p);
                }
                let p = companion_path(&output, "depth");
                z_lf.save(&p)?;
                extra.push(p);
            }
            lf.save(&output)?;
            let g = dec.grid();
            if json {
                let v = serde_json::json!({
                    "output": output, "n_i": lf.n_i(), "n_j": lf.n_j(), "n_k": lf.n_k(), "n_l": lf.n_l(),
                    "channels": lf.channels(), "mode": dec.mode(), "grid": g, "also_written": extra,
                    "exact_disparity": exact,
                });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                println!(
                    "light field  {} × {} × {} × {} × {} ch → {}",
                    lf.n_i(),
                    lf.n_j(),
                    lf.n_k(),
                    lf.n_l(),
                    lf.channels(),
                    output.display()
                );
                println!(
                    "MIC grid     pitch {:.5} px, rotation {:.5}°, origin ({:.4}, {:.4}) px",
                    g.pitch_px,
                    g.rotation_rad.to_degrees(),
                    g.origin_px[0],
                    g.origin_px[1]
                );
                println!(
                    "fit          {} centroids, rms residual {:.2e} px",
                    g.lenses_used, g.rms_residual_px
                );
                println!("extraction   {:?}", dec.mode());
                for p in &extra {
                    println!("also wrote   {}", p.display());
                }
                if let Some(t) = &exact {
                    println!(
                        "disparity    exact-ray, {} nodes, interpolation error ≤ {:.2e} px",
                        t.nodes.len(),
                        t.interpolation_error_px
                    );
                }
            }
        }
        LightFieldCommand::Refocus {
            lf,
            shift,
            output,
            method,
            scale,
        } => {
            let field = load_lf(&lf)?;
            let img = Refocuser::new(&field, method).refocus(shift)?;
            let is_exr = output
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("exr"));
            let is_tiff = output
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| e.eq_ignore_ascii_case("tif") || e.eq_ignore_ascii_case("tiff"));
            if is_exr {
                img.save_exr(&output)?;
            } else if is_tiff {
                plenosim::lightfield::export::write_tiff_f32(&output, &img)?;
            } else {
                img.save_png(&output, scale)?;
            }
            println!(
                "refocused {} at S = {shift} px ({method}) → {}",
                lf.display(),
                output.display()
            );
        }
        LightFieldCommand::FocusSearch {
            lf,
            range,
            measure,
            method,
            step,
            json,
        } => {
            let field = load_lf(&lf)?;
            let opts = SearchOptions {
                method,
                measure,
                coarse_step_px: step,
                ..SearchOptions::new(range)
            };
            let est = search_shift(&field, &opts)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&est)?);
            } else {
                println!(
                    "S = {:.5} ± {:.5} px   ({method}, {measure}, {} evaluations, score {:.6e})",
                    est.shift_px, est.uncertainty_px, est.evaluations, est.score
                );
                if est.at_range_edge {
                    println!("warning: the best coarse point is at an end of the range; the optimum may lie outside {}:{}", range.min_px, range.max_px);
                }
            }
        }
        LightFieldCommand::FocusStack {
            lfs,
            shift,
            measure,
            method,
            json,
        } => {
            let stack = lfs
                .iter()
                .map(|p| load_lf(p))
                .collect::<anyhow::Result<Vec<_>>>()?;
            let pick = sharpest_of_stack(&stack, shift, method, measure)?;
            if json {
                let v = serde_json::json!({ "files": lfs, "shift_px": shift, "pick": pick });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                for (n, (p, s)) in lfs.iter().zip(&pick.scores).enumerate() {
                    println!(
                        "{}{n:>3}  {s:.6e}  {}",
                        if n == pick.index { "*" } else { " " },
                        p.display()
                    );
                }
                println!(
                    "sharpest at S = {shift} px: #{} ({}), refined index {:.3}",
                    pick.index,
                    lfs[pick.index].display(),
                    pick.refined_index
                );
            }
        }
    }
    Ok(())
}
