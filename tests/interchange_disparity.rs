//! Exact-ray disparity (`decode --disparity exact`, `export hci --disparity exact`) against
//! `camera truth` evaluated here at the same depths; the HCI background's finite far depth against
//! the HCI toolkit's depth→disparity formula applied to our parameters.cfg; and the hex
//! `white.json` of `export plenopticam --camera` against the micro-image centroids of the white
//! image (and the refusal of hex cameras by the square-lattice formats).
use std::path::{Path, PathBuf};

use plenosim::camera::truth::{camera_truth, TruthOptions};
use plenosim::camera::{Camera, Sensor};
use plenosim::lightfield::exact_disparity::ExactShiftTable;
use plenosim::lightfield::LightField;

mod common;
use common::commands::{decode_depth, render, render_with, scene_target_sized};
use common::{lens_path, plenosim, plenosim_json, plenosim_ok, write_sironar_spc};

const O_MM: f64 = 650.0;

/// A 90 × 90 px SPC of 10 microlenses focused at 500 mm, a plane of `size_mm` O_MM before H_scene
/// (25 mm fills the views; 5 mm leaves background beside it), rendered with the depth AOV, its white image, and the decoded
/// light field with its depth.
fn setup(dir: &Path, size_mm: &str) -> (PathBuf, PathBuf, PathBuf) {
    let cam = write_sironar_spc(dir, Sensor::new(90, 90, 0.02).unwrap(), 10);
    let scene = dir.join("plane.toml");
    scene_target_sized(&cam, O_MM, "plane", Some(size_mm), &scene);
    let raw = dir.join("raw.exr");
    let white = dir.join("white.exr");
    render_with(&cam, Some(&scene), 1, &["--aov", "depth"], &raw);
    render(&cam, None, 2, &white);
    (cam, raw, white)
}

fn truth_at(camera: &Camera, o: Option<f64>, views: usize) -> plenosim::camera::truth::CameraTruth {
    let opts = TruthOptions {
        rays_across: 100,
        views: Some(views),
    };
    camera_truth(camera, o, &[], &opts).unwrap()
}

