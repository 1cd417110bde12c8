//! The evaluation setups of the paper's Section 5.2 (Tables 1, A10, A11), built with the SPC design
//! assistant ([`crate::camera::design_spc`]).
//!
//! For every lens in `lenses/` except the thick singlet there are two SPCs: one focused at a finite
//! distance (500 mm as in Table 1; the Olympus zoom at 85 mm and the Canon RF cannot focus that
//! close with our prescriptions: see [`OLYMPUS_FOCUS_MM`], [`CANON_RF_FOCUS_MM`]) and one at infinity. The
//! f-numbers are those of Tables A10/A11 where the lens is in the paper; the Canon RF 85 mm and the
//! Sony 24–70 mm (at 67.9 mm) are extra setups with f/8. The paper's Canon EF 85 mm has no
//! prescription here. All setups use one sensor (the paper's 1161² px of 20 µm, or a smaller preset
//! for quick runs); the Olympus setups of the paper used a different sensor width, ours do not.

use std::path::{Path, PathBuf};

use serde::Serialize;
use thiserror::Error;

use super::error::ExperimentError;
use crate::camera::{design_spc, Camera, CameraError, Design, DesignRequest, FocusSetting, Sensor};
use crate::lightfield::LightFieldError;
use crate::model::{ModelError, SpcParams};
use crate::optics::LensFileError;
use crate::render::RenderError;
use crate::scene::SceneFileError;

