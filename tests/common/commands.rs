//! One helper per `plenosim` command the FPC and interchange tests run, so each test names only
//! what differs: `camera design --kind fpc-…`, `scene target`, `render` (scene or white, with
//! extra options), `camera truth` and `fpc depth`. Each fails the test with the command's stderr
//! unless it succeeds.
use std::ffi::OsStr;
use std::path::Path;

use super::cli::{plenosim_json, plenosim_ok};
use super::paths::lens_path;

/// An FPC design request: the lens (stem in `lenses/`), f-number, kind, range, sensor preset,
/// microlenses across and lens types.
#[derive(Debug, Clone, Copy)]
pub struct FpcDesign<'a> {
    /// Lens file stem, e.g. `zeiss-batis-85mm-f1.8`.
    pub lens: &'a str,
    /// `--f-number` (`None`: the lens's nominal one).
    pub f_number: Option<&'a str>,
    /// `fpc-keplerian` or `fpc-galilean`.
    pub kind: &'a str,
    /// `NEAR:FAR` in mm.
    pub range_mm: &'a str,
    /// Sensor preset.
    pub sensor: &'a str,
    /// Microlenses across.
    pub microlenses: &'a str,
    /// 1 or 3.
    pub lens_types: &'a str,
}

impl<'a> FpcDesign<'a> {
    /// The design: Batis at f/2.8 for 400–1000 mm on `paper-small` with 15 microlenses
    /// across (25 px micro-images), one lens type.
    pub fn batis(kind: &'a str) -> Self {
        Self {
            lens: "zeiss-batis-85mm-f1.8",
            f_number: Some("2.8"),
            kind,
            range_mm: "400:1000",
            sensor: "paper-small",
            microlenses: "15",
            lens_types: "1",
        }
    }

    /// The argument list of `camera design` for this request, writing `out`.
    pub fn args(&self, out: &Path) -> Vec<std::ffi::OsString> {
        let mut a: Vec<std::ffi::OsString> = vec!["camera".into(), "design".into()];
        let mut push = |k: &str, v: &dyn AsRef<OsStr>| {
            a.push(k.into());
            a.push(v.as_ref().to_os_string());
        };
        push("--kind", &self.kind);
        push("--lens", &lens_path(self.lens));
        if let Some(n) = self.f_number {
            push("--f-number", &n);
        }
        push("--depth-range-mm", &self.range_mm);
        push("--sensor", &self.sensor);
        push("--microlenses", &self.microlenses);
        push("--lens-types", &self.lens_types);
        push("-o", &out);
        a
    }

    /// Runs `camera design … -o OUT --json` and returns the design JSON.
    pub fn run(&self, out: &Path) -> serde_json::Value {
        let mut a = self.args(out);
        a.push("--json".into());
        let refs: Vec<&dyn AsRef<OsStr>> = a.iter().map(|s| s as &dyn AsRef<OsStr>).collect();
        plenosim_json(&refs)
    }
}

/// `scene target --camera CAM --object-mm O --kind KIND -o OUT`.
pub fn scene_target(camera: &Path, object_mm: f64, kind: &str, out: &Path) {
    scene_target_sized(camera, object_mm, kind, None, out);
}

/// `scene target --camera CAM --object-mm O --kind KIND [--size-mm S] -o OUT`.
pub fn scene_target_sized(
    camera: &Path,
    object_mm: f64,
    kind: &str,
    size_mm: Option<&str>,
    out: &Path,
) {
    let o = object_mm.to_string();
    let mut a: Vec<&dyn AsRef<OsStr>> = vec![
        &"scene",
        &"target",
        &"--camera",
        &camera,
        &"--object-mm",
        &o,
        &"--kind",
        &kind,
    ];
    if let Some(size) = &size_mm {
        a.push(&"--size-mm");
        a.push(size);
    }
    a.extend([&"-o" as &dyn AsRef<OsStr>, &out]);
    plenosim_ok(&a);
}

/// `render --camera CAM (--scene SCENE | --white) --spp N -o OUT --quiet`.
pub fn render(camera: &Path, scene: Option<&Path>, spp: u32, out: &Path) {
    render_with(camera, scene, spp, &[], out);
}

/// [`render`] with `extra` options (e.g. `["--aov", "depth"]`).
pub fn render_with(camera: &Path, scene: Option<&Path>, spp: u32, extra: &[&str], out: &Path) {
    let spp = spp.to_string();
    let mut a: Vec<&dyn AsRef<OsStr>> = vec![&"render", &"--camera", &camera];
    match &scene {
        Some(s) => {
            a.push(&"--scene");
            a.push(s);
        }
        None => a.push(&"--white"),
    }
    a.extend([&"--spp" as &dyn AsRef<OsStr>, &spp, &"-o", &out, &"--quiet"]);
    a.extend(extra.iter().map(|e| e as &dyn AsRef<OsStr>));
    plenosim_ok(&a);
}

/// `decode RAW --white WHITE --depth DEPTH [EXTRA…] -o OUT` (a depth light field).
pub fn decode_depth(raw: &Path, white: &Path, depth: &Path, extra: &[&str], out: &Path) {
    let mut a: Vec<&dyn AsRef<OsStr>> =
        vec![&"decode", &raw, &"--white", &white, &"--depth", &depth];
    a.extend(extra.iter().map(|e| e as &dyn AsRef<OsStr>));
    a.extend([&"-o" as &dyn AsRef<OsStr>, &out]);
    plenosim_ok(&a);
}

/// `camera truth CAM --object-mm O --json`.
pub fn camera_truth(camera: &Path, object_mm: f64) -> serde_json::Value {
    plenosim_json(&[
        &"camera",
        &"truth",
        &camera,
        &"--object-mm",
        &object_mm.to_string(),
        &"--json",
    ])
}

/// `fpc depth RAW --white WHITE --camera CAM --json [-o MAP]`.
pub fn fpc_depth(raw: &Path, white: &Path, camera: &Path, map: Option<&Path>) -> serde_json::Value {
    let mut a: Vec<&dyn AsRef<OsStr>> = vec![
        &"fpc",
        &"depth",
        &raw,
        &"--white",
        &white,
        &"--camera",
        &camera,
        &"--json",
    ];
    if let Some(m) = &map {
        a.push(&"-o");
        a.push(m);
    }
    plenosim_json(&a)
}
