//! SPC design assistant (the paper's Section 5.2).
//!
//! Given a main lens, a focus distance (finite, from H_scene, or infinity), a sensor and a microlens
//! count, it places and sizes a microlens array:
//! 1. The lens is focused at o_f with its own focus mechanism; the MLA's front principal plane (the
//!    curved vertex of the plano-convex microlenses) goes to the paraxial image of o_f, so
//!    d = f_M · o_f / (o_f − f_M) from H_cam (d = f_M at infinity).
//! 2. The microlens image centre (MIC) spacing is fixed to an integer number p of pixels,
//!    d_MLI = p · s_px with p = ⌊sensor width / microlens count⌋, so MICs fall on pixel centres.
//! 3. The microlens f-number matches the image-side cone from the exit pupil: the image of the exit
//!    pupil (radius r_xp, at distance d − X) under one microlens exactly fills its d_MLI cell,
//!    2 r_xp · f_m / (d − X) = d_MLI. With d_MLI = d_ML · (1 + f_m / (d − X)) (projection of the exit
//!    pupil centre through the microlens centres) this gives the closed form
//!    d_ML = 2 r_xp · d_MLI / (2 r_xp + d_MLI) and f_m = d_ML · (d − X) / (2 r_xp − d_ML), i.e. a
//!    microlens f-number f_m / d_ML = (d − X) / (2 r_xp − d_ML) ≈ the working f-number.
//! 4. The sensor goes to the microlens rear focal plane: MLA back face → sensor = f_m − t / n.
//! 5. The array is offset (sub-pixel) so that the central MIC lies on a pixel centre.
use std::fmt;

use serde::Serialize;

use super::config::{
    prepare_lens, CameraFile, FocusSetting, LensSetting, MlaSetting, SensorSetting,
};
use super::mla::{Lattice, MicrolensModel, Mla};
use super::sensor::Sensor;
use super::CameraError;
use crate::optics::{FirstOrder, Lens, LensState};

/// The inputs every design assistant takes (SPC [`DesignRequest`] and FPC
/// [`super::fpc::FpcDesignRequest`]): the lens, its stop and zoom, the sensor and the array's count
/// and material.
#[derive(Debug, Clone)]
pub struct DesignBase {
    /// Lens file path as it should appear in the camera file (relative to where the file is written).
    pub lens_file: std::path::PathBuf,
    /// The lens.
    pub lens: Lens,
    /// Zoom coordinate for zoom lenses.
    pub zoom_mm: Option<f64>,
    /// f-number at infinity (stop size); `None`: the lens's nominal f-number.
    pub f_number: Option<f64>,
    /// Sensor.
    pub sensor: Sensor,
    /// Microlenses along the sensor width.
    pub microlenses: u32,
    /// MLA centre thickness, mm (default 0.1 as in the paper).
    pub mla_thickness_mm: f64,
    /// MLA index (default 1.5).
    pub mla_n: f64,
}

impl DesignBase {
    /// The common inputs with the paper's array: 0.1 mm thick, n = 1.5.
    pub fn new(
        lens_file: std::path::PathBuf,
        lens: Lens,
        sensor: Sensor,
        microlenses: u32,
    ) -> Self {
        Self {
            lens_file,
            lens,
            zoom_mm: None,
            f_number: None,
            sensor,
            microlenses,
            mla_thickness_mm: 0.1,
            mla_n: 1.5,
        }
    }

    /// The f-number the design uses (the request's, else the lens's nominal one).
    pub fn resolved_f_number(&self) -> f64 {
        self.f_number.unwrap_or(self.lens.f_number)
    }

    /// Checks the sensor and the microlens count and returns the whole-pixel MIC pitch
    /// p = ⌊sensor width / microlenses⌋, refusing p < `min_p` (`what` names the design).
    pub fn mic_pitch_px(&self, min_p: u32, what: &str) -> Result<u32, CameraError> {
        self.sensor.validate()?;
        if self.microlenses == 0 {
            return Err(CameraError::Invalid {
                field: "microlenses".into(),
                reason: "must be ≥ 1".into(),
            });
        }
        let p = self.sensor.width_px / self.microlenses;
        if p < min_p {
            return Err(CameraError::Invalid {
                field: "microlenses".into(),
                reason: format!(
                    "{} microlenses on {} px leave {p} px per microlens image; {what} needs at least {min_p}",
                    self.microlenses, self.sensor.width_px
                ),
            });
        }
        Ok(p)
    }

    /// The lens focused with `focus` at the design's f-number: (state, first-order data).
    pub fn prepare(&self, focus: FocusSetting) -> Result<(LensState, FirstOrder), CameraError> {
        let (_, state, fo) = prepare_lens(
            self.lens.clone(),
            self.resolved_f_number(),
            focus,
            self.zoom_mm,
            self.sensor.half_diagonal_mm(),
        )?;
        Ok((state, fo))
    }
}

