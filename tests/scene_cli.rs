//! `plenosim scene check` and the default job, through the binary.
use std::process::Command;

fn plenosim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_plenosim"))
        .args(args)
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("running plenosim")
}

#[test]
fn scene_check_prints_summary_and_json() {
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/scene/example.toml");
    let out = plenosim(&["scene", "check", file]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    // 2·24·11 triangles of the test sphere.
    assert!(text.contains("objects: 1, triangles: 528"), "{text}");
    let out = plenosim(&["scene", "check", "--json", file]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["triangle_count"], 528);
    assert_eq!(
        v["bounds"]["max"][2]
            .as_f64()
            .map(|z| (z - 620.0).abs() < 1e-4),
        Some(true)
    );
}

#[test]
fn scene_check_reports_missing_mesh() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/scene/missing_mesh.toml"
    );
    let out = plenosim(&["scene", "check", file]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("missing_mesh.toml")
            && err.contains("does_not_exist.obj")
            && err.contains("not found"),
        "{err}"
    );
}

#[test]
fn default_job_builds_two_stars() {
    let out = plenosim(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("objects: 2, triangles: 4"), "{text}");
    assert!(
        text.contains("star-500mm") && text.contains("star-700mm"),
        "{text}"
    );
}
