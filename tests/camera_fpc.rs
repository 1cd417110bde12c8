//! Focused plenoptic cameras: camera files, the design assistant and the virtual-depth truth,
//! checked against thin-lens (Gaussian) closed forms from the first-order data and, at a small
//! aperture, paraxial against real rays.
mod common;

use std::path::{Path, PathBuf};

use common::commands::{camera_truth, FpcDesign};
use common::{lens_path, plenosim, plenosim_json, plenosim_ok};
use plenosim::camera::{Camera, CameraKind};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plenosim-camera-fpc-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Designs the Batis camera (400–1000 mm) on the small sensor; returns the JSON.
fn design(kind: &str, lens_types: &str, out: &Path) -> serde_json::Value {
    FpcDesign {
        lens_types,
        ..FpcDesign::batis(kind)
    }
    .run(out)
}

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().expect("a number")
}

/// Thin-lens virtual depth: image distance i = f·o/(o − f) from H_cam, MLA at d from H_cam.
fn thin_lens_v(j: &serde_json::Value, o: f64, sign: f64) -> f64 {
    let fm = f(&j["first_order"]["efl_mm"]);
    let i = fm * o / (o - fm);
    sign * (f(&j["d_mm"]) - i) / f(&j["b_mm"])
}

#[test]
fn keplerian_design_matches_closed_forms() {
    let out = tmp("kepler.toml");
    let j = design("fpc-keplerian", "1", &out);
    // B from the f-number match against the exit pupil: 2 r_xp B / a_xp = p · s_px.
    let p = f(&j["pixels_per_microlens"]);
    let r_xp = f(&j["first_order"]["exit_pupil_radius_mm"]);
    let a_xp = f(&j["a_xp_mm"]);
    let b = f(&j["b_mm"]);
    assert!((2.0 * r_xp * b / a_xp - p * 0.02).abs() < 1e-9);
    // a_xp = d − X (exit pupil X behind H_cam).
    assert!((a_xp - (f(&j["d_mm"]) - f(&j["first_order"]["x_mm"]))).abs() < 1e-9);
    // Near end at v = 2 (two micro-images on a hexagonal lattice, real-ray focus); the paraxial
    // v at both ends by the thin-lens law.
    let v = &j["v_near_far"];
    assert!((f(&v[0]) - 2.0).abs() < 1e-3, "{v}");
    let v = &j["v_near_far_paraxial"];
    assert!((thin_lens_v(&j, 400.0, 1.0) - f(&v[0])).abs() < 1e-6 * f(&v[0]));
    assert!((thin_lens_v(&j, 1000.0, 1.0) - f(&v[1])).abs() < 1e-6 * f(&v[1]));
    // The microlens is sharp at v_t: 1/f = 1/B + 1/(v_t B) (real image of a real object).
    let row = &j["lens_type_rows"][0];
    let (fm, vt) = (f(&row["f_m_mm"]), f(&row["v_focus"]));
    assert!((1.0 / fm - (1.0 / b + 1.0 / (vt * b))).abs() < 1e-9);
    // The file loads as a Keplerian FPC with the sensor B behind the rear principal plane.
    let cam = Camera::load(&out).unwrap();
    assert_eq!(cam.kind, CameraKind::FpcKeplerian);
    let m = cam.mla.unwrap();
    let rear = m.front_z_mm + m.mla.thickness_mm * (1.0 - 1.0 / m.mla.n);
    assert!((cam.sensor_z_mm - rear - b).abs() < 1e-9);
    assert!(std::fs::read_to_string(&out)
        .unwrap()
        .contains("kind = \"fpc-keplerian\""));
}