/// Inputs of the SPC design assistant: the common ones ([`DesignBase`], reached through `Deref`)
/// and the focus.
#[derive(Debug, Clone)]
pub struct DesignRequest {
    /// Lens, stop, sensor and array.
    pub base: DesignBase,
    /// Focus distance.
    pub focus: FocusSetting,
}

impl DesignRequest {
    /// A request with the paper's defaults: 129 microlenses, 0.1 mm thick array of n = 1.5.
    pub fn new(
        lens_file: std::path::PathBuf,
        lens: Lens,
        focus: FocusSetting,
        sensor: Sensor,
    ) -> Self {
        Self {
            base: DesignBase::new(lens_file, lens, sensor, 129),
            focus,
        }
    }
}

impl std::ops::Deref for DesignRequest {
    type Target = DesignBase;
    fn deref(&self) -> &DesignBase {
        &self.base
    }
}

impl std::ops::DerefMut for DesignRequest {
    fn deref_mut(&mut self) -> &mut DesignBase {
        &mut self.base
    }
}

/// The designed camera and its table (the paper's Tables A10/A11).
#[derive(Debug, Clone, Serialize)]
pub struct Design {
    /// The camera file to write.
    pub file: CameraFile,
    /// First-order data of the focused main lens.
    pub first_order: FirstOrder,
    /// d: H_cam → MLA front principal plane, mm.
    pub d_mm: f64,
    /// MIC pitch d_MLI, mm (an integer number of pixels).
    pub d_mli_mm: f64,
    /// Pixels per microlens image along one axis.
    pub pixels_per_microlens: u32,
    /// Microlens f-number f_m / d_ML.
    pub microlens_f_number: f64,
    /// Focus distance from H_scene, mm (`None`: infinity).
    pub focus_distance_mm: Option<f64>,
}

/// Runs the design assistant.
pub fn design_spc(req: &DesignRequest) -> Result<Design, CameraError> {
    let p = req.mic_pitch_px(2, "an SPC")?;
    let f_number = req.resolved_f_number();
    let (state, fo) = req.prepare(req.focus)?;
    let mla_front_z = state.image_plane_z_mm();
    let d = mla_front_z - fo.h_cam_z_mm;
    let x = fo.x_mm;
    let gap = d - x; // exit pupil → MLA
    if gap <= 0.0 {
        return Err(CameraError::Invalid {
            field: "mla".into(),
            reason: format!("the exit pupil lies behind the image plane (d − X = {gap:.3} mm)"),
        });
    }
    let r_xp = fo.exit_pupil_radius_mm;
    let d_mli = f64::from(p) * req.sensor.s_px_mm;
    let d_ml = 2.0 * r_xp * d_mli / (2.0 * r_xp + d_mli);
    let f_m = d_ml * gap / (2.0 * r_xp - d_ml);
    let t = req.mla_thickness_mm;
    let n = req.mla_n;
    let mla_to_sensor = f_m - t / n;
    if mla_to_sensor <= 0.0 {
        return Err(CameraError::Invalid {
            field: "mla.thickness_mm".into(),
            reason: format!(
                "array too thick ({t} mm) for f_m = {f_m:.4} mm: the focus lies inside it"
            ),
        });
    }
    // Sub-pixel offset so that the central MIC falls on a pixel centre (see module docs).
    let magnification = 1.0 + f_m / gap;
    let centre_offset_px = |count: u32, width: u32| {
        let mic0 = -0.5 * f64::from(count - 1) * f64::from(p); // MIC of lens 0, px from the axis
        let col = mic0 + 0.5 * f64::from(width) - 0.5; // continuous column of that MIC's centre
        (col.round() - col) * req.sensor.s_px_mm / magnification
    };
    let count_y = (req.sensor.height_px / p).min(req.microlenses);
    if count_y == 0 {
        return Err(CameraError::Invalid {
            field: "sensor.height_px".into(),
            reason: format!(
                "{} px are fewer than one microlens image ({} px = {} px wide / {} microlenses)",
                req.sensor.height_px, p, req.sensor.width_px, req.microlenses
            ),
        });
    }
    let offset = [
        centre_offset_px(req.microlenses, req.sensor.width_px),
        -centre_offset_px(count_y, req.sensor.height_px),
    ];
    let mla = Mla {
        lattice: Lattice::Rectangular,
        count_x: req.microlenses,
        count_y,
        d_ml_mm: d_ml,
        diameter_mm: d_ml,
        f_m_mm: f_m,
        thickness_mm: t,
        n,
        offset_mm: offset,
        rotation_rad: 0.0,
        tilt_rad: [0.0; 2],
        model: MicrolensModel::Thick,
        f_m_types_mm: None,
    };
    mla.validate()?;
    let sensor_z = mla_front_z + t + mla_to_sensor;
    let file = CameraFile {
        kind: super::CameraKind::Spc,
        name: format!(
            "{} SPC, focus {}",
            req.lens.name,
            req.focus
                .distance_mm()
                .map_or("infinity".to_string(), |o| format!("{o} mm"))
        ),
        lens: LensSetting {
            file: req.lens_file.clone(),
            f_number,
            focus: req.focus,
            zoom_mm: req.zoom_mm,
        },
        sensor: SensorSetting {
            width_px: req.sensor.width_px,
            height_px: req.sensor.height_px,
            s_px_mm: req.sensor.s_px_mm,
            stop_to_sensor_mm: sensor_z - state.stop_z_mm(),
        },
        mla: Some(MlaSetting {
            mla,
            mla_to_sensor_mm: mla_to_sensor,
        }),
    };
    Ok(Design {
        file,
        first_order: fo,
        d_mm: d,
        d_mli_mm: d_mli,
        pixels_per_microlens: p,
        microlens_f_number: f_m / d_ml,
        focus_distance_mm: req.focus.distance_mm(),
    })
}

