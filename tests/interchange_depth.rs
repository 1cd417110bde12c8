//! Ground-truth AOVs: `render --aov depth,normal,object-id` of a `plenosim scene target` plane
//! against the plane's distance from H_scene taken independently of the renderer — the scene
//! file's z minus the camera file's stop_to_sensor_mm minus lens info's h_scene_mm (the layout
//! `scene target` documents); the depth light field of `decode --depth`; the Eq. 6 disparity of
//! that distance; and an interrupted AOV render resumed from its checkpoint, bit for bit.
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use plenosim::camera::{Camera, Sensor};
use plenosim::render::{render_with_aovs, Aov, AovSet, RenderError, RenderSettings, RenderStats};

mod common;
use common::commands::{render, scene_target_sized};
use common::{lens_path, plenosim_json, plenosim_ok, write_sironar_spc};

const STEM: &str = "rodenstock-sironar-n-100mm-f5.6";
const O_MM: f64 = 650.0;

/// A 90 × 90 px SPC of 10 microlenses focused at 500 mm, and a 25 mm plane target O_MM before
/// H_scene (smaller than the field, so some pixels see only the background).
fn setup(dir: &Path) -> (PathBuf, PathBuf) {
    let cam = write_sironar_spc(dir, Sensor::new(90, 90, 0.02).unwrap(), 10);
    let scene = dir.join("plane.toml");
    scene_target_sized(&cam, O_MM, "plane", Some("25"), &scene);
    (cam, scene)
}

/// The plane's distance from H_scene from the files alone (see the module docs).
fn plane_distance_mm(cam: &Path, scene: &Path) -> f64 {
    let scene: toml::Value = toml::from_str(&std::fs::read_to_string(scene).unwrap()).unwrap();
    let z = scene["object"][0]["translate"][2].as_float().unwrap();
    let camera: toml::Value = toml::from_str(&std::fs::read_to_string(cam).unwrap()).unwrap();
    let stop_to_sensor = camera["sensor"]["stop_to_sensor_mm"].as_float().unwrap();
    let focus = camera["lens"]["focus"].as_float().unwrap().to_string();
    let info = plenosim_json(&[
        &"lens",
        &"info",
        &lens_path(STEM),
        &"--focus-mm",
        &focus,
        &"--json",
    ]);
    z - stop_to_sensor - info["h_scene_mm"].as_f64().unwrap()
}

#[test]
fn depth_aov_is_the_plane_distance_and_nan_off_it() {
    let dir = tempfile::tempdir().unwrap();
    let (cam, scene) = setup(dir.path());
    let want = plane_distance_mm(&cam, &scene);
    assert!(
        (want - O_MM).abs() < 1e-6,
        "scene target placed the plane at {want} mm"
    );
    let out = dir.path().join("raw.exr");
    plenosim_ok(&[
        &"render",
        &"--camera",
        &cam,
        &"--scene",
        &scene,
        &"--spp",
        &"2",
        &"--quiet",
        &"--aov",
        &"depth,normal,object-id",
        &"-o",
        &out,
    ]);
    let read = |name: &str, ch: &str| {
        plenosim::render::output::read_exr_channel(&dir.path().join(name), ch).unwrap()
    };
    let (w, h, z) = read("raw.depth.exr", "Z");
    assert_eq!((w, h), (90, 90));
    let hit: Vec<f32> = z.iter().copied().filter(|v| v.is_finite()).collect();
    assert!(
        hit.len() > 500 && hit.len() < z.len(),
        "{} of {} pixels hit",
        hit.len(),
        z.len()
    );
    for v in &hit {
        assert!(
            (f64::from(*v) - want).abs() < 1e-3,
            "depth {v} mm, plane at {want} mm"
        );
    }
    // the same pixels see object 0, with the plane's normal turned toward the camera (−z)
    let (_, _, id) = read("raw.object-id.exr", "ID");
    let (_, _, nz) = read("raw.normal.exr", "Z");
    for ((d, i), n) in z.iter().zip(&id).zip(&nz) {
        assert_eq!(d.is_finite(), i.is_finite());
        if d.is_finite() {
            assert_eq!(*i, 0.0);
            assert!((n + 1.0).abs() < 1e-6, "normal z {n}");
        }
    }
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("raw.exr.json")).unwrap()).unwrap();
    assert_eq!(
        meta["aovs"],
        serde_json::json!(["depth", "normal", "object-id"])
    );

    // decode --depth: every finite depth sample of every view is the plane's distance, and the
    // disparity is Eq. 6 at that distance (from the model, evaluated here)
    let white = dir.path().join("white.exr");
    render(&cam, None, 2, &white);
    let lf = dir.path().join("lf.lf");
    plenosim_ok(&[
        &"decode",
        &out,
        &"--white",
        &white,
        &"--depth",
        &dir.path().join("raw.depth.exr"),
        &"--camera",
        &cam,
        &"-o",
        &lf,
    ]);
    let depth = plenosim::lightfield::LightField::load(&dir.path().join("lf.depth.lf")).unwrap();
    let disp = plenosim::lightfield::LightField::load(&dir.path().join("lf.disparity.lf")).unwrap();
    let camera = Camera::load(&cam).unwrap();
    let s_want = plenosim::model::refocus::shift_px(
        &plenosim::experiments::demo::spc_params(&camera).unwrap(),
        want,
    )
    .unwrap();
    let finite = depth.data().iter().filter(|v| v.is_finite()).count();
    assert!(
        finite > depth.data().len() / 10,
        "{finite} finite depth samples"
    );
    for (d, s) in depth.data().iter().zip(disp.data()) {
        assert_eq!(d.is_finite(), s.is_finite());
        if d.is_finite() {
            assert!((f64::from(*d) - want).abs() < 1e-3, "{d}");
            assert!(
                (f64::from(*s) - s_want).abs() < 1e-4,
                "S {s}, want {s_want}"
            );
        }
    }
}

