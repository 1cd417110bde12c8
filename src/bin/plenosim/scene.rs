//! `plenosim scene ...` subcommands and the default main job.
use clap::Subcommand;
use plenosim::scene::{check_scene_file, SceneSummary};

/// Scene subcommands.
#[derive(Subcommand)]
pub enum SceneCommand {
    /// Validate a scene file and print a summary.
    Check {
        /// Scene file (TOML).
        file: std::path::PathBuf,
        /// Print the summary as JSON.
        #[arg(long)]
        json: bool,
    },
}

fn print_summary(title: &str, s: &SceneSummary, json: bool) -> anyhow::Result<()> {
    if json {
        println!("{}", serde_json::to_string_pretty(s)?);
        return Ok(());
    }
    println!("{title}");
    println!(
        "  Embree {} (coherent packets of {} rays), background radiance {:?}",
        s.embree_major_version, s.embree_packet_width, s.background
    );
    println!(
        "  {:<3} {:<28} {:<9} {:>9}  bounds min .. max (mm)",
        "#", "object", "surface", "triangles"
    );
    for (i, o) in s.objects.iter().enumerate() {
        println!(
            "  {:<3} {:<28} {:<9} {:>9}  [{:.1}, {:.1}, {:.1}] .. [{:.1}, {:.1}, {:.1}]",
            i,
            o.name,
            o.surface,
            o.triangles,
            o.bounds.min.x,
            o.bounds.min.y,
            o.bounds.min.z,
            o.bounds.max.x,
            o.bounds.max.y,
            o.bounds.max.z
        );
    }
    println!(
        "  objects: {}, triangles: {}",
        s.objects.len(),
        s.triangle_count
    );
    if let Some(b) = s.bounds {
        println!(
            "  bounds: [{:.1}, {:.1}, {:.1}] .. [{:.1}, {:.1}, {:.1}] mm",
            b.min.x, b.min.y, b.min.z, b.max.x, b.max.y, b.max.z
        );
    }
    Ok(())
}

/// Runs one scene subcommand.
pub fn run(cmd: SceneCommand) -> anyhow::Result<()> {
    match cmd {
        SceneCommand::Check { file, json } => {
            let summary = check_scene_file(&file)?;
            print_summary(&format!("scene {}: OK", file.display()), &summary, json)
        }
    }
}