#[test]
fn galilean_three_types_cover_the_range() {
    let out = tmp("galilean3.toml");
    let j = design("fpc-galilean", "3", &out);
    let b = f(&j["b_mm"]);
    let rows = j["lens_type_rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3);
    // Virtual object behind the MLA: 1/f = 1/B − 1/(v_t B); ranges abut and span [v_lo, v_hi].
    for r in rows {
        let (fm, vt) = (f(&r["f_m_mm"]), f(&r["v_focus"]));
        assert!((1.0 / fm - (1.0 / b - 1.0 / (vt * b))).abs() < 1e-9);
    }
    for w in rows.windows(2) {
        assert!((f(&w[0]["v_range"][1]) - f(&w[1]["v_range"][0])).abs() < 1e-9);
    }
    let v = &j["v_near_far"];
    // Galilean: far images closest to the MLA.
    assert!((f(&v[1]) - 2.0).abs() < 1e-3, "{v}");
    let v = &j["v_near_far_paraxial"];
    assert!((thin_lens_v(&j, 400.0, -1.0) - f(&v[0])).abs() < 1e-6 * f(&v[0]));
    let cam = Camera::load(&out).unwrap();
    let mla = cam.mla.unwrap().mla;
    assert_eq!(mla.lens_types(), 3);
    assert_eq!(mla.f_m_types_mm.unwrap()[1], f(&rows[1]["f_m_mm"]));
}

#[test]
fn impossible_range_is_refused_with_the_reason() {
    let out = tmp("refused.toml");
    let args = FpcDesign {
        sensor: "paper",
        microlenses: "129",
        ..FpcDesign::batis("fpc-keplerian")
    }
    .args(&out);
    let refs: Vec<&dyn AsRef<std::ffi::OsStr>> = args
        .iter()
        .map(|a| a as &dyn AsRef<std::ffi::OsStr>)
        .collect();
    let o = plenosim(&refs);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("range 400–1000 mm needs"), "{err}");
    assert!(err.contains("allow at most"), "{err}");
    assert!(!out.exists());
}

#[test]
fn spc_design_output_has_no_kind_and_loads_as_spc() {
    let out = tmp("spc.toml");
    plenosim_ok(&[
        &"camera",
        &"design",
        &"--lens",
        &lens_path("rodenstock-sironar-n-100mm-f5.6"),
        &"--focus-mm",
        &"500",
        &"--sensor",
        &"paper-small",
        &"--microlenses",
        &"43",
        &"-o",
        &out,
    ]);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(!text.contains("kind"), "{text}");
    assert!(!text.contains("f_m_types_mm"), "{text}");
    assert_eq!(Camera::load(&out).unwrap().kind, CameraKind::Spc);
    // `camera truth` of an SPC gives its shifts, not virtual depths.
    let t = plenosim_json(&[
        &"camera",
        &"truth",
        &out,
        &"--object-mm",
        &"600",
        &"--rays-across",
        &"30",
        &"--field",
        &"0",
        &"--json",
    ]);
    assert!(t["s_model_px"].is_number(), "{t}");
    assert!(t.get("virtual_depth_model").is_none(), "{t}");
}

#[test]
fn truth_model_is_thin_lens_and_exact_meets_it_at_small_aperture() {
    let out = tmp("truth.toml");
    let j = design("fpc-keplerian", "1", &out);
    let t = camera_truth(&out, 600.0);
    let v_model = f(&t["virtual_depth_model"]);
    // The camera's lens is focused at 571.4 mm as in the design: the same first-order data.
    assert!((v_model - thin_lens_v(&j, 600.0, 1.0)).abs() < 1e-6 * v_model);
    // At f/2.8 spherical aberration moves the real focus by about a percent.
    let v_exact = f(&t["virtual_depth_exact"]);
    assert!(
        (v_exact / v_model - 1.0).abs() < 0.05,
        "{v_exact} {v_model}"
    );
    // Stopped down to f/16 (same geometry, smaller stop) real rays meet the paraxial image.
    let text = std::fs::read_to_string(&out)
        .unwrap()
        .replace("f_number = 2.8", "f_number = 16.0");
    let small = tmp("truth-f16.toml");
    std::fs::write(&small, text).unwrap();
    let t16 = camera_truth(&small, 600.0);
    let (m16, e16) = (
        f(&t16["virtual_depth_model"]),
        f(&t16["virtual_depth_exact"]),
    );
    assert!((m16 - v_model).abs() < 1e-9);
    assert!((e16 / m16 - 1.0).abs() < 0.003, "{e16} {m16}");
    assert!((e16 - m16).abs() < (v_exact - v_model).abs());
}