#[test]
fn an_interrupted_aov_render_resumes_bit_identically() {
    let dir = tempfile::tempdir().unwrap();
    let (cam, scene) = setup(dir.path());
    let camera = Camera::load(&cam).unwrap();
    let world = plenosim::scene::load_scene_file(&scene).unwrap();
    let settings = RenderSettings {
        spp: 2,
        tile_px: 8,
        aovs: AovSet::new([Aov::Depth, Aov::ObjectId]),
        ..RenderSettings::default()
    };
    let never = AtomicBool::new(false);
    let stats = RenderStats::default();
    let (image, aovs) =
        render_with_aovs(&camera, &world, &settings, &|_| {}, &never, &stats).unwrap();
    assert_eq!(aovs.len(), 2);
    assert_eq!((aovs[0].aov, aovs[1].aov), (Aov::Depth, Aov::ObjectId));

    let ckpt = dir.path().join("raw.exr.ckpt");
    let interrupted = RenderSettings {
        checkpoint: Some(ckpt.clone()),
        checkpoint_interval_s: 1e9,
        ..settings.clone()
    };
    let cancel = AtomicBool::new(false);
    let err = render_with_aovs(
        &camera,
        &world,
        &interrupted,
        &|_| cancel.store(true, Ordering::Relaxed),
        &cancel,
        &stats,
    )
    .unwrap_err();
    assert!(matches!(err, RenderError::Interrupted { .. }), "{err}");
    assert!(ckpt.is_file());
    // a checkpoint of a render without AOVs cannot continue one with them
    let plain = RenderSettings {
        aovs: AovSet::none(),
        resume: true,
        ..interrupted.clone()
    };
    assert!(render_with_aovs(&camera, &world, &plain, &|_| {}, &never, &stats).is_err());
    let resumed = RenderSettings {
        resume: true,
        ..interrupted
    };
    let (image2, aovs2) =
        render_with_aovs(&camera, &world, &resumed, &|_| {}, &never, &stats).unwrap();
    assert!(image2 == image, "resumed radiance differs");
    for (a, b) in aovs.iter().zip(&aovs2) {
        let bits = |v: &[[f32; 3]]| v.iter().map(|p| p.map(f32::to_bits)).collect::<Vec<_>>();
        assert_eq!(
            bits(&a.pixels),
            bits(&b.pixels),
            "resumed {} differs",
            a.aov
        );
    }
}
