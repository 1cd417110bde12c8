//! Light-field pipeline: decode raw SPC images, refocus, focus measures, shift search.
//!
//! ## Conventions
//! - Integer parameterisation `L(i, j, k, l)` as in the paper (Sec. 2.2, after Dansereau et al.):
//!   `i, j` are the spatial indices (one per microlens; `i` along sensor columns / +x, `j` along
//!   sensor rows / +y), `k, l` the angular indices (one per pixel under a microlens; `k` along +x,
//!   `l` along +y). The centre view is `(kc, lc) = ((n_k − 1)/2, (n_l − 1)/2)`.
//! - Pixel centres sit at integer coordinates: pixel `x` covers `[x − 0.5, x + 0.5]`.
//! - Refocus sign (paper Eq. 4–5): the image refocused at sub-aperture shift `S` (pixels between
//!   neighbouring views) is
//!   `E_S(i, j) = mean_{k,l} L(i + S·(k − kc), j + S·(l − lc), k, l)`,
//!   i.e. view `(k, l)` is sampled at a position displaced by `S·(k − kc, l − lc)` from the centre view.
//!   A scene point whose image moves by `+D` px per view step (`L(i, j, k, l) = T(i − D(k − kc), …)`)
//!   is sharp at `S = D`. `S = Δ·(1 − 1/α)` (Eq. 5).
//! - Colour data is planar (one plane per channel), `f32`, linear.
//!
//! Modules: [`image`] (2D planar images, EXR/PNG I/O), [`field`] (the 4D [`LightField`] and its
//! storage), [`decode`] (white normalisation, MIC grid, extraction), [`depth`] (ground-truth
//! depth and disparity light fields), [`export`] (files other tools read: HCI benchmark,
//! PlenoptiCam, LF Toolbox ESLF, plenpy), [`refocus`] (shift-and-sum,
//! bilinear and Fourier phase-shift), [`focus`] (focus measures), [`search`] (shift search and the
//! inverse stack search), [`synthetic`] (analytic test light fields). The focus-measure bias study
//! on synthetic light fields is an experiment: [`crate::experiments::bias`].

pub mod decode;
pub mod depth;
pub mod exact_disparity;
pub mod export;
pub mod field;
pub mod focus;
pub mod fpc;
pub mod image;
pub mod refocus;
pub mod search;
pub mod synthetic;

pub use decode::{DecodeOptions, Decoder, Interpolation, MicGrid};
pub use field::LightField;
pub use focus::FocusMeasure;
pub use image::PlanarImage;
pub use refocus::{RefocusMethod, Refocuser};
pub use search::{
    search_shift, sharpest_of_stack, sharpest_of_stack_prefiltered, SearchOptions, ShiftEstimate,
    ShiftRange, StackPick,
};

use std::path::PathBuf;

/// Errors of the light-field pipeline. Each names the file or the field and the reason.
#[derive(Debug, thiserror::Error)]
pub enum LightFieldError {
    /// A shape or size does not match what the operation needs.
    #[error("{what}: {reason}")]
    Shape {
        /// The object or field concerned (e.g. "light field", "white image").
        what: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A parameter value is invalid (NaN, empty range, out of bounds).
    #[error("invalid parameter `{name}`: {reason}")]
    Parameter {
        /// Parameter name.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        reason: String,
    },
    /// Microlens-image-centre detection failed.
    #[error("MIC detection: {0}")]
    MicDetection(String),
}

impl LightFieldError {
    pub(crate) fn shape(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Shape {
            what: what.into(),
            reason: reason.into(),
        }
    }
    pub(crate) fn param(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Parameter {
            name: name.into(),
            reason: reason.into(),
        }
    }
    pub(crate) fn file(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Self::File {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
}
