//! The paper's experiments and the report harness. Each experiment is a library function that
//! writes CSV, PNG and a Markdown summary into an output directory and returns a report struct.
//!
//! - [`bias`]: the shift search's bias per refocus method × focus measure, on synthetic light fields.
//! - [`setups`]: the evaluation setups (Sec. 5.2, Tables A10/A11).
//! - [`exp1`]: Experiment I, MICs and the exit pupil (ray tracing).
//! - [`measure`]: rendering + decoding + shift searches feeding Experiments II–V.
//! - [`image_cache`]: a measurement's images rendered one per process (Slurm array tasks).
//! - [`reproduce`]: `plenosim reproduce`, all of it with caching and `REPORT.md`.
//! - [`figure6`]: the paper's Figure 6, X against f_M over the lens collection.
//! - [`fpc`]: focused plenoptic cameras, virtual depth and the exit pupil (Sironar, Batis).
//! - [`fig5`]: the error-model curves of the paper's Fig. 5 (Eqs. 12, 14, 16).
//! - [`exp2`]: Experiment II, measured S vs Eq. 6 and measured o vs Eq. 7.
//! - [`exp3`], [`exp4`]: Experiments III and IV, measured ERR_õ / ERR_S̃ vs Eqs. 13 / 15.
//! - [`exp5`]: Experiment V, Table 2 (Pertuz et al., Eq. 32, fitted).
//! - [`stability`]: where the models stop being trustworthy, per setup.
//! - [`tradeoff`]: speed against accuracy, one knob at a time (time vs error in measured S).
//! - [`diffraction`]: what diffraction changes: refocused-star MTF, small-pixel Experiment II.
//! - [`paper`]: the paper's published summary figures.
//! - [`report`]: shared CSV/Markdown table, plot and file helpers.
//! - [`summary`]: `REPORT.md` with the paper's published figures beside ours.

pub mod bias;
pub mod budget;
pub mod demo;
pub mod diffraction;
pub mod error;
pub mod exp1;
pub mod exp2;
pub mod exp3;
pub mod exp4;
pub mod exp5;
pub mod fig5;
pub mod figure6;
pub mod fpc;
pub mod image_cache;
pub mod measure;
pub mod paper;
pub mod report;
pub mod reproduce;
pub mod setups;
pub mod stability;
pub mod summary;
pub mod tradeoff;

pub use error::ExperimentError;
