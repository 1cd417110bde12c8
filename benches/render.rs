//! Camera samples per second (Criterion) on the demo SPC — Sironar-N 100 mm f/5.6 focused at 500 mm,
//! paper-small sensor (387² px, 43 × 43 microlenses) — for
//! - `white`: pixel → MLA → main lens (block trace) → uniform emitter;
//! - `star`: the same into an Embree scene (a textured Siemens-star quad);
//! - `star_f32_trace`: `star` with the main lens traced in f32;
//! - `white_airy`, `white_hurb`: `white` with diffraction at the stop and the microlenses;
//! - `lens_only`: the baseline, the main-lens block trace alone of as many rays (from the MLA);
//! - `fpc_hex3_white`, `fpc_hex3_star`: a 3-type hexagonal Keplerian FPC on the same sensor and
//!   main lens (issue 24: FPC rendering at the SPC rate), its ratio to `white` / `star` printed
//!   after the run (the same renders back to back, best of 5 each);
//!
//! Each runs with 1 thread and with all threads. After the run, a stage breakdown of one star render
//! (MLA, main lens, Embree + shading, accumulation) is printed.
//! Quick run: `cargo bench --bench render -- --warm-up-time 1 --measurement-time 3`.
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use plenosim::camera::{design_spc, Camera, DesignRequest, FocusSetting, Sensor};
use plenosim::optics::batch::f64x::{trace_block, Block, FlatLens};
use plenosim::optics::batch::{Precision, ALIVE, BLOCK};
use plenosim::optics::diffraction::{DiffractionMode, DiffractionSettings};
use plenosim::optics::Direction;
use plenosim::render::{
    grid_camera_rays, render, render_with_stats, RenderSettings, RenderStats, SceneRadiance,
    UniformEmitter,
};
use plenosim::scene::SceneFile;

/// Samples per pixel: enough that the per-pixel set-up (sampler seeds) is amortised as in real
/// renders (the experiments use 16–128).
const SPP: u32 = 4;

fn demo_camera() -> Camera {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let stem = PathBuf::from("lenses/rodenstock-sironar-n-100mm-f5.6.toml");
    let lens = plenosim::optics::file::load_lens(&root.join(&stem)).expect("lens");
    let mut req = DesignRequest::new(
        stem,
        lens,
        FocusSetting::Distance(500.0),
        Sensor::preset("paper-small").unwrap(),
    );
    req.f_number = Some(5.6);
    req.microlenses = 43;
    Camera::from_file(design_spc(&req).expect("design").file, &root).expect("camera")
}

/// A 3-type hexagonal Keplerian FPC around the same lens on the same sensor (15 microlenses
/// across, 400–1000 mm), the camera of issue 24's rate target.
fn fpc_camera() -> Camera {
    use plenosim::camera::fpc::{design_fpc, FpcDesignRequest};
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let stem = PathBuf::from("lenses/rodenstock-sironar-n-100mm-f5.6.toml");
    let lens = plenosim::optics::file::load_lens(&root.join(&stem)).expect("lens");
    let mut req = FpcDesignRequest::new(
        stem,
        lens,
        plenosim::camera::CameraKind::FpcKeplerian,
        400.0,
        1000.0,
        Sensor::preset("paper-small").unwrap(),
        15,
    );
    req.f_number = Some(5.6);
    req.lens_types = 3;
    Camera::from_file(design_fpc(&req).expect("FPC design").file, &root).expect("camera")
}