impl fmt::Display for Design {
    /// The layout of the paper's Tables A10/A11 (positions from the stop; H_cam and exit pupil + toward
    /// the sensor, H_scene + toward the scene; X from H_cam).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let fo = &self.first_order;
        let m = self.file.mla.as_ref().expect("a design has an MLA");
        let rows: Vec<(&str, String)> = vec![
            ("Focal Length f_M (mm)", format!("{:.3}", fo.efl_mm)),
            ("H_cam (mm)", format!("{:.3}", fo.h_cam_mm)),
            ("H_scene (mm)", format!("{:.3}", fo.h_scene_mm)),
            ("Exit Pupil Loc. (mm)", format!("{:.3}", fo.exit_pupil_mm)),
            (
                "Exit Pupil Radius (mm)",
                format!("{:.3}", fo.exit_pupil_radius_mm),
            ),
            ("X (mm)", format!("{:.3}", fo.x_mm)),
            ("f-number", format!("{:.3}", self.file.lens.f_number)),
            (
                "Focus Distance (mm)",
                self.focus_distance_mm
                    .map_or("∞".into(), |o| format!("{o:.1}")),
            ),
            ("ML Pitch (µm)", format!("{:.3}", m.mla.d_ml_mm * 1e3)),
            ("ML Diam (µm)", format!("{:.3}", m.mla.diameter_mm * 1e3)),
            ("ML Focal Length f_m (mm)", format!("{:.3}", m.mla.f_m_mm)),
            ("MLA Thickness (mm)", format!("{:.3}", m.mla.thickness_mm)),
            ("MLA-Sensor Dist (mm)", format!("{:.3}", m.mla_to_sensor_mm)),
            (
                "Aperture-Sensor Dist (mm)",
                format!("{:.3}", self.file.sensor.stop_to_sensor_mm),
            ),
            (
                "Sensor Width (mm)",
                format!(
                    "{:.3}",
                    f64::from(self.file.sensor.width_px) * self.file.sensor.s_px_mm
                ),
            ),
            (
                "Sensor Height (mm)",
                format!(
                    "{:.3}",
                    f64::from(self.file.sensor.height_px) * self.file.sensor.s_px_mm
                ),
            ),
            ("d: H_cam → MLA (mm)", format!("{:.3}", self.d_mm)),
            (
                "MIC pitch d_MLI (px)",
                format!("{}", self.pixels_per_microlens),
            ),
            (
                "Microlens f-number",
                format!("{:.3}", self.microlens_f_number),
            ),
        ];
        writeln!(f, "| Property | {} |", self.file.name)?;
        writeln!(f, "|---|---:|")?;
        for (k, v) in rows {
            writeln!(f, "| {k} | {v} |")?;
        }
        Ok(())
    }
}

/// A conventional camera (no MLA): the sensor at the paraxial image plane of the focused lens.
pub fn conventional_camera(
    lens_file: std::path::PathBuf,
    lens: &Lens,
    focus: FocusSetting,
    zoom_mm: Option<f64>,
    f_number: Option<f64>,
    sensor: Sensor,
) -> Result<CameraFile, CameraError> {
    sensor.validate()?;
    let f_number = f_number.unwrap_or(lens.f_number);
    let (_, state, _) = prepare_lens(
        lens.clone(),
        f_number,
        focus,
        zoom_mm,
        sensor.half_diagonal_mm(),
    )?;
    Ok(CameraFile {
        kind: super::CameraKind::Spc,
        name: format!("{} conventional camera", lens.name),
        lens: LensSetting {
            file: lens_file,
            f_number,
            focus,
            zoom_mm,
        },
        sensor: SensorSetting {
            width_px: sensor.width_px,
            height_px: sensor.height_px,
            s_px_mm: sensor.s_px_mm,
            stop_to_sensor_mm: state.image_plane_z_mm() - state.stop_z_mm(),
        },
        mla: None,
    })
}
