//! Sharded renders: N shards merged are byte-identical to the render in one piece (the independent
//! reference: the same job unsharded); merge refuses incomplete, duplicated and mixed sets; a shard
//! interrupted and resumed gives the same shard file.
mod common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use common::{plenosim, plenosim_ok, root};
use plenosim::render::{Job, JobSettings, RenderError, SceneChoice, Shard};

/// The demo's camera (Sironar-N 100 mm f/5.6 at 500 mm, paper sensor 1161 × 1161 px, 129
/// microlenses), written by the design assistant as `plenosim` (the demo) does.
fn demo_camera(dir: &Path) -> PathBuf {
    let cam = dir.join("camera.toml");
    let lens = root().join("lenses/rodenstock-sironar-n-100mm-f5.6.toml");
    plenosim_ok(&[
        &"camera",
        &"design",
        &"--lens",
        &lens,
        &"--focus-mm",
        &"500",
        &"--f-number",
        &"5.6",
        &"--microlenses",
        &"129",
        &"-o",
        &cam,
    ]);
    cam
}

/// `dir/scene.toml`: an 8-spoke Siemens star 120 mm wide, 650 mm along the axis, on a dim background.
fn star_scene(dir: &Path) -> PathBuf {
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "background = [0.05, 0.05, 0.05]\n[[object]]\ntarget = \"siemens-star\"\nsize_mm = 120.0\nspokes = 8\ntranslate = [0.0, 0.0, 650.0]\n",
    )
    .unwrap();
    scene
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn sidecar(p: &Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_slice(&read(&PathBuf::from(format!("{}.json", p.display())))).unwrap();
    v.as_object_mut().unwrap().remove("render_seconds");
    v
}

/// Renders `args` in one piece into `one`, in `n` shards of `sharded`, merges, and compares.
fn check_merge_equals_one_piece(dir: &Path, args: &[&str], n: u32) {
    let one = dir.join("one.exr");
    let sharded = dir.join("sharded.exr");
    let mut base: Vec<String> = args.iter().map(|s| s.to_string()).collect();
    base.insert(0, "render".into());
    base.push("--quiet".into());
    let run = |extra: &[String]| {
        let all: Vec<&dyn AsRef<std::ffi::OsStr>> = base
            .iter()
            .chain(extra)
            .map(|s| s as &dyn AsRef<std::ffi::OsStr>)
            .collect();
        plenosim_ok(&all);
    };
    run(&["-o".into(), one.display().to_string()]);
    let mut shard_files = Vec::new();
    for k in 1..=n {
        run(&[
            "-o".into(),
            sharded.display().to_string(),
            "--shard".into(),
            format!("{k}/{n}"),
        ]);
        let f = dir.join(format!("sharded.shard-{k}-of-{n}.exr"));
        assert!(f.is_file(), "{} written", f.display());
        shard_files.push(f);
    }
    // A shard alone is not the image: its file differs from the one-piece render.
    assert_ne!(read(&shard_files[0]), read(&one));
    // Any order on the command line.
    shard_files.reverse();
    let mut merge: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"merge", &"--quiet", &"-o", &sharded];
    merge.extend(shard_files.iter().map(|f| f as &dyn AsRef<std::ffi::OsStr>));
    plenosim_ok(&merge);
    assert!(read(&sharded) == read(&one), "merged EXR bytes differ");
    assert!(
        read(&sharded.with_extension("png")) == read(&one.with_extension("png")),
        "merged PNG bytes differ"
    );
    let img = plenosim::render::output::read_exr(&one).unwrap();
    check_preview(&img, &read(&sharded.with_extension("png")));
    // AOV files (`--aov`) merge beside the radiance, byte for byte too.
    for aov in ["depth", "normal", "object-id"] {
        let one_aov = one.with_extension(format!("{aov}.exr"));
        if one_aov.exists() {
            let merged_aov = sharded.with_extension(format!("{aov}.exr"));
            assert!(
                read(&merged_aov) == read(&one_aov),
                "merged {aov} AOV bytes differ"
            );
        }
    }
    // Through the library without the preview: the same EXR, no PNG; every block of the tile
    // rows dealt whole (all but the last `rows mod n` of the 32 px tile rows, two ZIP16 blocks
    // each) copied without decoding, the others re-encoded.
    let lib = dir.join("lib.exr");
    let m = plenosim::render::merge::merge_with(&shard_files, &lib, false).unwrap();
    assert!(read(&lib) == read(&one), "library-merged EXR bytes differ");
    assert!(!lib.with_extension("png").exists());
    let h = sidecar(&one)["height_px"].as_u64().unwrap() as usize;
    let files = 1 + sidecar(&one)["aovs"].as_array().map_or(0, |a| a.len());
    let rows = h.div_ceil(32);
    let whole = rows / n as usize * n as usize;
    assert_eq!(
        m.blocks_copied + m.blocks_recompressed,
        files * h.div_ceil(16)
    );
    assert!(
        m.blocks_copied >= files * 2 * whole && m.blocks_recompressed <= files * 2 * (rows - whole),
        "{} copied, {} re-encoded, {rows} tile rows of which {whole} whole, {files} files",
        m.blocks_copied,
        m.blocks_recompressed
    );
    // The sidecar: the one-piece metadata plus `merged_shards`, render time aside.
    let mut merged = sidecar(&sharded);
    assert_eq!(merged["merged_shards"], n);
    merged.as_object_mut().unwrap().remove("merged_shards");
    assert_eq!(merged, sidecar(&one));
}

