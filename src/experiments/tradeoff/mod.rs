//! Speed against accuracy (issue 6, item 4): for one setup (the Sironar-N SPC focused at 500 mm by
//! default), every knob of the simulation and the measurement is varied on its own, and each
//! variant's wall time (same machine, same run, [`std::time::Instant`]) is set against its error in
//! the measured shift S.
//!
//! ## What is measured
//! Star images at `n_distances` target distances (chosen as in [`super::measure`]) are rendered,
//! decoded and searched for their sharpest shift; S is in the paper's sign.
//! - **error_px** of a variant: mean over the distances of |S_variant(o) − S_reference(o)|, the
//!   reference being the most expensive variant of that knob (named in each row). Eq. 6 is not the
//!   truth for a real lens (the Sironar's spherical aberration moves every measured S by
//!   ≈ −0.03 px), so it is a reference only for the paraxial-model knob, and every row also gives
//!   its mean |S − S_Eq.6(o)| beside.
//! - **time_s**: wall time of the stages the knob acts on, over all distances (the `timed` column
//!   says which: renders + decodes + searches, or searches only, ...; [`Knob::timed`]).
//!
//! ## Knobs ([`Knob`], each variant a [`Setting`])
//! 1. **spp**: samples per pixel of the star images (white image fixed); reference: the largest.
//!    Each pixel's sample stream is the same prefix at every spp (same seed), as in progressive
//!    rendering.
//! 2. **refocus · focus measure**: every [`RefocusMethod`](crate::lightfield::RefocusMethod) ×
//!    [`FocusMeasure`](crate::lightfield::FocusMeasure) on the same light fields (reference spp);
//!    reference: phase-shift + variance of the Laplacian (the harness's choice, and the costlier
//!    refocus).
//! 3. **decode interpolation**: every [`Interpolation`](crate::lightfield::Interpolation) of the
//!    decoder on the same raw images; reference: bicubic.
//! 4. **MLA model**: the same camera with
//!    [`MicrolensModel::Thin`](crate::camera::mla::MicrolensModel::Thin) (an ideal lens at the thick
//!    lens's rear principal plane), white image and stars re-rendered at the base spp with the same
//!    seeds; reference: the thick array. The thin array has one principal plane where the thick has
//!    two t(1 − 1/n) apart, so Eq. 6 predicts S with d + t(1 − 1/n): that predicted difference is
//!    recorded beside the measured one.
//! 5. **trace precision**: the renderer's main-lens block trace in f32
//!    ([`crate::render::RenderSettings::trace_precision`], [`crate::optics::batch::f32x`]) against
//!    the default f64; same sample streams, so only the tracer's rounding differs. Beside it,
//!    [`compare_trace_precision`] traces the camera's own rays in both precisions and gives the
//!    deviation at the target planes in sub-aperture pixels and the trace-only throughput.
//! 6. **main-lens model**: there is no paraxial render mode, so the model side stands in: S from
//!    the paraxial Eq. 6 (time: evaluating it) against the exact-trace measurement at the
//!    reference spp.
//! 7. **diffraction**: off, Airy and HURB at the main lens's stop and the microlenses (550 nm,
//!    [`crate::experiments::diffraction`]) at the base spp with the same seeds and the shared
//!    geometric white image; reference: Airy (the exact Fraunhofer sampling; HURB approximates it).
//!
//! ## Files
//! `settings` (the study's settings), `knob` (knobs, their variants and what each times),
//! `pipeline` (one variant: render → decode → search, timed), `result` (rows against their
//! reference, the cached result), `trace` (f32 against f64 on the camera's rays), `study` (the
//! knobs one after another), `output` (CSV table and chart), `section` (the `REPORT.md` prose).

mod knob;
mod output;
mod pipeline;
mod result;
mod section;
mod settings;
mod study;
mod trace;

pub use knob::{Knob, MainLensModel, Setting};
pub use output::{table, write_outputs, TradeoffFiles};
pub use pipeline::{Stage, Stages};
pub use result::{TradeoffResult, TradeoffRow};
pub use section::section_md;
pub use settings::TradeoffConfig;
pub use study::run_study;
pub use trace::{compare_trace_precision, TraceComparison};

pub use crate::optics::batch::Precision;
