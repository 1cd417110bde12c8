//! The check: a Keplerian design around the Batis for 400–1000 mm, a resolution chart at
//! 600 mm, raw + white at 16 spp; `fpc depth` median within 3 % of `camera truth`'s
//! `virtual_depth_exact`, and `fpc total-focus` writes an image. Small sensor (387 × 387 px), so it
//! renders in seconds. A Galilean design is checked the same way.
mod common;

use std::path::PathBuf;

use common::commands::{camera_truth, fpc_depth, render, scene_target, FpcDesign};
use common::plenosim_ok;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plenosim-fpc-depth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn check(kind: &str) {
    let cam = tmp(&format!("{kind}.toml"));
    let design = FpcDesign::batis(kind).run(&cam);
    let scene = tmp(&format!("{kind}-scene.toml"));
    scene_target(&cam, 600.0, "resolution-chart", &scene);
    let (raw, white) = (
        tmp(&format!("{kind}-raw.exr")),
        tmp(&format!("{kind}-white.exr")),
    );
    render(&cam, Some(&scene), 16, &raw);
    render(&cam, None, 16, &white);
    let truth = camera_truth(&cam, 600.0);
    let exact = truth["virtual_depth_exact"].as_f64().unwrap();
    let depth_map = tmp(&format!("{kind}-depth.exr"));
    let est = fpc_depth(&raw, &white, &cam, Some(&depth_map));
    let median = est["virtual_depth_median"].as_f64().unwrap();
    assert!(
        (median / exact - 1.0).abs() < 0.03,
        "{kind}: fpc depth median {median} vs virtual_depth_exact {exact}"
    );
    // Independent of the tracer: the thin-lens virtual depth from the design's first-order data.
    let fm = design["first_order"]["efl_mm"].as_f64().unwrap();
    let i = fm * 600.0 / (600.0 - fm);
    let sign = if kind == "fpc-keplerian" { 1.0 } else { -1.0 };
    let thin = sign * (design["d_mm"].as_f64().unwrap() - i) / design["b_mm"].as_f64().unwrap();
    assert!(
        (median / thin - 1.0).abs() < 0.04,
        "{kind}: {median} vs thin lens {thin}"
    );
    assert!(
        est["micro_images_with_depth"].as_u64().unwrap() > 100,
        "{est}"
    );
    assert!(depth_map.is_file());
    let tf = tmp(&format!("{kind}-tf.png"));
    plenosim_ok(&[
        &"fpc",
        &"total-focus",
        &raw,
        &"--white",
        &white,
        &"--camera",
        &cam,
        &"-o",
        &tf,
    ]);
    let img = plenosim::lightfield::PlanarImage::load(&tf).unwrap();
    assert!(
        img.width > 30 && img.height > 30,
        "{} × {}",
        img.width,
        img.height
    );
    // Not blank: the chart's contrast survives.
    let (lo, hi) = img
        .data
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(hi - lo > 0.3, "{lo} {hi}");
    let fixed = tmp(&format!("{kind}-v6.exr"));
    plenosim_ok(&[
        &"fpc",
        &"total-focus",
        &raw,
        &"--white",
        &white,
        &"--camera",
        &cam,
        &"-o",
        &fixed,
        &"--virtual-depth",
        &"6",
    ]);
    assert!(fixed.is_file());
}

#[test]
fn keplerian_batis_chart_at_600_mm() {
    check("fpc-keplerian");
}

#[test]
fn galilean_batis_chart_at_600_mm() {
    check("fpc-galilean");
}

/// Three lens types: the same-type pairs (second ring) keep the median within 1 % of the real-ray
/// virtual depth (matching only first-ring pairs, whose two images differ in blur, read the
/// Keplerian design 2.4 % low).
fn check_three_types(kind: &str) {
    let cam = tmp(&format!("{kind}-3.toml"));
    FpcDesign {
        lens_types: "3",
        ..FpcDesign::batis(kind)
    }
    .run(&cam);
    let scene = tmp(&format!("{kind}-3-scene.toml"));
    scene_target(&cam, 600.0, "resolution-chart", &scene);
    let (raw, white) = (
        tmp(&format!("{kind}-3-raw.exr")),
        tmp(&format!("{kind}-3-white.exr")),
    );
    render(&cam, Some(&scene), 16, &raw);
    render(&cam, None, 16, &white);
    let exact = camera_truth(&cam, 600.0)["virtual_depth_exact"]
        .as_f64()
        .unwrap();
    let est = fpc_depth(&raw, &white, &cam, None);
    let median = est["virtual_depth_median"].as_f64().unwrap();
    assert!(
        (median / exact - 1.0).abs() < 0.01,
        "{kind}, 3 types: median {median} vs exact {exact}"
    );
    assert_eq!(est["lens_types_from_white"], true, "{est}");
}

#[test]
fn keplerian_three_types_at_600_mm() {
    check_three_types("fpc-keplerian");
}

#[test]
fn galilean_three_types_at_600_mm() {
    check_three_types("fpc-galilean");
}