/// The preview's pixels computed directly (the reference, independent of the encoder's
/// histogram selection and sRGB thresholds): white = the channel mean at rank ⌊0.995 n⌋ of the
/// sorted finite means (at least 10⁻²⁰), each channel v → x = clamp(v / white, 0, 1) → sRGB by
/// `powf` → ⌊255 s + 0.5⌋. `png` is decoded by the `image` crate's PNG decoder.
fn check_preview(img: &plenosim::render::Image, png: &[u8]) {
    let mut means: Vec<f32> = img
        .pixels
        .iter()
        .map(|p| (p[0] + p[1] + p[2]) / 3.0)
        .filter(|m| m.is_finite())
        .collect();
    means.sort_by(f32::total_cmp);
    let at = (means.len() as f64 * 0.995) as usize;
    let white = means.get(at).copied().unwrap_or(1.0).max(1e-20);
    let code = |v: f32| {
        let x = (v / white).clamp(0.0, 1.0);
        let s = if x <= 0.003_130_8 {
            12.92 * x
        } else {
            1.055 * x.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0 + 0.5) as u8
    };
    let decoded = image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .expect("a valid PNG")
        .to_rgb8();
    assert_eq!(
        (decoded.width() as usize, decoded.height() as usize),
        (img.width, img.height)
    );
    for (i, (p, q)) in img.pixels.iter().zip(decoded.pixels()).enumerate() {
        let want = [code(p[0]), code(p[1]), code(p[2])];
        assert_eq!(
            q.0,
            want,
            "preview pixel ({}, {}) of {:?}, white {white}",
            i % img.width,
            i / img.width,
            p
        );
    }
}

/// The preview encoder on values of every kind (zero, negative, NaN, infinite, huge, tiny, above
/// the percentile, a sweep through the sRGB curve) against the direct computation.
#[test]
fn the_preview_is_the_percentile_scaled_srgb_of_the_image() {
    let (w, h) = (97, 61);
    let mut img = plenosim::render::Image::new(w, h);
    let mut state = 12345u64;
    for (i, p) in img.pixels.iter_mut().enumerate() {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let r = (state >> 40) as f32 / (1u64 << 24) as f32;
        *p = match i % 13 {
            0 => [0.0, -0.0, -1.0],
            1 => [f32::NAN, 0.5, 0.5],
            2 => [f32::INFINITY, 1.0, 0.0],
            3 => [1e30, 2.0 * r, 1e-30],
            4 => [r * r * r, r, 3.0 * r],
            _ => [r, r * 0.5, r * 0.25 + i as f32 * 1e-5],
        };
    }
    let png = plenosim::render::output::encode_png_preview(&img).unwrap();
    check_preview(&img, &png);
    // All black: white falls back to 10⁻²⁰.
    let black = plenosim::render::Image::new(5, 3);
    check_preview(
        &black,
        &plenosim::render::output::encode_png_preview(&black).unwrap(),
    );
}

