//! The paper's equations (Michels et al., "Mind the Exit Pupil Gap", Sections 2–4) as small
//! functions with units in their names.
//!
//! # Sign conventions (paper Fig. 2 and Appendix A)
//! - Axial distances, mm, positive toward the sensor.
//! - o (object distance) from the main lens scene-side principal plane H_scene, positive in front
//!   of the lens; i (image distance) and d (H_cam → MLA) from the camera-side principal plane H_cam.
//! - X: signed distance H_cam → exit pupil, positive when the exit pupil is on the sensor side.
//! - S: sub-aperture image shift in pixels between neighbouring sub-aperture images; S = 0 at the
//!   focus distance o_f, S > 0 for o < o_f.
//! - λ = o/o_f.
//!
//! Every function returns `Result<f64, ModelError>`: a pole or an empty domain (o = f_M in α, the
//! pole of o(S), λ ≤ 0, NaN input, …) is a named [`ModelError`], never a silent `inf`/`NaN`.
//!
//! # Files
//! - [`params`]: [`SpcParams`] with Δ, Δ̃ (Eq. 8), o_f.
//! - [`thin_lens`]: Eq. 1.
//! - [`refocus`]: α (3), S(α) (5), S(o) (6), o(S) (7), S̃(o) (9), õ(S) (10).
//! - [`errors`]: ERR_S (11, 12), ERR_õ (13, 14), ERR_S̃ (15, 16).
//! - [`projection`]: d_MLI (20), M_proj (24, 25).
//! - [`hahne`]: Hahne et al.'s chief-ray intersection (17–22).
//! - [`pertuz`]: Pertuz et al. (26–28), the corrected model (30–32), Eq. 33, and the Experiment V fit.

pub mod error;
pub mod errors;
pub mod hahne;
pub mod params;
pub mod pertuz;
pub mod projection;
pub mod refocus;
pub mod thin_lens;

pub use error::ModelError;
pub use params::SpcParams;
