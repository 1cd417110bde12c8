//! `--tolerance-px T` of `plenosim render` and `plenosim reproduce`: the library's planner
//! ([`plenosim::render::tolerance`]) picks the cheapest settings that keep the shift within T px
//! of the most exact model; this file maps the options, prints the plan and applies it.
use std::path::Path;

use anyhow::Context;
use clap::Args;
use plenosim::camera::mla::MicrolensModel;
use plenosim::camera::{Camera, Sensor};
use plenosim::experiments::measure::target_distances_mm;
use plenosim::experiments::reproduce::ReproduceOptions;
use plenosim::experiments::setups::{build_setup, find_setup};
use plenosim::optics::batch::Precision;
use plenosim::render::tolerance::{
    object_distances_mm, plan, Fixed, Plan, ToleranceRequest, DEFAULT_MAX_SPP,
};
use plenosim::render::{JobSettings, SceneChoice};
use plenosim::scene::load_scene_file;

/// The planner's options (shared by `render` and `reproduce`).
#[derive(Args, Clone, Debug)]
pub struct ToleranceArgs {
    /// Pick the cheapest settings (spp, trace precision, thin or thick microlenses, dispersion,
    /// housing) that keep the sub-aperture shift within T px of the most exact model, and print
    /// what was chosen and why. Options given explicitly win.
    #[arg(long, value_name = "T")]
    pub tolerance_px: Option<f64>,
    /// Largest spp the planner may choose.
    #[arg(long, default_value_t = DEFAULT_MAX_SPP, requires = "tolerance_px")]
    pub max_spp: u32,
}

/// `render --microlens`: the microlens model to render with instead of the camera file's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MicrolensArg {
    /// Refracting sphere + flat back (exact).
    Thick,
    /// Ideal thin lens at the thick lens's rear principal plane.
    Thin,
}

impl From<MicrolensArg> for MicrolensModel {
    fn from(m: MicrolensArg) -> Self {
        match m {
            MicrolensArg::Thick => MicrolensModel::Thick,
            MicrolensArg::Thin => MicrolensModel::Thin,
        }
    }
}

fn print_plan(p: &Plan) {
    eprint!("{p}");
}

/// `render --tolerance-px T`: plans for the camera, the scene's depth range and the housing, and
/// applies the plan to `settings` (whose explicit options are in `fixed`).
pub fn plan_render(
    args: &ToleranceArgs,
    settings: &mut JobSettings,
    fixed: Fixed,
) -> anyhow::Result<()> {
    let Some(t) = args.tolerance_px else {
        return Ok(());
    };
    let SceneChoice::File(scene_path) = &settings.scene else {
        anyhow::bail!(
            "--tolerance-px needs --scene: a white image has no sub-aperture shift to keep"
        );
    };
    let camera = Camera::load(&settings.camera)?;
    let world = load_scene_file(scene_path)?;
    let bounds = world.summary().bounds.with_context(|| {
        format!(
            "--tolerance-px: scene {} has no objects: no distance to plan for",
            scene_path.display()
        )
    })?;
    let objects: Vec<Option<f64>> = object_distances_mm(&camera, &bounds)
        .with_context(|| format!("scene {}", scene_path.display()))?
        .into_iter()
        .map(Some)
        .collect();
    let housing = match &settings.housing {
        Some(h) => Some(load_scene_file(h)?),
        None => None,
    };
    let req = ToleranceRequest {
        max_spp: args.max_spp,
        fixed,
        ..ToleranceRequest::new(t)
    };
    let p = plan(&camera, &objects, housing.as_ref(), &req)?;
    print_plan(&p);
    settings.spp = p.spp;
    settings.dispersion = p.dispersion;
    settings.trace_precision = p.precision;
    settings.microlens_model = Some(p.microlens);
    if !p.housing {
        settings.housing = None;
    }
    Ok(())
}

/// `reproduce --tolerance-px T`: plans each selected setup at its nearest, middle and farthest
/// target distance with what the harness can change (spp; it renders thick microlenses and an
/// f64 trace, fixed, and measures the undispersed channel mean, its most exact model), and sets
/// the harness's star spp to the largest any setup needs (white images at least twice that).
pub fn plan_reproduce(
    args: &ToleranceArgs,
    opts: &mut ReproduceOptions,
    spp_given: Option<u32>,
) -> anyhow::Result<()> {
    let Some(t) = args.tolerance_px else {
        return Ok(());
    };
    let sensor = Sensor::preset(&opts.sensor)?;
    let fixed = Fixed {
        given_by: "the harness",
        spp: spp_given,
        dispersion: None,
        precision: Some(Precision::F64),
        microlens: Some(MicrolensModel::Thick),
    };
    // The harness measures the index-line channel mean: its most exact model is undispersed.
    let req = ToleranceRequest {
        max_spp: args.max_spp,
        fixed,
        undispersed: true,
        ..ToleranceRequest::new(t)
    };
    let mut spp = 1;
    for name in &opts.setups {
        let spec = find_setup(name)?;
        let b = build_setup(spec, Path::new(&opts.lenses_dir), sensor, opts.microlenses)
            .with_context(|| format!("--tolerance-px: setup {name}"))?;
        let d = target_distances_mm(&b.params, &opts.measure)?;
        let picks: Vec<Option<f64>> = [0, d.len() / 2, d.len().saturating_sub(1)]
            .iter()
            .filter_map(|&i| d.get(i).copied())
            .map(Some)
            .collect();
        eprint!("[tolerance] {name}: ");
        let p = plan(&b.camera, &picks, None, &req)
            .with_context(|| format!("--tolerance-px: setup {name}"))?;
        print_plan(&p);
        spp = spp.max(p.spp);
    }
    if spp_given.is_none() {
        opts.measure.spp = spp;
        opts.measure.white_spp = opts.measure.white_spp.max(2 * spp);
        eprintln!(
            "[tolerance] star images at {spp} spp, white images at {} spp (every setup within {t} px)",
            opts.measure.white_spp
        );
    }
    Ok(())
}
