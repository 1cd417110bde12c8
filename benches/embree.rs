//! Embree ray throughput (rays/s): a target quad and a ~100k-triangle sphere, coherent and random
//! rays, single vs batch (one query per ray) vs coherent packets (8 or 16 rays, `Scene::packet_width`), rayon pools of 1 and 2 threads; plus a pure-Rust analytic
//! ray–plane intersection of the same quad, to show what Embree costs on the simplest scene.
//!
//! Run: `cargo bench --bench embree -- --warm-up-time 1 --measurement-time 2`
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::DVec3;
use plenosim::scene::housing::uv_sphere;
use plenosim::scene::{EmbreeError, Hit, Ray, Scene, SceneBuilder, Transform, TriangleMesh};
use rayon::prelude::*;

const N_RAYS: usize = 1 << 16;
const Z_MM: f64 = 500.0;
const HALF_MM: f64 = 50.0;
const CHUNK: usize = 1024;

struct Rng(u64);
impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Pinhole rays from the origin through a 256 × 256 grid over the target, in scan order.
fn coherent_rays() -> Vec<Ray> {
    let n = (N_RAYS as f64).sqrt() as usize;
    (0..N_RAYS)
        .map(|i| {
            let (x, y) = ((i % n) as f64 / n as f64, (i / n) as f64 / n as f64);
            let p = DVec3::new((2.0 * x - 1.0) * HALF_MM, (2.0 * y - 1.0) * HALF_MM, Z_MM);
            Ray::new(DVec3::ZERO, p.normalize())
        })
        .collect()
}

/// Rays from random points of a 20 mm aperture to random points of the target square.
fn random_rays() -> Vec<Ray> {
    let mut r = Rng(42);
    (0..N_RAYS)
        .map(|_| {
            let o = DVec3::new(20.0 * r.next_f64() - 10.0, 20.0 * r.next_f64() - 10.0, 0.0);
            let p = DVec3::new(
                (2.0 * r.next_f64() - 1.0) * HALF_MM,
                (2.0 * r.next_f64() - 1.0) * HALF_MM,
                Z_MM,
            );
            Ray::new(o, (p - o).normalize())
        })
        .collect()
}

fn commit(mesh: &TriangleMesh) -> Scene {
    let mut b = SceneBuilder::new().expect("Embree device");
    b.add_mesh(&mesh.positions, &mesh.triangles).expect("mesh");
    b.commit().expect("commit")
}

/// Analytic ray vs the square |x|, |y| ≤ HALF at z = Z (the same quad Embree gets).
fn analytic_quad(ray: &Ray) -> Option<f64> {
    if ray.direction.z == 0.0 {
        return None;
    }
    let t = (Z_MM - ray.origin.z) / ray.direction.z;
    if t < ray.t_near || t > ray.t_far {
        return None;
    }
    let p = ray.at(t);
    (p.x.abs() <= HALF_MM && p.y.abs() <= HALF_MM).then_some(t)
}

fn bench(c: &mut Criterion) {
    let quad = TriangleMesh::quad(2.0 * HALF_MM, 2.0 * HALF_MM)
        .transformed(&Transform::translation(DVec3::new(0.0, 0.0, Z_MM)));
    // 2 · 224 · (225 − 1) = 100 352 triangles; radius 50 mm fills the same square.
    let sphere = uv_sphere(HALF_MM, 225, 224)
        .transformed(&Transform::translation(DVec3::new(0.0, 0.0, Z_MM)));
    let scenes = [("quad", commit(&quad)), ("mesh100k", commit(&sphere))];
    let rays = [("coherent", coherent_rays()), ("random", random_rays())];
    let pools: Vec<(usize, rayon::ThreadPool)> = [1usize, 2]
        .into_iter()
        .map(|n| {
            (
                n,
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build()
                    .expect("pool"),
            )
        })
        .collect();

    let mut g = c.benchmark_group("embree");
    g.throughput(Throughput::Elements(N_RAYS as u64));
    g.sample_size(10);
    for (scene_name, scene) in &scenes {
        for (ray_name, rs) in &rays {
            for (threads, pool) in &pools {
                let id = format!("{scene_name}/{ray_name}/{threads}t");
                g.bench_function(BenchmarkId::new("single", &id), |b| {
                    b.iter(|| {
                        pool.install(|| {
                            rs.par_chunks(CHUNK)
                                .map(|ch| {
                                    ch.iter().filter(|r| scene.intersect(r).is_some()).count()
                                })
                                .sum::<usize>()
                        })
                    })
                });
                let mut hits: Vec<Option<Hit>> = vec![None; rs.len()];
                type Query = fn(&Scene, &[Ray], &mut [Option<Hit>]) -> Result<(), EmbreeError>;
                let queries: [(&str, Query); 2] = [
                    ("batch", Scene::intersect_batch),
                    ("packets", Scene::intersect_coherent),
                ];
                for (name, query) in queries {
                    g.bench_function(BenchmarkId::new(name, &id), |b| {
                        b.iter(|| {
                            pool.install(|| {
                                rs.par_chunks(CHUNK)
                                    .zip(hits.par_chunks_mut(CHUNK))
                                    .for_each(|(r, h)| query(scene, r, h).expect(name))
                            });
                            black_box(&hits);
                        })
                    });
                }
            }
        }
    }
    for (ray_name, rs) in &rays {
        g.bench_function(
            BenchmarkId::new("analytic_quad", format!("{ray_name}/1t")),
            |b| {
                b.iter(|| {
                    rs.iter()
                        .filter(|r| analytic_quad(black_box(r)).is_some())
                        .count()
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