/// Errors of the experiment harness (setups, measurement, orchestration).
#[derive(Debug, Error)]
pub enum HarnessError {
    /// A lens file could not be read.
    #[error(transparent)]
    Lens(#[from] LensFileError),
    /// A camera could not be designed or resolved.
    #[error("setup '{setup}': {source}")]
    Camera {
        /// Setup name.
        setup: String,
        /// The camera error.
        #[source]
        source: Box<CameraError>,
    },
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A scene could not be built (boxed: scene errors are large).
    #[error(transparent)]
    Scene(Box<SceneFileError>),
    /// Decoding, refocusing or searching failed.
    #[error(transparent)]
    LightField(#[from] LightFieldError),
    /// A model equation failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Writing an experiment's outputs failed.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// Figure 6 over the lens collection failed.
    #[error(transparent)]
    Figure6(#[from] super::figure6::Figure6Error),
    /// A request that cannot be fulfilled (unknown setup, impossible option, no data).
    #[error("{what}: {reason}")]
    Invalid {
        /// What was asked for.
        what: String,
        /// Why it is impossible.
        reason: String,
    },
}

/// Shorthand for [`HarnessError::Invalid`].
pub(crate) fn invalid(what: impl Into<String>, reason: impl Into<String>) -> HarnessError {
    HarnessError::Invalid {
        what: what.into(),
        reason: reason.into(),
    }
}

/// Static description of one setup.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SetupSpec {
    /// Short name used on the command line (`--setup`), e.g. `batis` or `batis-inf`.
    pub name: &'static str,
    /// Lens file stem in `lenses/`.
    pub lens_stem: &'static str,
    /// Focus distance from H_scene (mm); `None`: infinity.
    pub focus_mm: Option<f64>,
    /// Zoom coordinate (mm) for zoom lenses.
    pub zoom_mm: Option<f64>,
    /// f-number (stop size at infinity focus).
    pub f_number: f64,
    /// In the paper (Tables A10/A11)?
    pub in_paper: bool,
}

const fn spec(
    name: &'static str,
    lens_stem: &'static str,
    focus_mm: Option<f64>,
    zoom_mm: Option<f64>,
    f_number: f64,
    in_paper: bool,
) -> SetupSpec {
    SetupSpec {
        name,
        lens_stem,
        focus_mm,
        zoom_mm,
        f_number,
        in_paper,
    }
}

const SIRONAR: &str = "rodenstock-sironar-n-100mm-f5.6";
const BATIS: &str = "zeiss-batis-85mm-f1.8";
const PENTAX: &str = "pentax-a-200mm-f4-macro-ed";
const OLYMPUS: &str = "olympus-zuiko-auto-zoom-85-250mm-f5";
const CANON_RF: &str = "canon-rf-85mm-f1.2l";
const SONY: &str = "sony-fe-24-70mm-f2.8-gm-ii";

/// Finite focus of the Olympus setup. The paper used 300 mm; our prescription's focus group runs
/// out of travel before that (its close-focus spacings are a paraxial estimate for 2 m), so the
/// setup focuses at 2 m.
pub const OLYMPUS_FOCUS_MM: f64 = 2000.0;
/// Finite focus of the Canon RF 85 mm setup: 1 m (the lens's closest focus is 0.85 m; 500 mm is out
/// of its focus travel).
pub const CANON_RF_FOCUS_MM: f64 = 1000.0;

/// All setups, finite focus first then infinity per lens, paper lenses first.
pub const SETUPS: &[SetupSpec] = &[
    spec("sironar", SIRONAR, Some(500.0), None, 5.6, true),
    spec("sironar-inf", SIRONAR, None, None, 5.6, true),
    spec("batis", BATIS, Some(500.0), None, 8.5, true),
    spec("batis-inf", BATIS, None, None, 5.87, true),
    spec("pentax", PENTAX, Some(500.0), None, 8.0, true),
    spec("pentax-inf", PENTAX, None, None, 9.1, true),
    spec(
        "olympus",
        OLYMPUS,
        Some(OLYMPUS_FOCUS_MM),
        Some(85.0),
        6.59,
        true,
    ),
    spec("olympus-inf", OLYMPUS, None, Some(85.0), 7.66, true),
    spec(
        "canon-rf",
        CANON_RF,
        Some(CANON_RF_FOCUS_MM),
        None,
        8.0,
        false,
    ),
    spec("canon-rf-inf", CANON_RF, None, None, 8.0, false),
    spec("sony", SONY, Some(500.0), Some(67.9), 8.0, false),
    spec("sony-inf", SONY, None, Some(67.9), 8.0, false),
];

impl From<SceneFileError> for HarnessError {
    fn from(e: SceneFileError) -> Self {
        Self::Scene(Box::new(e))
    }
}

/// Looks up a setup by name.
pub fn find_setup(name: &str) -> Result<&'static SetupSpec, HarnessError> {
    SETUPS.iter().find(|s| s.name == name).ok_or_else(|| {
        invalid(
            format!("setup '{name}'"),
            format!(
                "unknown; known: {}",
                SETUPS.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
            ),
        )
    })
}

/// A designed and resolved setup.
#[derive(Debug, Clone)]
pub struct BuiltSetup {
    /// What was asked for.
    pub spec: SetupSpec,
    /// The design assistant's result (prints the Tables A10/A11 layout with `Display`).
    pub design: Design,
    /// The resolved camera.
    pub camera: Camera,
    /// The paraxial parameters the models take: f_M and X of the focused lens, d from H_cam to the
    /// MLA front principal plane, f_m, d_ML and s_px.
    pub params: SpcParams,
}

impl BuiltSetup {
    /// Focused at infinity?
    pub fn infinite_focus(&self) -> bool {
        self.spec.focus_mm.is_none()
    }
}

/// Designs `spec` on `sensor` with `microlenses` across, loading the lens from `lenses_dir`.
pub fn build_setup(
    spec: &SetupSpec,
    lenses_dir: &Path,
    sensor: Sensor,
    microlenses: u32,
) -> Result<BuiltSetup, HarnessError> {
    let cam_err = |source| HarnessError::Camera {
        setup: spec.name.to_string(),
        source: Box::new(source),
    };
    let lens_file = PathBuf::from(format!("{}.toml", spec.lens_stem));
    let lens = crate::optics::file::load_lens(&lenses_dir.join(&lens_file))?;
    let focus = match spec.focus_mm {
        Some(o) => FocusSetting::Distance(o),
        None => FocusSetting::INFINITY,
    };
    let mut req = DesignRequest::new(lens_file, lens, focus, sensor);
    req.zoom_mm = spec.zoom_mm;
    req.f_number = Some(spec.f_number);
    req.microlenses = microlenses;
    let design = design_spc(&req).map_err(cam_err)?;
    let camera = Camera::from_file(design.file.clone(), lenses_dir).map_err(cam_err)?;
    let mla = design
        .file
        .mla
        .as_ref()
        .ok_or_else(|| invalid(spec.name, "the design has no MLA"))?;
    let params = SpcParams {
        f_main_mm: design.first_order.efl_mm,
        x_mm: design.first_order.x_mm,
        d_mm: design.d_mm,
        f_m_mm: mla.mla.f_m_mm,
        d_ml_mm: mla.mla.d_ml_mm,
        s_px_mm: sensor.s_px_mm,
    };
    // Infinity focus: the design places the MLA at the rear focal plane; make d = f_M exact so the
    // models recognise the case (the design's d differs from f_M only by rounding).
    let params = if spec.focus_mm.is_none() && (params.d_mm - params.f_main_mm).abs() < 1e-6 {
        SpcParams {
            d_mm: params.f_main_mm,
            ..params
        }
    } else {
        params
    };
    params.validate()?;
    Ok(BuiltSetup {
        spec: *spec,
        design,
        camera,
        params,
    })
}

/// One setup's table: the design assistant's Tables A10/A11 layout plus the model parameters.
pub fn setup_table_md(s: &BuiltSetup) -> String {
    let p = &s.params;
    format!(
        "### {}\n\n{}| X / f_M | {:.4} |\n| Microlenses | {} × {} |\n| s_px (µm) | {:.1} |\n\n",
        s.spec.name,
        s.design,
        p.x_mm / p.f_main_mm,
        s.design.file.mla.as_ref().map_or(0, |m| m.mla.count_x),
        s.design.file.mla.as_ref().map_or(0, |m| m.mla.count_y),
        p.s_px_mm * 1e3,
    )
}
