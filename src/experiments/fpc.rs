//! Focused plenoptic cameras in `plenosim reproduce`: the paper's exit-pupil argument carried over
//! to FPCs.
//!
//! For a Keplerian and a Galilean design ([`crate::camera::fpc::design_fpc`], one lens type) around
//! the Sironar-N (exit pupil X ≈ 0.2 mm behind H_cam) and the Batis (X ≈ 44 mm) over one object
//! range, a resolution chart is rendered at several distances inside the range (evenly in 1/o,
//! the ends left out) and at each distance
//! - **v measured**: `fpc depth`'s median virtual depth from the raw and white images
//!   ([`crate::lightfield::fpc::estimate_depth`]);
//! - **v exact**: the real-ray focus ([`crate::camera::fpc::virtual_depth_exact`]);
//! - **v model**: the paraxial image ([`crate::camera::fpc::virtual_depth_model`]).
//!
//! ## Distance from virtual depth, with and without the exit pupil
//! A measured disparity gives t, a point's image separation over the MIC spacing; v = s / (k t − 1)
//! with the MIC magnification k = 1 + B / a_xp, a_xp = d − X the exit pupil → MLA distance
//! ([`crate::camera::fpc`] conventions). The object distance then follows from the main lens's
//! Gaussian equation: image at i = d − s v B from H_cam, o = f_M i / (i − f_M).
//! A model that **ignores the exit pupil** (puts it in the principal plane, X = 0, as the paper's
//! X = 0 SPC models do) takes k_pp = 1 + B / d instead, reads v_pp = s / (k_pp t − 1) from the same
//! t, and o_pp from v_pp. Closed form: 1/v_pp − 1/v = s (k_pp / k − 1)(1 + s / v), with
//! k_pp / k − 1 ≈ −B X / (d a_xp): for X > 0 a Keplerian camera reads v too large, a Galilean one
//! too small; either way the image is put too close to the main lens and the object too far. For
//! X ≈ 0 the two models agree. The report gives the distance error of both models from the measured v, and
//! the closed-form prediction of the pupil-ignoring error (from the paraxial v of the true o).
//!
//! Results are cached per setup like the SPC measurements (`DIR/cache/fpc-*.json`).
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::measure::render_mono_with;
use super::report::{self, fmt_sig, Curve, Panel, Table};
use super::setups::{invalid, HarnessError};
use crate::camera::fpc::{
    design_fpc, virtual_depth_exact, virtual_depth_model, FpcDesignRequest, FpcGeometry,
};
use crate::camera::{Camera, CameraKind, Sensor, TargetKind, TargetPlacement};
use crate::lightfield::fpc::{estimate_depth, DepthOptions};
use crate::optics::batch::Precision;
use crate::render::UniformEmitter;

/// Version of the cached FPC results; bump when their meaning changes.
const FPC_CACHE_VERSION: u32 = 1;

/// Settings of the FPC section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FpcConfig {
    /// Sensor preset.
    pub sensor: String,
    /// Microlenses across (25 px micro-images on either preset below).
    pub microlenses: u32,
    /// Samples per pixel of the chart images.
    pub spp: u32,
    /// Samples per pixel of the white image.
    pub white_spp: u32,
    /// Chart distances per setup (inside the range, evenly in 1/o).
    pub n_distances: usize,
    /// Render seed.
    pub seed: u64,
}

impl FpcConfig {
    /// Quick: `paper-small` (387 px, 15 microlenses), 8 spp, 3 distances (≈ 4 s a setup).
    pub fn quick() -> Self {
        Self {
            sensor: "paper-small".into(),
            microlenses: 15,
            spp: 8,
            white_spp: 8,
            n_distances: 3,
            seed: 7,
        }
    }
    /// Full: `paper` (1161 px, 46 microlenses), 16 spp (white 32), 7 distances.
    pub fn full() -> Self {
        Self {
            sensor: "paper".into(),
            microlenses: 46,
            spp: 16,
            white_spp: 32,
            n_distances: 7,
            seed: 7,
        }
    }
}

/// One FPC setup of the section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FpcSetupSpec {
    /// Short name.
    pub name: &'static str,
    /// Lens file stem in the lenses directory.
    pub lens_stem: &'static str,
    /// f-number (`None`: the lens's nominal one).
    pub f_number: Option<f64>,
    /// Keplerian or Galilean.
    pub kind: CameraKind,
    /// Object range, mm from H_scene.
    pub range_mm: [f64; 2],
}

