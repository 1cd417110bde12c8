//! `plenosim camera design --kind fpc-…` and `plenosim camera truth` for focused plenoptic
//! cameras: argument glue around [`plenosim::camera::fpc`].
use std::path::{Path, PathBuf};

use anyhow::Context;
use plenosim::camera::fpc::{design_fpc, FpcDesignRequest, FpcTruth};
use plenosim::camera::{Camera, CameraKind, Lattice, Sensor};

/// The FPC part of `camera design`'s arguments.
pub struct DesignArgs {
    pub kind: CameraKind,
    pub depth_range_mm: Option<String>,
    pub lens_types: u32,
    pub lattice: String,
    pub focus_mm: Option<f64>,
    pub zoom_mm: Option<f64>,
    pub f_number: Option<f64>,
    pub microlenses: u32,
    pub mla_thickness_mm: f64,
    pub paraxial: bool,
    pub output: PathBuf,
    pub json: bool,
}

/// `NEAR:FAR` → (near, far).
fn parse_range(text: &str) -> anyhow::Result<(f64, f64)> {
    let (a, b) = text
        .split_once(':')
        .with_context(|| format!("--depth-range-mm {text}: expected NEAR:FAR (mm)"))?;
    let near: f64 = a
        .trim()
        .parse()
        .with_context(|| format!("--depth-range-mm {text}: NEAR '{a}' is not a number"))?;
    let far: f64 = b
        .trim()
        .parse()
        .with_context(|| format!("--depth-range-mm {text}: FAR '{b}' is not a number"))?;
    Ok((near, far))
}

/// Designs an FPC, writes its camera file, prints the table (or JSON).
pub fn design(
    args: DesignArgs,
    lens_file: PathBuf,
    lens: plenosim::optics::Lens,
    sensor: Sensor,
) -> anyhow::Result<()> {
    let range = args.depth_range_mm.as_deref().with_context(|| {
        format!(
            "--kind {} needs --depth-range-mm NEAR:FAR",
            args.kind.name()
        )
    })?;
    let (near, far) = parse_range(range)?;
    let lattice = match args.lattice.as_str() {
        "hexagonal" | "hex" => Lattice::Hexagonal,
        "rectangular" | "rect" => Lattice::Rectangular,
        other => anyhow::bail!("--lattice {other}: expected hexagonal or rectangular"),
    };
    let mut req = FpcDesignRequest::new(
        lens_file,
        lens,
        args.kind,
        near,
        far,
        sensor,
        args.microlenses,
    );
    req.focus_mm = args.focus_mm;
    req.zoom_mm = args.zoom_mm;
    req.f_number = args.f_number;
    req.lens_types = args.lens_types;
    req.lattice = lattice;
    req.mla_thickness_mm = args.mla_thickness_mm;
    req.paraxial = args.paraxial;
    let design = design_fpc(&req)?;
    Camera::write_file(&design.file, &args.output)?;
    Camera::load(&args.output).with_context(|| format!("re-reading {}", args.output.display()))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&design)?);
    } else {
        print!("{design}");
        println!("\nwrote {}", args.output.display());
    }
    Ok(())
}

/// `camera truth` of the FPC camera `cam` (file `path`): its virtual depths for an object distance.
pub fn truth(cam: &Camera, path: &Path, object_mm: f64, json: bool) -> anyhow::Result<()> {
    let t = FpcTruth::compute(cam, object_mm).map_err(|e| e.in_file(path))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&t)?);
    } else {
        println!("{} ({}), object at {} mm", cam.name, t.kind, t.object_mm);
        println!(
            "virtual depth (paraxial model): {:.4}",
            t.virtual_depth_model
        );
        println!(
            "virtual depth (real rays):      {:.4}  (focus RMS radius {:.4} mm, {} rays)",
            t.virtual_depth_exact, t.focus_rms_radius_mm, t.rays
        );
        println!("B = {:.4} mm, a_xp = {:.3} mm", t.b_mm, t.a_xp_mm);
    }
    Ok(())
}
