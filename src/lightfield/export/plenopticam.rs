//! PlenoptiCam (Hahne & Aggoun) input: the raw and the white image as 16-bit linear PNG and TIFF
//! (it reads no EXR), and `white.json` beside the white image — PlenoptiCam's calibration file,
//! which it uses instead of calibrating when run with `--meta white.json` (without it, it
//! recalibrates and overwrites the file):
//!
//! ```json
//! {"pat_type": "rec", "ptc_mean": [pitch_y, pitch_x], "mic_list": [[y, x, ly, lx], ...]}
//! ```
//!
//! `y`, `x`: the micro-image centre in px, row and column, pixel centres at integers (PlenoptiCam's
//! centroids are `np.argwhere` moments, the same convention as plenosim's); `ly`, `lx`: 0-based
//! lens row and column over a full rectangle, listed row by row; `ptc_mean`: the mean spacing
//! of the centres in px along y and x.
//!
//! - **Rectangular** arrays (`"rec"`): the centres are plenosim's micro-image lattice fitted to
//!   the noise-free white image ([`crate::lightfield::decode::detect_mics`]), over the
//!   microlenses whose whole micro-image lies on the sensor ([`white_json`]).
//! - **Hexagonal** arrays (`"hex"`, [`MicCentres::from_camera`]; plenosim's decoder fits square
//!   lattices only): the centres are the camera model's MICs
//!   ([`crate::camera::raygen::mic_position_mm`], the chief ray through the exit-pupil centre) in
//!   sensor pixels. PlenoptiCam's hex layout, as its calibrator (`CentroidSorter`) writes and its
//!   resampler (`LfpLocalResampler.resample_hex`) reads it: every row `ly` has the same number
//!   of lenses, `lx` counts from the row's leftmost lens, rows are `p·√3/2` apart and
//!   alternate lenses shifted by ±p/2 (`get_hex_direction` finds from the list whether row 1 is
//!   shifted right or left; plenosim's odd rows are shifted right), and
//!   `ptc_mean = [p·√3/2, p]`. The rows and columns written are the largest index rectangle
//!   whose micro-images lie wholly on the sensor.
//!
//! Both images share one scale (the white image's maximum maps to 65535), so the ratio
//! PlenoptiCam's de-vignetting takes is the physical one.
use std::path::Path;

use super::{rgb16, write_rgb16, write_text};
use crate::camera::mla::Lattice;
use crate::camera::raygen::mic_position_mm;
use crate::camera::Camera;
use crate::lightfield::{Decoder, LightFieldError, PlanarImage};

/// The centres `white.json` lists.
#[derive(Debug, Clone, PartialEq)]
pub struct MicCentres {
    /// `"rec"` or `"hex"`.
    pub pat_type: &'static str,
    /// Mean centre spacing `[pitch_y, pitch_x]`, px.
    pub ptc_mean: [f64; 2],
    /// `[y, x, ly, lx]` row by row.
    pub list: Vec<[f64; 4]>,
    /// Lens rows × columns.
    pub lenses: (usize, usize),
}

impl MicCentres {
    /// The decoder's fitted lattice (a rectangular array, see the module docs).
    pub fn from_decoder(decoder: &Decoder) -> Self {
        let (n_i, n_j, _) = decoder.shape();
        let mut list = Vec::with_capacity(n_i * n_j);
        for ly in 0..n_j {
            for lx in 0..n_i {
                let [x, y] = decoder.mic_px(lx, ly);
                list.push([y, x, ly as f64, lx as f64]);
            }
        }
        let (u, v) = decoder.grid().basis();
        Self {
            pat_type: "rec",
            ptc_mean: [v[0].hypot(v[1]), u[0].hypot(u[1])],
            list,
            lenses: (n_j, n_i),
        }
    }