const SIRONAR: &str = "rodenstock-sironar-n-100mm-f5.6";
const BATIS: &str = "zeiss-batis-85mm-f1.8";

/// The four setups: Keplerian and Galilean around the Sironar-N (f/5.6, small X) and the Batis
/// (f/2.8, large X; at its nominal f/1.85 the small sensor's field clips the axial beam), all for
/// 400–1000 mm.
pub const FPC_SETUPS: [FpcSetupSpec; 4] = [
    FpcSetupSpec {
        name: "sironar-keplerian",
        lens_stem: SIRONAR,
        f_number: None,
        kind: CameraKind::FpcKeplerian,
        range_mm: [400.0, 1000.0],
    },
    FpcSetupSpec {
        name: "sironar-galilean",
        lens_stem: SIRONAR,
        f_number: None,
        kind: CameraKind::FpcGalilean,
        range_mm: [400.0, 1000.0],
    },
    FpcSetupSpec {
        name: "batis-keplerian",
        lens_stem: BATIS,
        f_number: Some(2.8),
        kind: CameraKind::FpcKeplerian,
        range_mm: [400.0, 1000.0],
    },
    FpcSetupSpec {
        name: "batis-galilean",
        lens_stem: BATIS,
        f_number: Some(2.8),
        kind: CameraKind::FpcGalilean,
        range_mm: [400.0, 1000.0],
    },
];

/// The paraxial geometry the distance models use (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FpcModelGeometry {
    /// Image-side sign s (+1 Keplerian, −1 Galilean).
    pub sign: f64,
    /// f_M, mm.
    pub f_main_mm: f64,
    /// X: exit pupil behind H_cam, mm.
    pub x_mm: f64,
    /// d: H_cam → MLA front principal plane, mm.
    pub d_mm: f64,
    /// B: microlens rear principal plane → sensor, mm.
    pub b_mm: f64,
}

impl FpcModelGeometry {
    /// k = 1 + B / (d − X), the MIC magnification from the exit pupil.
    pub fn k(&self) -> f64 {
        1.0 + self.b_mm / (self.d_mm - self.x_mm)
    }
    /// k_pp = 1 + B / d: the same with the exit pupil put in H_cam.
    pub fn k_principal_plane(&self) -> f64 {
        1.0 + self.b_mm / self.d_mm
    }
    /// Object distance (from H_scene) whose Gaussian image has virtual depth `v`; `None` when the
    /// image lies within f_M of H_cam (no real object).
    pub fn distance_of_v(&self, v: f64) -> Option<f64> {
        let i = self.d_mm - self.sign * v * self.b_mm;
        let f = self.f_main_mm;
        (i > f && v.is_finite()).then(|| f * i / (i - f))
    }
    /// Gaussian virtual depth of an object `o_mm` from H_scene.
    pub fn v_of_distance(&self, o_mm: f64) -> f64 {
        let f = self.f_main_mm;
        let i = f * o_mm / (o_mm - f);
        self.sign * (self.d_mm - i) / self.b_mm
    }
    /// The virtual depth a pupil-ignoring model reads where the exit-pupil model reads `v`: the
    /// same ratio t = (1 + s / v) / k, inverted with k_pp.
    pub fn v_principal_plane(&self, v: f64) -> f64 {
        let t = (1.0 + self.sign / v) / self.k();
        self.sign / (self.k_principal_plane() * t - 1.0)
    }
    /// Closed-form relative distance error of the pupil-ignoring model at `o_mm` (noise-free v).
    pub fn predicted_principal_plane_error(&self, o_mm: f64) -> Option<f64> {
        let v_pp = self.v_principal_plane(self.v_of_distance(o_mm));
        Some(self.distance_of_v(v_pp)? / o_mm - 1.0)
    }
}