fn star_scene(camera: &Camera) -> plenosim::scene::World {
    let z = camera.sensor_z_mm - (camera.first_order.h_scene_z_mm - 500.0);
    SceneFile::parse(
        &format!(
            "[[object]]\ntarget = \"siemens-star\"\nsize_mm = 40\ntranslate = [0.0, 0.0, {z}]\n"
        ),
        Path::new("<bench>"),
    )
    .unwrap()
    .build(Path::new("."), Path::new("<bench>"))
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let camera = demo_camera();
    let world = star_scene(&camera);
    let settings = RenderSettings {
        spp: SPP,
        seed: 3,
        ..RenderSettings::default()
    };
    let samples =
        u64::from(camera.sensor.width_px) * u64::from(camera.sensor.height_px) * u64::from(SPP);
    let never = AtomicBool::new(false);

    // Baseline input: the MLA-side rays of the same samples, packed in blocks.
    // (Full blocks only.)
    let blocks: Vec<Block> = grid_camera_rays(&camera, 1, 3, u64::from(SPP))
        .chunks_exact(BLOCK)
        .map(Block::from_rays)
        .collect();
    let flat = FlatLens::new(&camera.state);

    let fpc = fpc_camera();
    let fpc_world = star_scene(&fpc);

    let mut g = c.benchmark_group("render_demo_spc");
    g.sample_size(10);
    g.throughput(Throughput::Elements(samples));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let scenes: [(&str, &dyn SceneRadiance); 2] =
            [("white", &UniformEmitter([1.0; 3])), ("star", &world)];
        for (name, scene) in scenes {
            g.bench_function(format!("{name}/{threads}t"), |bench| {
                bench.iter(|| {
                    pool.install(|| render(&camera, scene, &settings, &|_| {}, &never).unwrap())
                })
            });
        }
        let f32_settings = RenderSettings {
            trace_precision: Precision::F32,
            ..settings.clone()
        };
        g.bench_function(format!("star_f32_trace/{threads}t"), |bench| {
            bench.iter(|| {
                pool.install(|| render(&camera, &world, &f32_settings, &|_| {}, &never).unwrap())
            })
        });
        // Diffraction at the stop and the microlenses (issue 27: airy at most 1.3× off).
        for mode in [DiffractionMode::Airy, DiffractionMode::Hurb] {
            let diffracted = RenderSettings {
                diffraction: DiffractionSettings {
                    mode,
                    ..DiffractionSettings::default()
                },
                ..settings.clone()
            };
            g.bench_function(format!("white_{}/{threads}t", mode.name()), |bench| {
                bench.iter(|| {
                    pool.install(|| {
                        render(
                            &camera,
                            &UniformEmitter([1.0; 3]),
                            &diffracted,
                            &|_| {},
                            &never,
                        )
                        .unwrap()
                    })
                })
            });
        }
        g.bench_function(format!("lens_only/{threads}t"), |bench| {
            use rayon::prelude::*;
            bench.iter(|| {
                pool.install(|| {
                    blocks
                        .par_iter()
                        .map(|b| {
                            let mut b = b.clone();
                            trace_block(&flat, &mut b, Direction::Reverse);
                            b.status.iter().filter(|&&s| s == ALIVE).count()
                        })
                        .sum::<usize>()
                })
            })
        });
        for (name, scene) in [
            ("white", &UniformEmitter([1.0; 3]) as &dyn SceneRadiance),
            ("star", &fpc_world),
        ] {
            g.bench_function(format!("fpc_hex3_{name}/{threads}t"), |bench| {
                bench.iter(|| {
                    pool.install(|| render(&fpc, scene, &settings, &|_| {}, &never).unwrap())
                })
            });
        }
    }
    g.finish();

    // FPC / SPC time ratio, same process, interleaved, best of 5 (1 thread).
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let best = |camera: &Camera, scene: &dyn SceneRadiance| {
        (0..5)
            .map(|_| {
                let t = std::time::Instant::now();
                pool.install(|| render(camera, scene, &settings, &|_| {}, &never).unwrap());
                t.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    for (name, spc_scene, fpc_scene) in [
        (
            "white",
            &UniformEmitter([1.0; 3]) as &dyn SceneRadiance,
            &UniformEmitter([1.0; 3]) as &dyn SceneRadiance,
        ),
        ("star", &world, &fpc_world),
    ] {
        let (t_spc, t_fpc) = (best(&camera, spc_scene), best(&fpc, fpc_scene));
        println!(
            "fpc_hex3_{name} / {name} (1 thread, best of 5): {:.3} ({t_fpc:.3} s / {t_spc:.3} s; target ≤ 1.10)",
            t_fpc / t_spc
        );
    }

    let stats = RenderStats::default();
    render_with_stats(&camera, &world, &settings, &|_| {}, &never, &stats).unwrap();
    println!(
        "stage breakdown (star scene, {SPP} spp):\n{}",
        stats.report()
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
