//! Helpers shared by the integration tests, one concept per file. A test binary takes them with
//! `mod common;` and uses only some, hence the `dead_code` allowance.
//!
//! - [`paths`]: the crate root, lens files, test data;
//! - [`cli`]: running the `plenosim` binary;
//! - [`commands`]: one helper per command the FPC tests run (design, target, render, truth, depth);
//! - [`cameras`]: lenses, conventional cameras and SPCs built or written for a test;
//! - [`scenes`]: in-memory worlds and scene files;
//! - [`outputs`]: keeping a test's output files (`PLENOSIM_KEEP_OUT`);
//! - [`mosaic`]: synthetic raw/white image pairs of a known light field;
//! - [`strategies`]: proptest strategies for the paper's camera parameters;
//! - [`lanes`]: the vectorised microlens step against the per-sample one, bit for bit;
//! - [`approx`]: comparing computed values;
//! - [`rng`]: small deterministic generators, so tests need no RNG crate.
#![allow(dead_code, unused_imports)]

pub mod approx;
pub mod cameras;
pub mod cli;
pub mod commands;
pub mod lanes;
pub mod mosaic;
pub mod outputs;
pub mod paths;
pub mod rng;
pub mod scenes;
pub mod strategies;

pub use cameras::{conventional, lens, paper_setup, scene_z, spc, write_sironar_spc, SIRONAR};
pub use cli::{assert_ok, command, plenosim, plenosim_in, plenosim_json, plenosim_ok, stderr, BIN};
pub use paths::{lens_dir, lens_files, lens_path, lens_rel, root, scene_data};
pub use scenes::{world, write_star_scene};