/// One chart distance.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FpcPoint {
    /// Chart distance, mm from H_scene.
    pub o_mm: f64,
    /// `fpc depth` median (`None`: nothing matched).
    pub v_measured: Option<f64>,
    /// Micro-images with a depth.
    pub micro_images_with_depth: usize,
    /// Real-ray virtual depth.
    pub v_exact: f64,
    /// Paraxial virtual depth.
    pub v_model: f64,
    /// Distance from the measured v, exit-pupil model (mm).
    pub o_exit_pupil_mm: Option<f64>,
    /// Distance from the measured v, pupil-ignoring model (mm).
    pub o_principal_plane_mm: Option<f64>,
    /// Closed-form relative error of the pupil-ignoring model.
    pub predicted_principal_plane_error: Option<f64>,
}

impl FpcPoint {
    /// (v_measured / v_exact − 1).
    pub fn measured_vs_exact(&self) -> Option<f64> {
        Some(self.v_measured? / self.v_exact - 1.0)
    }
    /// Relative distance error of the exit-pupil model from the measured v.
    pub fn exit_pupil_error(&self) -> Option<f64> {
        Some(self.o_exit_pupil_mm? / self.o_mm - 1.0)
    }
    /// Relative distance error of the pupil-ignoring model from the measured v.
    pub fn principal_plane_error(&self) -> Option<f64> {
        Some(self.o_principal_plane_mm? / self.o_mm - 1.0)
    }
}

/// One setup's results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FpcSetupResult {
    /// Setup name.
    pub name: String,
    /// Kind name.
    pub kind: String,
    /// Paraxial geometry of the models.
    pub geometry: FpcModelGeometry,
    /// Designed virtual depth at near / far.
    pub v_near_far: [f64; 2],
    /// The chart distances.
    pub points: Vec<FpcPoint>,
    /// Wall time rendering (s).
    pub render_s: f64,
    /// Wall time estimating depth (s).
    pub depth_s: f64,
}

/// The section's outcome.
#[derive(Debug, Clone, Serialize)]
pub struct FpcReport {
    /// Per setup.
    pub setups: Vec<FpcSetupResult>,
    /// Setups that failed, with the reason.
    pub failed: Vec<(String, String)>,
    /// Files written (CSV, PNGs).
    pub files: Vec<PathBuf>,
}

fn cam_err(setup: &str, source: crate::camera::CameraError) -> HarnessError {
    HarnessError::Camera {
        setup: setup.to_string(),
        source: Box::new(source),
    }
}

/// Chart distances inside `range` evenly in 1/o, ends left out.
pub fn chart_distances_mm(range: [f64; 2], n: usize) -> Vec<f64> {
    let (u0, u1) = (1.0 / range[0], 1.0 / range[1]);
    (1..=n)
        .map(|q| 1.0 / (u0 + (u1 - u0) * q as f64 / (n + 1) as f64))
        .collect()
}

