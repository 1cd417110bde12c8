//! Ground-truth depth and disparity light fields.
//!
//! The renderer's depth AOV ([`crate::render::aov`]: per sensor pixel the axial distance o from
//! H_scene, mm, NaN where no sample hit an object) is decoded like a raw image, with the same
//! calibrated [`Decoder`] but without white normalisation, giving per view `(k, l)` and microlens
//! `(i, j)` the depth of what that sample sees. Interpolated decoding weights only the finite
//! neighbours (the depth and a 0/1 coverage mask are decoded separately and divided), and a
//! sample less than half covered by finite pixels is NaN.
//!
//! [`disparity_field`] turns depth into the paper's shift **S(o)** (Eq. 6, px between
//! neighbouring views, S = 0 at the focus distance, S > 0 nearer): the disparity of that sample.
//! A point at o is sharp in [`crate::lightfield::Refocuser`] at light-field shift −S(o) on raw
//! pixel indices (each microlens inverts; see `experiments::demo`).
use super::{Decoder, LightField, LightFieldError, PlanarImage};
use crate::model::{refocus::shift_px, SpcParams};

/// Reads the depth AOV file `NAME.depth.exr` (channel `Z`) as a one-channel image.
pub fn load_depth_exr(path: &std::path::Path) -> Result<PlanarImage, LightFieldError> {
    let (w, h, z) = crate::render::output::read_exr_channel(path, "Z")
        .map_err(|e| LightFieldError::file(path, e))?;
    PlanarImage::new(w, h, 1, z)
}

/// Decodes a one-channel depth image (mm, NaN where unknown) with `decoder`'s geometry and no
/// white normalisation (see the module docs).
pub fn decode_depth(decoder: &Decoder, depth: &PlanarImage) -> Result<LightField, LightFieldError> {
    if depth.channels != 1 {
        return Err(LightFieldError::shape(
            "depth image",
            format!("has {} channels, need 1", depth.channels),
        ));
    }
    let filled: Vec<f32> = depth
        .data
        .iter()
        .map(|&z| if z.is_finite() { z } else { 0.0 })
        .collect();
    let mask: Vec<f32> = depth
        .data
        .iter()
        .map(|&z| if z.is_finite() { 1.0 } else { 0.0 })
        .collect();
    let plain = decoder.unnormalised();
    let num = plain.decode(&PlanarImage::new(depth.width, depth.height, 1, filled)?)?;
    let den = plain.decode(&PlanarImage::new(depth.width, depth.height, 1, mask)?)?;
    let mut out = num;
    for (z, &w) in out.data_mut().iter_mut().zip(den.data()) {
        *z = if w >= 0.5 { *z / w } else { f32::NAN };
    }
    Ok(out)
}

/// Per sample, S(o) of Eq. 6 (px) for the depth o of `depth` (mm from H_scene; +∞ gives S(∞));
/// NaN where the depth is NaN or outside Eq. 6's domain (o ≤ 0, or at its pole).
pub fn disparity_field(depth: &LightField, cam: &SpcParams) -> Result<LightField, LightFieldError> {
    cam.validate()
        .map_err(|e| LightFieldError::param("camera", e.to_string()))?;
    let mut out = depth.clone();
    for v in out.data_mut() {
        let o = f64::from(*v);
        *v = if o > 0.0 {
            shift_px(cam, o).map_or(f32::NAN, |s| s as f32)
        } else {
            f32::NAN
        };
    }
    Ok(out)
}

/// The companion file of a light-field output: `lf.lf` → `lf.<what>.lf` (same format).
pub fn companion_path(output: &std::path::Path, what: &str) -> std::path::PathBuf {
    match output.extension().and_then(|e| e.to_str()) {
        Some(ext) => output.with_extension(format!("{what}.{ext}")),
        None => crate::fsutil::with_suffix(output, &format!(".{what}")),
    }
}
