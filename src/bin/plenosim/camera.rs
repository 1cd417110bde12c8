//! `plenosim camera ...`: the SPC design assistant and camera file inspection.
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Subcommand;
use plenosim::camera::{
    conventional_camera, design_spc, Camera, DesignRequest, FocusSetting, Sensor,
};

/// Camera subcommands.
#[derive(Subcommand)]
pub enum CameraCommand {
    /// Design a plenoptic camera for a lens and write its file: a standard one (the paper's
    /// Section 5.2, the default) or a focused one (`--kind fpc-keplerian|fpc-galilean`, needs
    /// `--depth-range-mm`).
    Design {
        /// Camera kind: spc, fpc-keplerian, fpc-galilean.
        #[arg(long, default_value = "spc")]
        kind: plenosim::camera::CameraKind,
        /// FPC: object range NEAR:FAR in mm from H_scene.
        #[arg(long, value_name = "NEAR:FAR")]
        depth_range_mm: Option<String>,
        /// FPC: lens types of the array (1 or 3).
        #[arg(long, default_value_t = 1)]
        lens_types: u32,
        /// FPC: lattice (hexagonal or rectangular).
        #[arg(long, default_value = "hexagonal")]
        lattice: String,
        /// Lens file (TOML).
        #[arg(long)]
        lens: PathBuf,
        /// Focus distance from H_scene in mm; omit for infinity.
        #[arg(long)]
        focus_mm: Option<f64>,
        /// Zoom position (focal length, mm) for zoom lenses.
        #[arg(long)]
        zoom_mm: Option<f64>,
        /// f-number at infinity (default: the lens's nominal f-number).
        #[arg(long)]
        f_number: Option<f64>,
        /// Sensor preset (paper, paper-small, full-frame, aps-c, imx264).
        #[arg(long, default_value = "paper")]
        sensor: String,
        /// Microlenses along the sensor width.
        #[arg(long, default_value_t = 129)]
        microlenses: u32,
        /// MLA thickness, mm.
        #[arg(long, default_value_t = 0.1)]
        mla_thickness_mm: f64,
        /// FPC: place the MLA from the paraxial images of the range's ends (the old table)
        /// instead of their real-ray foci.
        #[arg(long)]
        paraxial: bool,
        /// A conventional camera instead: no MLA, the sensor at the image plane.
        #[arg(long)]
        conventional: bool,
        /// Output camera file.
        #[arg(short, long)]
        output: PathBuf,
        /// Print the design as JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Ground truth for an object O mm in front of H_scene: the exact-ray sub-aperture shift S
    /// beside Eq. 6 with a field map (SPC); virtual depths, paraxial and exact (FPC).
    Truth(crate::camera_truth::TruthArgs),
    /// Load a camera file and print its resolved geometry.
    Info {
        /// Camera file (TOML).
        camera: PathBuf,
    },
}

/// Runs one camera subcommand.
pub fn run(cmd: CameraCommand) -> anyhow::Result<()> {
    match cmd {
        CameraCommand::Design {
            kind,
            depth_range_mm,
            lens_types,
            lattice,
            lens,
            focus_mm,
            zoom_mm,
            f_number,
            sensor,
            microlenses,
            mla_thickness_mm,
            paraxial,
            conventional,
            output,
            json,
        } => {
            let lens_data = plenosim::optics::file::load_lens(&lens)?;
            let focus = focus_mm.map_or(FocusSetting::INFINITY, FocusSetting::Distance);
            let out_dir = output
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            let lens_file = plenosim::fsutil::relative_to(&lens, out_dir)?;
            let sensor = Sensor::preset(&sensor)?;
            if kind.is_fpc() {
                let args = crate::camera_fpc::DesignArgs {
                    kind,
                    depth_range_mm,
                    lens_types,
                    lattice,
                    focus_mm,
                    zoom_mm,
                    f_number,
                    microlenses,
                    mla_thickness_mm,
                    paraxial,
                    output,
                    json,
                };
                return crate::camera_fpc::design(args, lens_file, lens_data, sensor);
            }
            if paraxial {
                anyhow::bail!("--paraxial is for --kind fpc-keplerian or fpc-galilean");
            }
            if depth_range_mm.is_some() {
                anyhow::bail!("--depth-range-mm is for --kind fpc-keplerian or fpc-galilean");
            }
            if conventional {
                let file =
                    conventional_camera(lens_file, &lens_data, focus, zoom_mm, f_number, sensor)?;
                Camera::write_file(&file, &output)?;
                let cam = Camera::load(&output)
                    .with_context(|| format!("re-reading {}", output.display()))?;
                print!("{}", cam.first_order);
                println!("\nwrote {}", output.display());
                return Ok(());
            }
            let mut req = DesignRequest::new(lens_file, lens_data, focus, sensor);
            req.zoom_mm = zoom_mm;
            req.f_number = f_number;
            req.microlenses = microlenses;
            req.mla_thickness_mm = mla_thickness_mm;
            let design = design_spc(&req)?;
            Camera::write_file(&design.file, &output)?;
            // Check that what was written loads back.
            Camera::load(&output).with_context(|| format!("re-reading {}", output.display()))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&design)?);
            } else {
                print!("{design}");
                println!("\nwrote {}", output.display());
            }
            Ok(())
        }
        CameraCommand::Truth(args) => crate::camera_truth::run(args),
        CameraCommand::Info { camera } => {
            let cam = Camera::load(&camera)?;
            println!("{}", cam.name);
            println!("lens: {} ({})", cam.lens.name, cam.lens_path.display());
            print!("{}", cam.first_order);
            println!(
                "sensor: {} × {} px of {} mm, at {:.4} mm from the stop",
                cam.sensor.width_px,
                cam.sensor.height_px,
                cam.sensor.s_px_mm,
                cam.sensor_z_mm - cam.state.stop_z_mm()
            );
            if let (Some(m), Some(d)) = (cam.mla, cam.d_mm()) {
                let k = plenosim::camera::raygen::mic_magnification(&cam).expect("MLA present");
                println!(
                    "MLA: {} × {} microlenses, d_ML = {:.6} mm, f_m = {:.5} mm, t = {} mm; d = {:.4} mm; predicted d_MLI = {:.5} px",
                    m.mla.count_x, m.mla.count_y, m.mla.d_ml_mm, m.mla.f_m_mm, m.mla.thickness_mm, d,
                    m.mla.d_ml_mm * k / cam.sensor.s_px_mm
                );
            } else {
                println!("conventional camera (no MLA)");
            }
            Ok(())
        }
    }
}