/// The render's EXR writer (block by block, zero blocks shared) against `exr`'s own image writer
/// (the reference): the same bytes, for an image with all-zero blocks, a partial last block and
/// values of every kind.
#[test]
fn the_exr_writer_gives_the_bytes_of_exrs_image_writer() {
    use exr::prelude::{Encoding, Layer, LayerAttributes, SpecificChannels, Vec2, WritableImage};
    let (w, h) = (70usize, 53usize);
    let mut img = plenosim::render::Image::new(w, h);
    for (i, p) in img.pixels.iter_mut().enumerate() {
        let (x, y) = (i % w, i / w);
        // rows 16…31 (one ZIP16 block) and the first 5 rows stay zero
        if !(16..32).contains(&y) && y >= 5 {
            *p = [
                x as f32 * 0.25,
                (y as f32).sqrt(),
                if x == 3 { f32::NAN } else { -1.5 },
            ];
        }
    }
    let ours = plenosim::render::output::encode_exr(&img).unwrap();
    let channels = SpecificChannels::rgb(|pos: Vec2<usize>| {
        let p = img.pixels[pos.y() * w + pos.x()];
        (p[0], p[1], p[2])
    });
    let layer = Layer::new(
        (w, h),
        LayerAttributes::named("raw"),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let mut reference = std::io::Cursor::new(Vec::new());
    exr::image::Image::from_layer(layer)
        .write()
        .non_parallel()
        .to_buffered(&mut reference)
        .unwrap();
    assert!(
        ours == reference.into_inner(),
        "EXR bytes differ from exr's image writer"
    );
}

#[test]
fn three_shards_of_the_demo_white_render_merge_byte_identically() {
    let dir = tempfile::tempdir().unwrap();
    let cam = demo_camera(dir.path());
    let cam = cam.display().to_string();
    check_merge_equals_one_piece(
        dir.path(),
        &["--camera", &cam, "--white", "--spp", "2", "--seed", "1"],
        3,
    );
}

#[test]
fn shards_compose_with_aovs() {
    let dir = tempfile::tempdir().unwrap();
    let cam = demo_camera(dir.path());
    let scene = star_scene(dir.path());
    let (cam, scene) = (cam.display().to_string(), scene.display().to_string());
    let args = [
        "--camera",
        &cam,
        "--scene",
        &scene,
        "--aov",
        "depth,normal,object-id",
        "--spp",
        "1",
        "--seed",
        "3",
    ];
    check_merge_equals_one_piece(dir.path(), &args, 3);
    for aov in ["depth", "normal", "object-id"] {
        assert!(dir.path().join(format!("sharded.{aov}.exr")).is_file());
    }
}

#[test]
fn shards_compose_with_scene_housing_and_dispersion() {
    let dir = tempfile::tempdir().unwrap();
    let cam = demo_camera(dir.path());
    let scene = star_scene(dir.path());
    // A box in front of the lens, off axis: it shadows part of the sensor.
    let housing = dir.path().join("housing.toml");
    std::fs::write(
        &housing,
        format!(
            "background = [0.0, 0.0, 0.0]\n[[object]]\nmesh = \"{}\"\nscale = 20.0\ntranslate = [35.0, 0.0, 300.0]\n",
            root().join("tests/data/scene/box.obj").display()
        ),
    )
    .unwrap();
    let (cam, scene, housing) = (
        cam.display().to_string(),
        scene.display().to_string(),
        housing.display().to_string(),
    );
    check_merge_equals_one_piece(
        dir.path(),
        &[
            "--camera",
            &cam,
            "--scene",
            &scene,
            "--housing",
            &housing,
            "--dispersion",
            "--spp",
            "1",
            "--seed",
            "7",
        ],
        4,
    );
}

#[test]
fn merge_refuses_missing_duplicate_and_mixed_shards() {
    let dir = tempfile::tempdir().unwrap();
    let cam = demo_camera(dir.path());
    let out = dir.path().join("w.exr");
    let render = |k: u32, spp: &str, out: &Path| {
        plenosim_ok(&[
            &"render",
            &"--quiet",
            &"--camera",
            &cam,
            &"--white",
            &"--spp",
            &spp,
            &"-o",
            &out,
            &"--shard",
            &format!("{k}/3"),
        ]);
    };
    render(1, "1", &out);
    render(2, "1", &out);
    let shard = |k: u32| dir.path().join(format!("w.shard-{k}-of-3.exr"));
    let merged = dir.path().join("merged.exr");
    let refused = |files: &[PathBuf]| -> String {
        let mut args: Vec<&dyn AsRef<std::ffi::OsStr>> = vec![&"merge", &"-o", &merged];
        args.extend(files.iter().map(|f| f as &dyn AsRef<std::ffi::OsStr>));
        let o = plenosim(&args);
        assert!(!o.status.success());
        assert!(!merged.exists(), "nothing written when refused");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    // Missing: shard 3 of 3, named.
    let e = refused(&[shard(1), shard(2)]);
    assert!(
        e.contains("1 of 3 shards missing") && e.contains("merged.shard-3-of-3.exr"),
        "{e}"
    );
    // Duplicate.
    let e = refused(&[shard(1), shard(2), shard(2)]);
    assert!(e.contains("shard 2/3 is given twice"), "{e}");
    // Different inputs: shard 3 rendered at another spp.
    render(3, "2", &out);
    let e = refused(&[shard(1), shard(2), shard(3)]);
    assert!(
        e.contains("different inputs") && e.contains("inputs hash"),
        "{e}"
    );
    // Not a shard at all: a one-piece render's sidecar has no `shard`.
    let whole = dir.path().join("whole.exr");
    plenosim_ok(&[
        &"render",
        &"--quiet",
        &"--camera",
        &cam,
        &"--white",
        &"--spp",
        &"1",
        &"-o",
        &whole,
    ]);
    let e = refused(&[whole]);
    assert!(e.contains("not a shard"), "{e}");
}

#[test]
fn an_interrupted_shard_resumes_to_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let cam = demo_camera(dir.path());
    let shard: Shard = "2/3".parse().unwrap();
    let settings = |out: &str, resume: bool| JobSettings {
        spp: 1,
        seed: 3,
        output: Some(dir.path().join(out)),
        checkpoint_interval_s: Some(0.0),
        resume,
        shard: Some(shard),
        ..JobSettings::new(&cam, SceneChoice::White)
    };
    let never = AtomicBool::new(false);
    Job::load(&settings("ref.exr", false))
        .unwrap()
        .run(&|_| {}, &never)
        .unwrap();

    // Cancel after the first finished tile: the checkpoint keeps some of this shard's tiles.
    let cancel = AtomicBool::new(false);
    let job = Job::load(&settings("cut.exr", false)).unwrap();
    let total = job.samples_total();
    let err = job
        .run(&|_| cancel.store(true, Ordering::Relaxed), &cancel)
        .unwrap_err();
    let RenderError::Interrupted { checkpoint, .. } = err else {
        panic!("{err}")
    };
    assert_eq!(
        checkpoint,
        dir.path().join("cut.shard-2-of-3.exr.ckpt"),
        "each shard has its own checkpoint"
    );
    // A shard's total is its third of the sensor (1161² px, 37 × 37 tiles of 32 px), to 1 %.
    let whole = 1161u64 * 1161;
    assert!(total.abs_diff(whole / 3) < whole / 300, "{total}");
    // The checkpoint of shard 2 is refused for shard 1.
    let other = JobSettings {
        shard: Some("1/3".parse().unwrap()),
        ..settings("cut.exr", true)
    };
    std::fs::copy(&checkpoint, dir.path().join("cut.shard-1-of-3.exr.ckpt")).unwrap();
    let e = Job::load(&other).unwrap().run(&|_| {}, &never).unwrap_err();
    assert!(matches!(e, RenderError::Checkpoint { .. }), "{e}");

    Job::load(&settings("cut.exr", true))
        .unwrap()
        .run(&|_| {}, &never)
        .unwrap();
    assert!(!checkpoint.exists(), "checkpoint removed when done");
    let a = read(&dir.path().join("ref.shard-2-of-3.exr"));
    let b = read(&dir.path().join("cut.shard-2-of-3.exr"));
    assert!(a == b, "resumed shard differs from the uninterrupted one");
}