/// Designs, renders and measures one setup.
pub fn measure_fpc_setup(
    spec: &FpcSetupSpec,
    lenses_dir: &Path,
    cfg: &FpcConfig,
    progress: &dyn Fn(&str),
) -> Result<FpcSetupResult, HarnessError> {
    let name = spec.name;
    let sensor = Sensor::preset(&cfg.sensor).map_err(|e| cam_err(name, e))?;
    let lens_file = PathBuf::from(format!("{}.toml", spec.lens_stem));
    let lens = crate::optics::file::load_lens(&lenses_dir.join(&lens_file))?;
    let mut req = FpcDesignRequest::new(
        lens_file,
        lens,
        spec.kind,
        spec.range_mm[0],
        spec.range_mm[1],
        sensor,
        cfg.microlenses,
    );
    req.f_number = spec.f_number;
    let design = design_fpc(&req).map_err(|e| cam_err(name, e))?;
    let camera =
        Camera::from_file(design.file.clone(), lenses_dir).map_err(|e| cam_err(name, e))?;
    let g = FpcGeometry::of(&camera).map_err(|e| cam_err(name, e))?;
    let fo = &camera.first_order;
    let geometry = FpcModelGeometry {
        sign: g.sign(),
        f_main_mm: fo.efl_mm,
        x_mm: fo.x_mm,
        d_mm: g.front_principal_z_mm - fo.h_cam_z_mm,
        b_mm: g.b_mm,
    };
    let t0 = Instant::now();
    progress(&format!("{name}: white image ({} spp)", cfg.white_spp));
    let white = render_mono_with(
        &camera,
        &UniformEmitter([1.0; 3]),
        cfg.white_spp,
        cfg.seed,
        Precision::F64,
    )?;
    let mut render_s = t0.elapsed().as_secs_f64();
    let mut depth_s = 0.0;
    let opts = DepthOptions::default();
    let mut points = Vec::new();
    let distances = chart_distances_mm(spec.range_mm, cfg.n_distances);
    for (q, &o) in distances.iter().enumerate() {
        progress(&format!(
            "{name}: chart {}/{} at {o:.1} mm ({} spp)",
            q + 1,
            distances.len(),
            cfg.spp
        ));
        let t = Instant::now();
        let scene_file = camera
            .target_scene(&TargetPlacement {
                kind: TargetKind::ResolutionChart,
                object_mm: o,
                size_mm: None,
                offset_mm: [0.0; 2],
            })
            .map_err(|e| invalid(format!("{name}: chart at {o} mm"), e.to_string()))?;
        let label = Path::new("<fpc chart>");
        let world = scene_file.build(Path::new("."), label)?;
        let raw = render_mono_with(
            &camera,
            &world,
            cfg.spp,
            cfg.seed + 1 + q as u64,
            Precision::F64,
        )?;
        render_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let (est, _) = estimate_depth(&camera, &raw, &white, &opts)?;
        depth_s += t.elapsed().as_secs_f64();
        let v_exact = virtual_depth_exact(&camera, o).map_err(|e| cam_err(name, e))?;
        let (v_model, _) = virtual_depth_model(&camera, o).map_err(|e| cam_err(name, e))?;
        let v = est.virtual_depth_median;
        points.push(FpcPoint {
            o_mm: o,
            v_measured: v,
            micro_images_with_depth: est.micro_images_with_depth,
            v_exact,
            v_model,
            o_exit_pupil_mm: v.and_then(|v| geometry.distance_of_v(v)),
            o_principal_plane_mm: v
                .and_then(|v| geometry.distance_of_v(geometry.v_principal_plane(v))),
            predicted_principal_plane_error: geometry.predicted_principal_plane_error(o),
        });
    }
    Ok(FpcSetupResult {
        name: name.to_string(),
        kind: spec.kind.name().to_string(),
        geometry,
        v_near_far: design.v_near_far,
        points,
        render_s,
        depth_s,
    })
}

fn hash_key(parts: &impl Serialize) -> Result<String, HarnessError> {
    use sha2::{Digest, Sha256};
    let json = serde_json::to_string(parts).map_err(|e| invalid("cache key", e.to_string()))?;
    let digest = Sha256::digest(json.as_bytes());
    Ok(digest.iter().take(8).map(|b| format!("{b:02x}")).collect())
}

/// Runs every setup of [`FPC_SETUPS`] (loading cached results from `cache_dir`), writes the CSV
/// and plots into `out_dir`; `cached` collects `fpc:NAME` for every result loaded from the cache.
pub fn run(
    cfg: &FpcConfig,
    lenses_dir: &Path,
    cache_dir: &Path,
    out_dir: &Path,
    progress: &dyn Fn(&str),
    cached: &mut Vec<String>,
) -> Result<FpcReport, HarnessError> {
    report::ensure_dir(cache_dir)?;
    report::ensure_dir(out_dir)?;
    let mut setups = Vec::new();
    let mut failed = Vec::new();
    for spec in &FPC_SETUPS {
        let key = hash_key(&(FPC_CACHE_VERSION, spec, cfg))?;
        let path = cache_dir.join(format!("fpc-{}-{key}.json", spec.name));
        if let Some(r) = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str::<FpcSetupResult>(&t).ok())
        {
            progress(&format!("[fpc] {}: cached", spec.name));
            cached.push(format!("fpc:{}", spec.name));
            setups.push(r);
            continue;
        }
        let line = |l: &str| progress(&format!("[fpc] {l}"));
        match measure_fpc_setup(spec, lenses_dir, cfg, &line) {
            Ok(r) => {
                let json = serde_json::to_vec_pretty(&r)
                    .map_err(|e| invalid(path.display().to_string(), e.to_string()))?;
                report::write_atomic(&path, &json)?;
                setups.push(r);
            }
            Err(e) => {
                progress(&format!("[fpc] {}: failed: {e}", spec.name));
                failed.push((spec.name.to_string(), e.to_string()));
            }
        }
    }
    let files = write_outputs(&setups, out_dir)?;
    Ok(FpcReport {
        setups,
        failed,
        files,
    })
}

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{:+.2}", 100.0 * v))
}

