//! Camera samples per second (Criterion) on the demo SPC — Sironar-N 100 mm f/5.6 focused at 500 mm,
//! paper-small sensor (387² px, 43 × 43 microlenses) — for
//! - `white`: pixel → MLA → main lens (block trace) → uniform emitter;
//! - `star`: the same into an Embree scene (a textured Siemens-star quad);
//! - `star_f32_trace`: `star` with the main lens traced in f32;
//! - `white_airy`, `white_hurb`: `white` with diffraction at the stop and the microlenses;
//! - `lens_only`: the baseline, the main-lens block trace alone of as many rays (from the MLA);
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
    }
    g.finish();

    let stats = RenderStats::default();
    render_with_stats(&camera, &world, &settings, &|_| {}, &never, &stats).unwrap();
    println!(
        "stage breakdown (star scene, {SPP} spp):\n{}",
        stats.report()
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