    /// The camera model's MICs in sensor pixels (any lattice; see the module docs).
    pub fn from_camera(camera: &Camera) -> Result<Self, LightFieldError> {
        let placed = camera.mla.ok_or_else(|| {
            LightFieldError::param("camera", "a conventional camera has no microlens centres")
        })?;
        let mla = placed.mla;
        let sensor = &camera.sensor;
        let (w, h) = (f64::from(sensor.width_px), f64::from(sensor.height_px));
        // sensor frame (mm, y up) → pixel (column x, row y), centres at integers
        let px = |i: u32, j: u32| -> Option<[f64; 2]> {
            let m = mic_position_mm(camera, i, j)?;
            Some([
                m.x / sensor.s_px_mm + 0.5 * w - 0.5,
                0.5 * h - 0.5 - m.y / sensor.s_px_mm,
            ])
        };
        let (nx, ny) = (mla.count_x, mla.count_y);
        let pitch_px = match (nx > 1).then(|| (px(0, 0), px(1, 0))) {
            Some((Some(a), Some(b))) => (b[0] - a[0]).hypot(b[1] - a[1]),
            _ => {
                return Err(LightFieldError::param(
                    "mla",
                    "need at least two microlenses per row",
                ))
            }
        };
        let half = 0.5 * pitch_px;
        let inside = |c: [f64; 2]| {
            c[0] - half >= -0.5
                && c[0] + half <= w - 0.5
                && c[1] - half >= -0.5
                && c[1] + half <= h - 0.5
        };
        // per row, the range of lenses whose micro-image lies on the sensor
        let mut rows: Vec<(u32, u32, u32)> = Vec::new();
        for j in 0..ny {
            let ok: Vec<u32> = (0..nx).filter(|&i| px(i, j).is_some_and(inside)).collect();
            if let (Some(&a), Some(&b)) = (ok.first(), ok.last()) {
                rows.push((j, a, b));
            }
        }
        let i0 = rows.iter().map(|r| r.1).max();
        let i1 = rows.iter().map(|r| r.2).min();
        let (Some(i0), Some(i1)) = (i0, i1) else {
            return Err(LightFieldError::param(
                "mla",
                "no micro-image lies wholly on the sensor",
            ));
        };
        if i1 <= i0 || rows.len() < 2 {
            return Err(LightFieldError::param(
                "mla",
                "fewer than 2 × 2 micro-images lie wholly on the sensor",
            ));
        }
        let j0 = rows[0].0;
        let mut list = Vec::new();
        for &(j, _, _) in &rows {
            for i in i0..=i1 {
                let c = px(i, j).expect("checked above");
                list.push([c[1], c[0], f64::from(j - j0), f64::from(i - i0)]);
            }
        }
        let (n_rows, n_cols) = (rows.len(), (i1 - i0 + 1) as usize);
        // mean spacing along a row and between rows
        let first = list[0];
        let row_end = list[n_cols - 1];
        let pitch_x = (row_end[1] - first[1]).hypot(row_end[0] - first[0]) / (n_cols - 1) as f64;
        let last_row_start = list[(n_rows - 1) * n_cols];
        let pitch_y = (last_row_start[0] - first[0]) / (n_rows - 1) as f64;
        Ok(Self {
            pat_type: match mla.lattice {
                Lattice::Rectangular => "rec",
                Lattice::Hexagonal => "hex",
            },
            ptc_mean: [pitch_y, pitch_x],
            list,
            lenses: (n_rows, n_cols),
        })
    }

    /// The `white.json` text.
    pub fn json(&self) -> String {
        let list: Vec<serde_json::Value> = self
            .list
            .iter()
            .map(|&[y, x, ly, lx]| serde_json::json!([y, x, ly as u64, lx as u64]))
            .collect();
        serde_json::to_string(&serde_json::json!({
            "pat_type": self.pat_type,
            "ptc_mean": self.ptc_mean,
            "mic_list": list,
        }))
        .expect("JSON of numbers")
    }
}

/// The `white.json` text of a calibrated decoder.
pub fn white_json(decoder: &Decoder) -> String {
    MicCentres::from_decoder(decoder).json()
}

/// What [`export`] wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PlenoptiCamReport {
    /// Microlens centres in `white.json`.
    pub centres: usize,
    /// Lens rows × columns.
    pub lenses: (usize, usize),
    /// Mean centre spacing along x (px).
    pub pitch_px: f64,
    /// `"rec"` or `"hex"`.
    pub pat_type: &'static str,
}

/// Writes `raw.png`, `raw.tiff`, `white.png`, `white.tiff` and `white.json` into `dir`.
pub fn export(
    raw: &PlanarImage,
    white: &PlanarImage,
    centres: &MicCentres,
    dir: &Path,
) -> Result<PlenoptiCamReport, LightFieldError> {
    if (raw.width, raw.height) != (white.width, white.height) {
        return Err(LightFieldError::shape(
            "white image",
            format!(
                "is {}×{} px, the raw image {}×{} px",
                white.width, white.height, raw.width, raw.height
            ),
        ));
    }
    super::ensure_dir(dir)?;
    let wmax = white
        .data
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0f32, f32::max);
    let scale = if wmax > 0.0 { 1.0 / wmax } else { 1.0 };
    let size = (raw.width, raw.height);
    for (name, img) in [("raw", raw), ("white", white)] {
        let px = rgb16(img, scale);
        write_rgb16(&dir.join(format!("{name}.png")), size, &px)?;
        write_rgb16(&dir.join(format!("{name}.tiff")), size, &px)?;
    }
    write_text(&dir.join("white.json"), &centres.json())?;
    Ok(PlenoptiCamReport {
        centres: centres.list.len(),
        lenses: centres.lenses,
        pitch_px: centres.ptc_mean[1],
        pat_type: centres.pat_type,
    })
}
