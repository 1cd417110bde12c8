//! `plenosim export FORMAT INPUT -o DIR`: files other light-field tools read directly (see
//! `plenosim::lightfield::export`).
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use plenosim::camera::mla::Lattice;
use plenosim::camera::Camera;
use plenosim::lightfield::depth::companion_path;
use plenosim::lightfield::exact_disparity::{DisparityModel, DEFAULT_NODES, DEFAULT_TRUTH_RAYS};
use plenosim::lightfield::export::{hci, lftoolbox, plenopticam, plenpy};
use plenosim::lightfield::{DecodeOptions, Decoder, LightField, PlanarImage};

/// Export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// HCI 4D light-field benchmark layout (INPUT: a light field; needs --camera).
    Hci,
    /// PlenoptiCam: raw + white PNG/TIFF and white.json (INPUT: the raw image; needs --white).
    Plenopticam,
    /// Matlab LF Toolbox ESLF lenslet-sliced PNG + JSON (INPUT: a light field).
    Lftoolbox,
    /// plenpy sub-aperture mosaic PNG + float32 TIFF + JSON (INPUT: a light field).
    Plenpy,
}

/// Arguments of `plenosim export`.
#[derive(Args)]
pub struct ExportArgs {
    /// Target format.
    #[arg(value_enum)]
    pub format: Format,
    /// Input: a light field (`.lf` or `.exr` mosaic) for hci, lftoolbox and plenpy; the raw
    /// image (EXR/PNG/TIFF) for plenopticam.
    pub input: PathBuf,
    /// Output directory (created if needed).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Camera file: the HCI parameters and the plenpy geometry (required for hci); for
    /// plenopticam, a camera with a hexagonal lattice gives the model's centres (`"hex"`).
    #[arg(long)]
    pub camera: Option<PathBuf>,
    /// White image of the same camera (plenopticam).
    #[arg(long)]
    pub white: Option<PathBuf>,
    /// Depth light field for the HCI ground truth (default: INPUT's `NAME.depth.EXT` if present,
    /// from `decode --depth`).
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Scene name written to the HCI parameters.
    #[arg(long, default_value = "plenosim")]
    pub scene_name: String,
    /// HCI ground-truth disparity: `exact` (default: the exact-ray shift the views really show,
    /// tabulated from `camera truth`; a benchmark's ground truth must not carry Eq. 6's optics
    /// error, which exceeds BadPix(0.01) on the demo camera) or `model` (Eq. 6, no tracing).
    #[arg(long, default_value = "exact")]
    pub disparity: DisparityModel,
    /// Pupil grid of the exact-ray truth at each table node (hci --disparity exact).
    #[arg(long, default_value_t = DEFAULT_TRUTH_RAYS)]
    pub truth_rays: u32,
    /// Print what was written as JSON.
    #[arg(long)]
    pub json: bool,
}

fn load_lf(p: &Path) -> anyhow::Result<LightField> {
    LightField::load(p).with_context(|| format!("loading light field {}", p.display()))
}

fn load_camera(p: &Option<PathBuf>, format: &str) -> anyhow::Result<Option<Camera>> {
    p.as_ref()
        .map(|p| {
            Camera::load(p).with_context(|| format!("export {format}: camera file {}", p.display()))
        })
        .transpose()
}

/// The views of a hexagonal microlens lattice are not a square lattice: the formats that need one
/// refuse it.
fn refuse_hex(camera: &Option<Camera>, format: &str) -> anyhow::Result<()> {
    if let Some(c) = camera {
        if c.mla.is_some_and(|m| m.mla.lattice == Lattice::Hexagonal) {
            anyhow::bail!(
                "export {format}: camera {} has a hexagonal microlens lattice; {format} needs a \
                 square lattice of views (plenosim decodes rectangular MIC lattices only; \
                 `export plenopticam --camera` writes a hex white.json instead)",
                c.file.name
            );
        }
    }
    Ok(())
}

/// Runs the export.
pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    let report = match args.format {
        Format::Hci => {
            let camera = load_camera(&args.camera, "hci")?;
            refuse_hex(&camera, "hci")?;
            let camera = camera
                .ok_or_else(|| anyhow::anyhow!("export hci needs --camera (the HCI parameters)"))?;
            let params = plenosim::experiments::demo::spc_params(&camera).ok_or_else(|| {
                anyhow::anyhow!("export hci: camera {} has no [mla] table", camera.file.name)
            })?;
            let lf = load_lf(&args.input)?;
            let depth_path = args
                .depth
                .clone()
                .or_else(|| Some(companion_path(&args.input, "depth")).filter(|p| p.is_file()));
            let depth = depth_path.as_deref().map(load_lf).transpose()?;
            let cam = hci::HciCamera {
                params,
                f_number: camera.file.lens.f_number,
                focus_mm: camera.focus.distance_mm(),
                scene: args.scene_name.clone(),
                exact: (args.disparity == DisparityModel::Exact).then(|| hci::ExactSpec {
                    camera: camera.clone(),
                    rays_across: args.truth_rays,
                    nodes: DEFAULT_NODES,
                }),
            };
            let r = hci::export(&lf, depth.as_ref(), &cam, &args.output)?;
            serde_json::json!({"format": "hci", "dir": args.output, "depth": depth_path, "report": r})
        }
        Format::Plenopticam => {
            let white_path = args.white.as_ref().ok_or_else(|| {
                anyhow::anyhow!("export plenopticam needs --white (the white image)")
            })?;
            let raw = PlanarImage::load(&args.input)?;
            let white = PlanarImage::load(white_path)?;
            let camera = load_camera(&args.camera, "plenopticam")?;
            // a hexagonal array: the model's centres (the decoder fits square lattices only)
            let centres = match camera {
                Some(c) if c.mla.is_some_and(|m| m.mla.lattice == Lattice::Hexagonal) => {
                    plenopticam::MicCentres::from_camera(&c).with_context(|| {
                        format!("export plenopticam: microlens centres of {}", c.file.name)
                    })?
                }
                _ => {
                    let decoder = Decoder::from_white(&white, &DecodeOptions::default())
                        .with_context(|| format!("calibrating from {}", white_path.display()))?;
                    plenopticam::MicCentres::from_decoder(&decoder)
                }
            };
            let r = plenopticam::export(&raw, &white, &centres, &args.output)?;
            serde_json::json!({"format": "plenopticam", "dir": args.output, "report": r})
        }
        Format::Lftoolbox => {
            refuse_hex(&load_camera(&args.camera, "lftoolbox")?, "lftoolbox")?;
            let lf = load_lf(&args.input)?;
            let meta = lftoolbox::export(&lf, &args.output)?;
            serde_json::json!({"format": "lftoolbox", "dir": args.output, "report": meta})
        }
        Format::Plenpy => {
            let camera = load_camera(&args.camera, "plenpy")?;
            refuse_hex(&camera, "plenpy")?;
            let lf = load_lf(&args.input)?;
            let geometry = match camera {
                Some(c) => {
                    let p = plenosim::experiments::demo::spc_params(&c);
                    serde_json::json!({"camera_file": args.camera, "spc": p,
                        "delta_px": p.and_then(|p| p.delta().ok()),
                        "focus_mm": c.focus.distance_mm()})
                }
                None => serde_json::Value::Null,
            };
            let meta = plenpy::export(&lf, geometry, &args.output)?;
            serde_json::json!({"format": "plenpy", "dir": args.output, "report": meta})
        }
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("exported {:?} → {}", args.format, args.output.display());
    }
    Ok(())
}
