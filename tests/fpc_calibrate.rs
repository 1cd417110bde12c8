//! Micro-image calibration of 3-type FPCs from the white image alone: the lens types estimated
//! from each micro-image's rim sharpness agree with the camera file's lattice pattern
//! ((q − r) mod 3 on the hexagonal lattice), which the estimate never reads.
mod common;

use std::path::PathBuf;

use common::commands::{render, FpcDesign};
use plenosim::camera::Camera;
use plenosim::lightfield::fpc::MicroImages;
use plenosim::lightfield::PlanarImage;

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plenosim-fpc-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn check(kind: &str) {
    let cam_path = tmp(&format!("{kind}.toml"));
    FpcDesign {
        lens_types: "3",
        ..FpcDesign::batis(kind)
    }
    .run(&cam_path);
    let white_path = tmp(&format!("{kind}-white.exr"));
    render(&cam_path, None, 16, &white_path);
    let camera = Camera::load(&cam_path).unwrap();
    let white = PlanarImage::load(&white_path).unwrap();
    let mi = MicroImages::calibrate(&camera, &white).unwrap();
    assert!(mi.lens_types_from_white, "{kind}: types not estimated");
    let mla = camera.mla.unwrap().mla;
    let agree = mi
        .images
        .iter()
        .filter(|m| usize::from(m.lens_type) == mla.lens_type(m.ij.0, m.ij.1))
        .count();
    let frac = agree as f64 / mi.images.len() as f64;
    eprintln!(
        "{kind}: {agree} of {} micro-images typed as the lattice pattern",
        mi.images.len()
    );
    assert!((frac - mi.lens_type_agreement).abs() < 1e-12);
    assert!(frac > 0.95, "{kind}: only {frac} agree");
}

#[test]
fn keplerian_three_types_from_the_white_image() {
    check("fpc-keplerian");
}

#[test]
fn galilean_three_types_from_the_white_image() {
    check("fpc-galilean");
}