fn read_pfm(path: &Path) -> (usize, usize, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let mut lines = 0;
    let mut start = 0;
    for (k, b) in bytes.iter().enumerate() {
        if *b == b'\n' {
            lines += 1;
            if lines == 3 {
                start = k + 1;
                break;
            }
        }
    }
    let header = std::str::from_utf8(&bytes[..start]).unwrap();
    let mut it = header.split_whitespace();
    assert_eq!(it.next(), Some("Pf"));
    let w: usize = it.next().unwrap().parse().unwrap();
    let h: usize = it.next().unwrap().parse().unwrap();
    let scale: f32 = it.next().unwrap().parse().unwrap();
    assert!(scale < 0.0);
    let vals: Vec<f32> = bytes[start..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    // bottom-up rows → top-down
    let mut out = Vec::with_capacity(w * h);
    for y in (0..h).rev() {
        out.extend_from_slice(&vals[y * w..(y + 1) * w]);
    }
    (w, h, out)
}

#[test]
fn decoded_exact_disparity_is_the_camera_truth_at_the_plane() {
    let dir = tempfile::tempdir().unwrap();
    let (cam, raw, white) = setup(dir.path(), "25");
    let lf = dir.path().join("lf.lf");
    let j = plenosim_json(&[
        &"decode",
        &raw,
        &"--white",
        &white,
        &"--depth",
        &dir.path().join("raw.depth.exr"),
        &"--camera",
        &cam,
        &"--disparity",
        &"exact",
        &"-o",
        &lf,
        &"--json",
    ]);
    let disp = LightField::load(&dir.path().join("lf.disparity.lf")).unwrap();
    let depth = LightField::load(&dir.path().join("lf.depth.lf")).unwrap();
    let camera = Camera::load(&cam).unwrap();
    let t = truth_at(&camera, Some(O_MM), disp.n_k());
    // the optics term must be measurable for the sign check to mean anything
    assert!(
        t.optics_error_px.abs() > 2e-3,
        "optics term {}",
        t.optics_error_px
    );
    let mut n = 0;
    for (d, s) in depth.data().iter().zip(disp.data()) {
        assert_eq!(d.is_finite(), s.is_finite());
        if d.is_finite() {
            n += 1;
            assert!(
                (f64::from(*s) - t.s_exact_px).abs() < 1e-4,
                "S {s}, S_exact {}",
                t.s_exact_px
            );
            // beside Eq. 6 by the truth's optics term, same sign
            let beside = f64::from(*s) - t.s_model_px;
            assert!(beside * t.optics_error_px > 0.0);
            assert!((beside - t.optics_error_px).abs() < 1e-4);
        }
    }
    assert!(n > depth.data().len() / 10, "{n} finite samples");
    assert!(!j["exact_disparity"]["nodes"].as_array().unwrap().is_empty());
}

#[test]
fn hci_exact_ground_truth_background_and_depth_in_metres() {
    let dir = tempfile::tempdir().unwrap();
    let (cam, raw, white) = setup(dir.path(), "5");
    let lf = dir.path().join("lf.lf");
    decode_depth(&raw, &white, &dir.path().join("raw.depth.exr"), &[], &lf);
    let out = dir.path().join("hci");
    let r = plenosim_json(&[
        &"export",
        &"hci",
        &lf,
        &"--camera",
        &cam,
        &"-o",
        &out,
        &"--json",
    ]);
    assert_eq!(r["report"]["disparity"], "exact");
    let views = LightField::load(&lf).unwrap().n_k();
    let camera = Camera::load(&cam).unwrap();
    let t_plane = truth_at(&camera, Some(O_MM), views);
    let t_inf = truth_at(&camera, None, views);
    let (w, h, disp) = read_pfm(&out.join("gt_disp_lowres.pfm"));
    let (_, _, depth) = read_pfm(&out.join("gt_depth_lowres.pfm"));
    let mask = image::open(out.join("mask_objects_lowres.png"))
        .unwrap()
        .to_luma8();
    assert_eq!((mask.width() as usize, mask.height() as usize), (w, h));

    // the HCI toolkit's depth2disp from our parameters.cfg: disp = b·f_px·(1/Z − 1/Z_f)
    let cfg = std::fs::read_to_string(out.join("parameters.cfg")).unwrap();
    let key = |k: &str| -> f64 {
        cfg.lines()
            .find_map(|l| l.strip_prefix(&format!("{k} = ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    let f_px = key("focal_length_mm") * w.max(h) as f64 / key("sensor_size_mm");
    let c_hci_m = key("baseline_mm") / 1000.0 * f_px; // disp(Z) − disp(∞) = c/Z, Z in m
    let p = plenosim::experiments::demo::spc_params(&camera).unwrap();
    let s = |o: f64| plenosim::model::refocus::shift_px(&p, o).unwrap();
    let c_eq6_m = (s(1e9) - s(f64::INFINITY)).abs() * 1e9 / 1000.0;
    let z_far_m = c_hci_m.max(c_eq6_m) / 1e-3;

    let (mut plane, mut background) = (0, 0);
    for ((&d, &z), m) in disp.iter().zip(&depth).zip(mask.pixels()) {
        assert!(d.is_finite() && z.is_finite());
        if m[0] == 255 {
            plane += 1;
            assert!((f64::from(z) - O_MM / 1000.0).abs() < 2e-6, "depth {z} m");
            assert!((f64::from(d) - t_plane.s_exact_px).abs() < 1e-4, "{d}");
        } else {
            assert_eq!(m[0], 0);
            background += 1;
            assert!(
                (f64::from(z) / z_far_m - 1.0).abs() < 1e-5,
                "far {z} m, want {z_far_m}"
            );
            assert!((f64::from(d) - t_inf.s_exact_px).abs() < 1e-4, "{d}");
            // the toolkit's disparity of the far depth is within 0.001 px of infinity's
            assert!(c_hci_m / f64::from(z) <= 1.0001e-3);
        }
    }
    assert!(plane >= 4 && background >= 4, "{plane} / {background}");
    // the exact background differs from Eq. 6's S(∞) by the optics term at infinity
    assert!((t_inf.s_exact_px - s(f64::INFINITY) - t_inf.optics_error_px).abs() < 1e-9);
    // Eq. 6 on request
    let out6 = dir.path().join("hci6");
    plenosim_ok(&[
        &"export",
        &"hci",
        &lf,
        &"--camera",
        &cam,
        &"--disparity",
        &"model",
        &"-o",
        &out6,
    ]);
    let (_, _, disp6) = read_pfm(&out6.join("gt_disp_lowres.pfm"));
    for (&d6, m) in disp6.iter().zip(mask.pixels()) {
        let want = if m[0] == 255 {
            s(O_MM)
        } else {
            s(f64::INFINITY)
        };
        assert!((f64::from(d6) - want).abs() < 1e-4, "{d6} vs {want}");
    }
}

#[test]
fn interpolated_exact_shift_matches_the_truth_between_nodes() {
    let dir = tempfile::tempdir().unwrap();
    let (cam, _, _) = setup(dir.path(), "25");
    let camera = Camera::load(&cam).unwrap();
    let views = 9;
    let table = ExactShiftTable::new(&camera, (400.0, 2000.0), 5, 100, views).unwrap();
    // 5 starting nodes, refined where a midpoint misses by more than REFINE_TOL_PX
    assert!(table.nodes.len() >= 5, "{}", table.nodes.len());
    for q in &table.nodes {
        eprintln!(
            "node {:?}: S_exact {:.5}, Eq. 6 {:.5}",
            q.o_mm, q.s_exact_px, q.s_model_px
        );
    }
    assert!(
        table.interpolation_error_px < 0.1,
        "{}",
        table.interpolation_error_px
    );
    // 700 mm and 1300 mm are no starting nodes (equally spaced in 1/o from 1/2000 to 1/400)
    for o in [700.0, 1300.0] {
        let t = truth_at(&camera, Some(o), views);
        let got = table.shift_px(o).unwrap();
        let err = (got - t.s_exact_px).abs();
        eprintln!(
            "o {o}: table {got}, truth {}, Eq. 6 {}, |err| {err:.2e}, stated {:.2e}",
            t.s_exact_px, t.s_model_px, table.interpolation_error_px
        );
        assert!(err <= 2.0 * table.interpolation_error_px + 2e-4, "{err}");
        // finer than the HCI benchmark's finest BadPix threshold (0.01 px)
        assert!(err < 0.01, "{err}");
    }
}

#[test]
fn hex_white_json_follows_the_white_image_and_square_formats_refuse_hex() {
    let dir = tempfile::tempdir().unwrap();
    let cam = dir.path().join("fpc.toml");
    plenosim_json(&[
        &"camera",
        &"design",
        &"--kind",
        &"fpc-keplerian",
        &"--lens",
        &lens_path("zeiss-batis-85mm-f1.8"),
        &"--f-number",
        &"2.8",
        &"--depth-range-mm",
        &"400:1000",
        &"--sensor",
        &"paper-small",
        &"--microlenses",
        &"15",
        &"-o",
        &cam,
        &"--json",
    ]);
    let white = dir.path().join("white.exr");
    render(&cam, None, 4, &white);
    let out = dir.path().join("pcam");
    let r = plenosim_json(&[
        &"export",
        &"plenopticam",
        &white,
        &"--white",
        &white,
        &"--camera",
        &cam,
        &"-o",
        &out,
        &"--json",
    ]);
    assert_eq!(r["report"]["pat_type"], "hex");
    let cal: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("white.json")).unwrap()).unwrap();
    assert_eq!(cal["pat_type"], "hex");
    let (py, px) = (
        cal["ptc_mean"][0].as_f64().unwrap(),
        cal["ptc_mean"][1].as_f64().unwrap(),
    );
    assert!((py / px - 3f64.sqrt() / 2.0).abs() < 1e-6, "{py} {px}");
    let list: Vec<[f64; 4]> = cal["mic_list"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| {
            let v: Vec<f64> = e
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            [v[0], v[1], v[2], v[3]]
        })
        .collect();
    let cols = list.iter().filter(|e| e[2] == 0.0).count();
    let rows = list.len() / cols;
    assert_eq!(rows * cols, list.len());
    assert!(rows >= 3 && cols >= 3);
    // row by row, full rectangle; neighbouring rows alternate by half a pitch
    for (n, e) in list.iter().enumerate() {
        assert_eq!((e[2] as usize, e[3] as usize), (n / cols, n % cols));
    }
    let x0 = |ly: usize| list[ly * cols][1];
    for ly in 1..rows {
        let d = x0(ly) - x0(ly - 1);
        assert!(
            (d.abs() - 0.5 * px).abs() < 0.05 * px,
            "row {ly} offset {d}"
        );
        if ly >= 2 {
            assert!((x0(ly) - x0(ly - 2)).abs() < 0.05 * px);
        }
    }
    // independent: the white image's micro-image centroids (intensity centroid in a disc of
    // radius p/2, re-centred on itself until it settles) around the central centres
    let (w, h, img) = plenosim::render::output::read_exr_channel(&white, "R").unwrap();
    let centroid = |y0: f64, x0: f64| -> (f64, f64) {
        let (mut cy, mut cx) = (y0, x0);
        let r = 0.5 * px;
        for _ in 0..20 {
            let (mut s, mut sx, mut sy) = (0.0, 0.0, 0.0);
            for y in (cy - r).floor().max(0.0) as usize..=((cy + r).ceil() as usize).min(h - 1) {
                for x in (cx - r).floor().max(0.0) as usize..=((cx + r).ceil() as usize).min(w - 1)
                {
                    if (x as f64 - cx).hypot(y as f64 - cy) <= r {
                        let v = f64::from(img[y * w + x]);
                        s += v;
                        sx += v * x as f64;
                        sy += v * y as f64;
                    }
                }
            }
            (cy, cx) = (sy / s, sx / s);
        }
        (cy, cx)
    };
    let offsets: Vec<(f64, f64)> = list
        .iter()
        .filter(|e| {
            let (ly, lx) = (e[2] as usize, e[3] as usize);
            ly > 0 && ly + 1 < rows && lx > 0 && lx + 1 < cols
        })
        .map(|e| {
            let (cy, cx) = centroid(e[0], e[1]);
            (cy - e[0], cx - e[1])
        })
        .collect();
    let n = offsets.len() as f64;
    let mean = offsets
        .iter()
        .fold((0.0, 0.0), |a, o| (a.0 + o.0 / n, a.1 + o.1 / n));
    let rms = (offsets.iter().map(|o| o.0 * o.0 + o.1 * o.1).sum::<f64>() / n).sqrt();
    eprintln!(
        "hex: {rows} × {cols} centres, pitch {px:.4} px; white-image centroids: mean offset \
         ({:.3}, {:.3}) px, rms {rms:.3} px",
        mean.0, mean.1
    );
    // the centroid of an off-axis white micro-image lies slightly inward of the chief-ray MIC
    // (≈ 0.0025 px per px of field on this camera): no global shift, small rms; a 1 px error
    // in the centres gives rms ≈ 1.05 px
    assert!(mean.0.hypot(mean.1) < 0.1, "mean offset {mean:?}");
    assert!(rms < 0.5, "rms {rms} px");
    // the square-lattice formats refuse a hex camera, naming the reason
    let fake_lf = dir.path().join("none.lf");
    for format in ["hci", "plenpy", "lftoolbox"] {
        let o = plenosim(&[
            &"export",
            &format,
            &fake_lf,
            &"--camera",
            &cam,
            &"-o",
            &dir.path().join(format),
        ]);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!o.status.success(), "{format}");
        assert!(
            err.contains("hexagonal") && err.contains("square lattice"),
            "{format}: {err}"
        );
    }
}
