//! `export hci` / `plenopticam` / `lftoolbox` / `plenpy` through the binary: the PFM byte layout
//! against a file written out by hand, the `parameters.cfg` keys of the HCI benchmark's
//! `file_io.read_parameters`, one view PNG per view, PlenoptiCam's `white.json` layout, and the
//! ESLF and mosaic sizes.
use std::path::{Path, PathBuf};

use plenosim::camera::Sensor;

mod common;
use common::commands::{decode_depth, render, render_with, scene_target_sized};
use common::{plenosim_ok, write_sironar_spc};

#[test]
fn pfm_is_bottom_up_little_endian_with_negative_scale() {
    // 3 × 2 map, rows top to bottom: [1, 2, 3], [4, 5, 6]; written by hand: header, then the
    // bottom row first, each f32 little-endian (1.0 = 00 00 80 3F, 2.0 = 00 00 00 40, ...)
    let mut want = b"Pf\n3 2\n-1\n".to_vec();
    for v in [
        [0x00, 0x00, 0x80, 0x40], // 4.0
        [0x00, 0x00, 0xA0, 0x40], // 5.0
        [0x00, 0x00, 0xC0, 0x40], // 6.0
        [0x00, 0x00, 0x80, 0x3F], // 1.0
        [0x00, 0x00, 0x00, 0x40], // 2.0
        [0x00, 0x00, 0x40, 0x40], // 3.0
    ] {
        want.extend_from_slice(&v);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.pfm");
    plenosim::lightfield::export::pfm::write(&path, 3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), want);
}

/// A 90 × 90 px SPC of 10 microlenses focused at 500 mm, a Siemens star at 600 mm, its raw
/// (with the depth AOV) and white images.
fn rendered(dir: &Path) -> (PathBuf, PathBuf, PathBuf) {
    let cam = write_sironar_spc(dir, Sensor::new(90, 90, 0.02).unwrap(), 10);
    let scene = dir.join("star.toml");
    scene_target_sized(&cam, 600.0, "siemens-star", Some("30"), &scene);
    let raw = dir.join("raw.exr");
    let white = dir.join("white.exr");
    render_with(&cam, Some(&scene), 2, &["--aov", "depth"], &raw);
    render(&cam, None, 2, &white);
    (cam, raw, white)
}

fn read_pfm(path: &Path) -> (usize, usize, Vec<f32>) {
    let b = std::fs::read(path).unwrap();
    let text = String::from_utf8_lossy(&b[..b.len().min(64)]).to_string();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("Pf"));
    let dims: Vec<usize> = lines
        .next()
        .unwrap()
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(lines.next(), Some("-1"));
    let head = format!("Pf\n{} {}\n-1\n", dims[0], dims[1]).len();
    let v = b[head..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect::<Vec<_>>();
    assert_eq!(v.len(), dims[0] * dims[1]);
    (dims[0], dims[1], v)
}

#[test]
fn hci_export_has_the_benchmark_keys_views_and_ground_truth() {
    let dir = tempfile::tempdir().unwrap();
    let (cam, raw, white) = rendered(dir.path());
    let lf = dir.path().join("lf.lf");
    decode_depth(&raw, &white, &dir.path().join("raw.depth.exr"), &[], &lf);
    let out = dir.path().join("hci");
    plenosim_ok(&[&"export", &"hci", &lf, &"--camera", &cam, &"-o", &out]);
    let field = plenosim::lightfield::LightField::load(&lf).unwrap();
    let (ni, nj, nk, nl) = (field.n_i(), field.n_j(), field.n_k(), field.n_l());

    // the keys file_io.read_parameters reads, section by section
    let cfg = std::fs::read_to_string(out.join("parameters.cfg")).unwrap();
    let mut sections: Vec<(String, Vec<(String, String)>)> = Vec::new();
    for line in cfg.lines().map(str::trim).filter(|l| !l.is_empty()) {
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            sections.push((name.to_string(), Vec::new()));
        } else {
            let (k, v) = line.split_once(" = ").expect("key = value");
            sections
                .last_mut()
                .unwrap()
                .1
                .push((k.to_string(), v.to_string()));
        }
    }
    let keys = |s: &str| -> Vec<&str> {
        sections
            .iter()
            .find(|(n, _)| n == s)
            .unwrap()
            .1
            .iter()
            .map(|(k, _)| k.as_str())
            .collect()
    };
    assert_eq!(
        keys("intrinsics"),
        [
            "image_resolution_x_px",
            "image_resolution_y_px",
            "focal_length_mm",
            "sensor_size_mm",
            "fstop"
        ]
    );
    assert_eq!(
        keys("extrinsics"),
        [
            "num_cams_x",
            "num_cams_y",
            "baseline_mm",
            "focus_distance_m",
            "center_cam_x_m",
            "center_cam_y_m",
            "center_cam_z_m",
            "center_cam_rx_rad",
            "center_cam_ry_rad",
            "center_cam_rz_rad"
        ]
    );
    assert_eq!(
        keys("meta"),
        [
            "disp_min",
            "disp_max",
            "frustum_disp_min",
            "frustum_disp_max",
            "depth_map_scale",
            "scene",
            "category",
            "date",
            "version",
            "authors",
            "contact"
        ]
    );
    let value = |s: &str, k: &str| -> String {
        sections
            .iter()
            .find(|(n, _)| n == s)
            .unwrap()
            .1
            .iter()
            .find(|(kk, _)| kk == k)
            .unwrap()
            .1
            .clone()
    };
    assert_eq!(value("intrinsics", "image_resolution_x_px"), ni.to_string());
    assert_eq!(value("extrinsics", "num_cams_y"), nl.to_string());
    assert_eq!(value("extrinsics", "focus_distance_m"), "0.5");
    assert_eq!(value("intrinsics", "fstop"), "5.6");

    // one PNG per view, row-major numbering, each the view's size
    for n in 0..nk * nl {
        let img = image::open(out.join(format!("input_Cam{n:03}.png"))).unwrap();
        assert_eq!((img.width() as usize, img.height() as usize), (ni, nj));
    }
    assert!(!out.join(format!("input_Cam{:03}.png", nk * nl)).exists());

    // ground truth of the view size: depth 0.6 m on the star (in metres, as the HCI toolkit's
    // depth2disp takes it with focus_distance_m), a finite far value (> 100 m) beside it, disparity
    // finite everywhere and varying
    let (w, h, depth) = read_pfm(&out.join("gt_depth_lowres.pfm"));
    assert_eq!((w, h), (ni, nj));
    assert!(depth.iter().all(|v| v.is_finite()));
    let on_star: Vec<f32> = depth.iter().copied().filter(|v| *v < 100.0).collect();
    assert!(on_star.len() > 10);
    assert!(
        on_star.iter().all(|v| (v - 0.6).abs() < 1e-5),
        "{on_star:?}"
    );
    let (_, _, disp) = read_pfm(&out.join("gt_disp_lowres.pfm"));
    assert!(disp.iter().all(|v| v.is_finite()));
    let (lo, hi) = disp
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(hi > lo);
    assert_eq!(value("meta", "disp_min").parse::<f32>().unwrap(), lo);
}