fn points_table(setups: &[FpcSetupResult]) -> Result<Table, HarnessError> {
    let mut t = Table::new(
        "fpc",
        &[
            "setup",
            "X (mm)",
            "o (mm)",
            "v measured",
            "v exact",
            "v model",
            "measured vs exact (%)",
            "o error, exit-pupil model (%)",
            "o error, pupil ignored (%)",
            "pupil ignored, closed form (%)",
            "micro-images",
        ],
    );
    for s in setups {
        for p in &s.points {
            t.push(vec![
                s.name.clone(),
                fmt_sig(s.geometry.x_mm, 4),
                format!("{:.1}", p.o_mm),
                p.v_measured.map_or("–".into(), |v| format!("{v:.4}")),
                format!("{:.4}", p.v_exact),
                format!("{:.4}", p.v_model),
                pct(p.measured_vs_exact()),
                pct(p.exit_pupil_error()),
                pct(p.principal_plane_error()),
                pct(p.predicted_principal_plane_error),
                p.micro_images_with_depth.to_string(),
            ])?;
        }
    }
    Ok(t)
}

fn mean_abs(v: impl Iterator<Item = Option<f64>>) -> Option<f64> {
    let v: Vec<f64> = v.flatten().collect();
    (!v.is_empty()).then(|| v.iter().map(|x| x.abs()).sum::<f64>() / v.len() as f64)
}

fn summary_table(setups: &[FpcSetupResult]) -> Result<Table, HarnessError> {
    let mut t = Table::new(
        "fpc_summary",
        &[
            "setup",
            "X (mm)",
            "k = 1 + B/(d − X)",
            "k_pp = 1 + B/d",
            "mean |v meas / v exact − 1| (%)",
            "mean |Δo/o| exit-pupil model (%)",
            "mean |Δo/o| pupil ignored (%)",
            "closed form (%)",
        ],
    );
    let m = |v: Option<f64>| v.map_or("–".into(), |v| format!("{:.2}", 100.0 * v));
    for s in setups {
        let p = &s.points;
        t.push(vec![
            s.name.clone(),
            fmt_sig(s.geometry.x_mm, 4),
            format!("{:.5}", s.geometry.k()),
            format!("{:.5}", s.geometry.k_principal_plane()),
            m(mean_abs(p.iter().map(FpcPoint::measured_vs_exact))),
            m(mean_abs(p.iter().map(FpcPoint::exit_pupil_error))),
            m(mean_abs(p.iter().map(FpcPoint::principal_plane_error))),
            m(mean_abs(
                p.iter().map(|p| p.predicted_principal_plane_error),
            )),
        ])?;
    }
    Ok(t)
}

/// One plot panel per setup over o (mm): its `curves` and measured `points`.
fn setup_panels(
    setups: &[FpcSetupResult],
    y_label: &str,
    curves: &dyn Fn(&FpcSetupResult) -> Vec<Curve>,
    points: &dyn Fn(&FpcSetupResult) -> Vec<(f64, f64)>,
) -> Vec<Panel> {
    setups
        .iter()
        .map(|s| Panel {
            title: format!("{} (X = {:.1} mm)", s.name, s.geometry.x_mm),
            x_label: "o (mm)".into(),
            y_label: y_label.into(),
            curves: curves(s),
            points: points(s),
        })
        .collect()
}

