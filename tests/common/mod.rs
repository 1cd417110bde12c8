//! Helpers shared by the integration tests. A test binary takes them with `mod common;`; each uses
//! only some, hence the `dead_code` allowance.
#![allow(dead_code)]
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The crate root (where `lenses/` and `tests/data/` live).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Absolute path of `lenses/STEM.toml`.
pub fn lens_path(stem: &str) -> PathBuf {
    root().join(format!("lenses/{stem}.toml"))
}

/// Runs the `plenosim` binary with `args`.
pub fn plenosim(args: &[&dyn AsRef<OsStr>]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plenosim"))
        .args(args.iter().map(|a| a.as_ref()))
        .output()
        .expect("the plenosim binary runs")
}

/// Runs `plenosim ARGS`, fails the test with its stderr unless it succeeds, and returns stdout.
pub fn plenosim_ok(args: &[&dyn AsRef<OsStr>]) -> Vec<u8> {
    let out = plenosim(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// [`plenosim_ok`] with stdout parsed as JSON.
pub fn plenosim_json(args: &[&dyn AsRef<OsStr>]) -> serde_json::Value {
    serde_json::from_slice(&plenosim_ok(args)).expect("stdout is JSON")
}

/// Builds an in-memory scene from scene-file TOML (paths relative to the working directory).
pub fn world(toml_text: &str) -> plenosim::scene::World {
    plenosim::scene::SceneFile::parse(toml_text, Path::new("<test>"))
        .unwrap()
        .build(Path::new("."), Path::new("<test>"))
        .unwrap()
}

/// A conventional camera (no MLA) with lens `lenses/STEM.toml` focused at `o_f_mm` from H_scene.
pub fn conventional(
    stem: &str,
    o_f_mm: f64,
    f_number: f64,
    sensor: plenosim::camera::Sensor,
) -> plenosim::camera::Camera {
    let rel = PathBuf::from("lenses").join(format!("{stem}.toml"));
    let lens = plenosim::optics::file::load_lens(&root().join(&rel)).expect("lens loads");
    let file = plenosim::camera::conventional_camera(
        rel,
        &lens,
        plenosim::camera::FocusSetting::Distance(o_f_mm),
        None,
        Some(f_number),
        sensor,
    )
    .unwrap();
    plenosim::camera::Camera::from_file(file, &root()).unwrap()
}