#[test]
fn plenopticam_white_json_lists_every_centre_row_by_row() {
    let dir = tempfile::tempdir().unwrap();
    let (_, raw, white) = rendered(dir.path());
    let out = dir.path().join("pcam");
    let r: serde_json::Value = serde_json::from_slice(&plenosim_ok(&[
        &"export",
        &"plenopticam",
        &raw,
        &"--white",
        &white,
        &"-o",
        &out,
        &"--json",
    ]))
    .unwrap();
    for f in ["raw.png", "raw.tiff", "white.png", "white.tiff"] {
        let img = image::open(out.join(f)).unwrap();
        assert_eq!((img.width(), img.height()), (90, 90), "{f}");
    }
    let cal: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("white.json")).unwrap()).unwrap();
    assert_eq!(cal["pat_type"], "rec");
    let list = cal["mic_list"].as_array().unwrap();
    assert_eq!(list.len() as u64, r["report"]["centres"].as_u64().unwrap());
    let entry = |n: usize| -> Vec<f64> {
        list[n]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let cols = list.iter().filter(|e| e[2].as_f64() == Some(0.0)).count();
    // row by row: lens (ly, lx) at position ly·cols + lx; x grows along a row by one pitch
    let pitch = cal["ptc_mean"][1].as_f64().unwrap();
    for n in 0..list.len() {
        let e = entry(n);
        assert_eq!((e[2] as usize, e[3] as usize), (n / cols, n % cols));
        if n % cols > 0 {
            let step = e[1] - entry(n - 1)[1];
            assert!((step - pitch).abs() < 0.01, "x step {step}, pitch {pitch}");
        }
        // the centres are micro-images on the sensor, pixel centres at integers
        assert!(e[0] > 0.0 && e[0] < 89.0 && e[1] > 0.0 && e[1] < 89.0);
    }
    // the demo design's micro-image pitch: d_MLI = s_px · pitch, a little more than the 9 px lens pitch
    assert!(pitch > 8.5 && pitch < 9.5, "{pitch}");
}

#[test]
fn eslf_and_mosaic_have_the_light_field_shape() {
    let dir = tempfile::tempdir().unwrap();
    let (cam, raw, white) = rendered(dir.path());
    let lf = dir.path().join("lf.lf");
    plenosim_ok(&[&"decode", &raw, &"--white", &white, &"-o", &lf]);
    let field = plenosim::lightfield::LightField::load(&lf).unwrap();
    let (ni, nj, nk, nl) = (field.n_i(), field.n_j(), field.n_k(), field.n_l());
    plenosim_ok(&[
        &"export",
        &"lftoolbox",
        &lf,
        &"-o",
        &dir.path().join("eslf"),
    ]);
    let img = image::open(dir.path().join("eslf/lf.eslf.png")).unwrap();
    assert_eq!(
        (img.width() as usize, img.height() as usize),
        (ni * nk, nj * nl)
    );
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("eslf/lf.eslf.json")).unwrap())
            .unwrap();
    assert_eq!(meta["LensletSize_pix"], serde_json::json!([nl, nk]));
    plenosim_ok(&[
        &"export",
        &"plenpy",
        &lf,
        &"--camera",
        &cam,
        &"-o",
        &dir.path().join("py"),
    ]);
    let img = image::open(dir.path().join("py/lf.sai.tiff")).unwrap();
    assert_eq!(
        (img.width() as usize, img.height() as usize),
        (ni * nk, nj * nl)
    );
    // the TIFF holds the upright light field: its view (s, t) tile is plenosim's view
    // (n_k−1−s, n_l−1−t) rotated by 180°
    let tiff = img.to_rgb32f();
    let (s, t) = (1, 0);
    let v = field.view(0, nk - 1 - s, nl - 1 - t);
    for y in 0..nj {
        for x in 0..ni {
            let got = tiff.get_pixel((s * ni + x) as u32, (t * nj + y) as u32)[0];
            assert_eq!(got, v[(nj - 1 - y) * ni + (ni - 1 - x)]);
        }
    }
}