/// Writes `fpc.csv`, `fpc_virtual_depth.png` and `fpc_distance_error.png` into `dir`.
pub fn write_outputs(setups: &[FpcSetupResult], dir: &Path) -> Result<Vec<PathBuf>, HarnessError> {
    report::ensure_dir(dir)?;
    let csv = dir.join("fpc.csv");
    points_table(setups)?.write_csv(&csv)?;
    let mut files = vec![csv];
    if setups.is_empty() {
        return Ok(files);
    }
    let dense = |s: &FpcSetupResult, f: &dyn Fn(f64) -> Option<f64>| -> Vec<(f64, Option<f64>)> {
        let (lo, hi) = (
            s.points.first().map_or(0.0, |p| p.o_mm),
            s.points.last().map_or(1.0, |p| p.o_mm),
        );
        (0..=40)
            .map(|q| {
                let o = lo + (hi - lo) * f64::from(q) / 40.0;
                (o, f(o))
            })
            .collect()
    };
    let v_panels = setup_panels(
        setups,
        "virtual depth v",
        &|s| {
            vec![
                Curve {
                    label: "paraxial (v model)".into(),
                    rgb: (31, 119, 180),
                    samples: dense(s, &|o| Some(s.geometry.v_of_distance(o))),
                },
                Curve {
                    label: "real rays (v exact)".into(),
                    rgb: (214, 39, 40),
                    samples: s.points.iter().map(|p| (p.o_mm, Some(p.v_exact))).collect(),
                },
            ]
        },
        &|s| {
            s.points
                .iter()
                .filter_map(|p| Some((p.o_mm, p.v_measured?)))
                .collect()
        },
    );
    let v_png = dir.join("fpc_virtual_depth.png");
    report::plot_panels(
        &v_png,
        "FPC virtual depth: fpc depth (points) against paraxial and real-ray truth",
        &v_panels,
    )?;
    files.push(v_png);
    let e_panels = setup_panels(
        setups,
        "Δo/o (%)",
        &|s| {
            vec![
                Curve {
                    label: "pupil ignored, closed form".into(),
                    rgb: (214, 39, 40),
                    samples: dense(s, &|o| {
                        s.geometry
                            .predicted_principal_plane_error(o)
                            .map(|e| 100.0 * e)
                    }),
                },
                Curve {
                    label: "exit-pupil model, measured v".into(),
                    rgb: (31, 119, 180),
                    samples: s
                        .points
                        .iter()
                        .map(|p| (p.o_mm, p.exit_pupil_error().map(|e| 100.0 * e)))
                        .collect(),
                },
            ]
        },
        &|s| {
            s.points
                .iter()
                .filter_map(|p| Some((p.o_mm, 100.0 * p.principal_plane_error()?)))
                .collect()
        },
    );
    let e_png = dir.join("fpc_distance_error.png");
    report::plot_panels(
        &e_png,
        "FPC distance from virtual depth: exit pupil vs pupil ignored (points: pupil ignored, measured v)",
        &e_panels,
    )?;
    files.push(e_png);
    Ok(files)
}

/// The REPORT.md section.
pub fn section_md(r: &FpcReport, cfg: &FpcConfig, out: &Path) -> Result<String, HarnessError> {
    let links = report::file_links(&r.files, out);
    let pngs: String = r
        .files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "png"))
        .map(|f| format!("\n\n![FPC]({})", report::rel_link(f, out)))
        .collect();
    let failed = if r.failed.is_empty() {
        String::new()
    } else {
        format!(
            "\n\nFailed: {}",
            r.failed
                .iter()
                .map(|(n, e)| format!("`{n}` ({e})"))
                .collect::<Vec<_>>()
                .join("; ")
        )
    };
    Ok(format!(
        "Keplerian and Galilean FPCs (one lens type, hexagonal) designed for 400–1000 mm around the \
         Sironar-N (f/5.6, small X) and the Batis (f/2.8, large X) on `{}` with {} microlenses \
         across; a resolution chart at {} distances per design (evenly in 1/o inside the range), \
         {} spp (white {} spp). *v measured* is `fpc depth`'s median over micro-images, *v exact* \
         the real-ray focus, *v model* the paraxial image. The distance columns turn the measured v \
         into o with the main lens's Gaussian equation, once with the MIC magnification from the \
         exit pupil (k = 1 + B/(d − X)) and once with the exit pupil put in the principal plane \
         (k_pp = 1 + B/d); *closed form* is the pupil-ignoring error predicted from X alone. As for \
         the SPC, ignoring the exit pupil costs nothing for the Sironar and several percent of the \
         distance for the Batis.{failed}\n\n{}\n\n{}\n\n{}{pngs}",
        cfg.sensor,
        cfg.microlenses,
        cfg.n_distances,
        cfg.spp,
        cfg.white_spp,
        links.join(" · "),
        summary_table(&r.setups)?.to_markdown(),
        points_table(&r.setups)?.to_markdown(),
    ))
}
