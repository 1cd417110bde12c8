//! `plenosim`: the command-line front end. Parsing and formatting only; every subcommand is one
//! library call (see the modules beside this file).
#![deny(unsafe_code)]

mod camera;
mod camera_fpc;
mod camera_truth;
mod demo;
mod diffraction_args;
mod export;
mod fpc;
mod lens;
mod lens_aberration;
mod lens_library;
mod lightfield;
mod merge;
mod psf;
mod render;
mod reproduce;
mod scene;
mod slurm;
mod tolerance;

use clap::{Parser, Subcommand};

/// Simulator of standard plenoptic cameras with real lens prescriptions.
///
/// Without a subcommand, runs the built-in demo on a default setup.
#[derive(Parser)]
#[command(name = "plenosim", version, about, long_about = None)]
struct Cli {
    /// Raise or lower a resource cap, e.g. `--limit mesh-triangles=200000000` (repeatable). Caps:
    /// mesh-vertices, mesh-triangles, texture-pixels, spp, sensor-pixels, file-bytes; each can also
    /// be set with PLENOSIM_MAX_<NAME> (e.g. PLENOSIM_MAX_MESH_TRIANGLES).
    #[arg(long = "limit", global = true, value_name = "NAME=N")]
    limits: Vec<String>,
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Main-lens tools: first-order data, single-ray traces, cross-section drawings.
    #[command(subcommand)]
    Lens(lens::LensCommand),
    /// Scene tools: validate a scene file and print its summary; place a target before a camera.
    #[command(subcommand)]
    Scene(scene::SceneCommand),
    /// Plenoptic camera tools: the SPC design assistant, camera file inspection.
    #[command(subcommand)]
    Camera(camera::CameraCommand),
    /// Render a raw sensor image of a scene (or a white image) through a camera.
    Render(render::RenderArgs),
    /// Join the shards of a render (`render --shard K/N`) into the one-piece output, byte for byte.
    Merge(merge::MergeArgs),
    /// Reproduce the paper's Experiments I–V, Fig. 5 and Fig. 6 (writes DIR/REPORT.md).
    Reproduce(reproduce::ReproduceArgs),
    /// Run renders on a Slurm cluster: shards as a job array, merged after them.
    #[command(subcommand)]
    Slurm(slurm::SlurmCommand),
    /// Image a point source: first dark ring, 84 % energy radius, Strehl, RMS spot, pictures.
    Psf(psf::PsfArgs),
    /// Focused plenoptic cameras: virtual depth and total-focus images from raw + white images.
    #[command(subcommand)]
    Fpc(fpc::FpcCommand),
    #[command(flatten)]
    LightField(lightfield::LightFieldCommand),
    /// Export for other light-field tools: hci, plenopticam, lftoolbox, plenpy.
    Export(export::ExportArgs),
}

fn main() -> anyhow::Result<()> {
    quiet_on_closed_stdout();
    let cli = Cli::parse();
    let mut limits = plenosim::limits::Limits::from_env()?;
    for l in &cli.limits {
        limits.apply(l)?;
    }
    plenosim::limits::set_global(limits);
    match cli.command {
        None => demo::run(),
        Some(Command::Lens(cmd)) => lens::run(cmd),
        Some(Command::Scene(cmd)) => scene::run(cmd),
        Some(Command::Camera(cmd)) => camera::run(cmd),
        Some(Command::Render(args)) => render::run(args),
        Some(Command::Merge(args)) => merge::run(args),
        Some(Command::Reproduce(args)) => reproduce::run(args),
        Some(Command::Slurm(cmd)) => slurm::run(cmd),
        Some(Command::Psf(args)) => psf::run(args),
        Some(Command::Fpc(cmd)) => fpc::run(cmd),
        Some(Command::LightField(cmd)) => lightfield::run(cmd),
        Some(Command::Export(args)) => export::run(args),
    }
}

/// `plenosim lens info … | head`: Rust ignores SIGPIPE, so `println!` panics ("failed printing to
/// stdout: Broken pipe") once the reader has gone. The reader wanted no more output: exit quietly
/// with the shell's status for SIGPIPE (128 + 13) instead of a panic message.
fn quiet_on_closed_stdout() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let text = info
            .payload()
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| info.payload().downcast_ref::<&str>().copied())
            .unwrap_or("");
        if text.starts_with("failed printing to stdout") && text.contains("Broken pipe") {
            std::process::exit(141);
        }
        default(info);
    }));
}
