//! Exact lens tracing throughput (Criterion): for each lens in lenses/, rays/s of
//! - `scalar_f64`: the plain one-ray-at-a-time tracer (`optics::trace::trace`), the baseline;
//! - `soa_f64`: structure-of-arrays blocks of 256 rays (`optics::batch::f64x`), exact;
//! - `soa_f32`: the same kernel in f32 (`optics::batch::f32x`); its error against f64 is printed;
//! - `sqrt_div_floor`: a ceiling, not a tracer: per ray and surface only the square roots and the
//!   divide no exact trace can skip (sphere root, the divide of the stable quadratic, and Snell's
//!   root where the surface refracts), in the same blocks and CPU clones as `soa_f64`. Its rays/s
//!   bound the f64 kernel on this machine from above.
//!
//! Rays: forward, from 5 mm in front of the lens, uniform over the entrance pupil and over field
//! angles up to the 23.22 mm sensor half-diagonal (vignetted rays count: they are traced until they
//! stop). Quick run: `cargo bench --bench lens_trace -- --warm-up-time 1 --measurement-time 2`.
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use plenosim::optics::aperture::DEFAULT_FIELD_HALF_DIAGONAL_MM;
use plenosim::optics::batch::{bench_rays, f32x, f64x, ALIVE, BLOCK};
use plenosim::optics::file::load_lens;
use plenosim::optics::trace::{trace, Direction, Ray};

const RAYS: usize = 16 * BLOCK;

fn lenses() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("lenses");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("lenses/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

fn blocks64(rays: &[Ray]) -> Vec<f64x::Block> {
    rays.chunks(BLOCK).map(f64x::Block::from_rays).collect()
}

fn blocks32(rays: &[Ray]) -> Vec<f32x::Block> {
    rays.chunks(BLOCK).map(f32x::Block::from_rays).collect()
}

/// The `sqrt_div_floor` kernel: for each surface (`refracts[s]`: 2 roots + 1 divide, else 1 + 1)
/// over all lanes, a dependent root–divide chain per lane (the divide feeds on the first root, the
/// second root on the divide, as in a trace step).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx2+fma",
    "x86_64+avx2+fma"
))]
fn sqrt_div_floor(refracts: &[bool], a: &mut [f64; BLOCK], b: &mut [f64; BLOCK]) {
    for &r in refracts {
        if r {
            for l in 0..BLOCK {
                let q = (a[l] * a[l] + 1.0).sqrt();
                let t = b[l] / q;
                a[l] = t;
                b[l] = (t * t + 0.5).sqrt();
            }
        } else {
            for l in 0..BLOCK {
                let q = (a[l] * a[l] + 1.0).sqrt();
                a[l] = b[l] / q;
            }
        }
    }
}

fn bench(c: &mut Criterion) {
    for path in lenses() {
        let lens = load_lens(&path).expect("lens loads");
        let st = lens.design_state().expect("design state");
        let rays = bench_rays(&st, RAYS, DEFAULT_FIELD_HALF_DIAGONAL_MM, 42).expect("rays");
        let f64l = f64x::FlatLens::new(&st);
        let f32l = f32x::FlatLens::new(&st);
        // f32 accuracy against f64 (position on the last surface, passed rays)
        let mut a = blocks64(&rays);
        let mut b = blocks32(&rays);
        let mut errs = vec![];
        let mut passed = 0;
        for (x, y) in a.iter_mut().zip(b.iter_mut()) {
            f64x::trace_block(&f64l, x, Direction::Forward);
            f32x::trace_block(&f32l, y, Direction::Forward);
            for l in 0..BLOCK {
                if x.status[l] == ALIVE {
                    passed += 1;
                }
                if x.status[l] == ALIVE && y.status[l] == ALIVE {
                    let d = ((x.ox[l] - y.ox[l] as f64).powi(2)
                        + (x.oy[l] - y.oy[l] as f64).powi(2)
                        + (x.oz[l] - y.oz[l] as f64).powi(2))
                    .sqrt();
                    errs.push(d);
                }
            }
        }
        errs.sort_by(|p, q| p.total_cmp(q));
        let med = errs.get(errs.len() / 2).copied().unwrap_or(f64::NAN);
        let max = errs.last().copied().unwrap_or(f64::NAN);
        println!(
            "{}: {} surfaces, {:.1} % of rays pass; f32 vs f64 position error on the last surface: median {:.2e} mm, max {:.2e} mm",
            lens.name,
            st.len(),
            100.0 * passed as f64 / RAYS as f64,
            med,
            max
        );
        let name = path.file_stem().unwrap().to_string_lossy().to_string();
        let mut g = c.benchmark_group(format!("lens_trace/{name}"));
        g.throughput(Throughput::Elements(RAYS as u64));
        g.bench_function(BenchmarkId::from_parameter("scalar_f64"), |bch| {
            bch.iter(|| {
                let mut n = 0usize;
                for r in &rays {
                    n += trace(&st, *r, Direction::Forward).passed().is_some() as usize;
                }
                n
            })
        });
        let base64 = blocks64(&rays);
        let base32 = blocks32(&rays);
        g.bench_function(BenchmarkId::from_parameter("soa_f64"), |bch| {
            let mut work = base64.clone();
            bch.iter(|| {
                work.clone_from_slice(&base64);
                for blk in work.iter_mut() {
                    f64x::trace_block(&f64l, blk, Direction::Forward);
                }
                work[0].status[0]
            })
        });
        g.bench_function(BenchmarkId::from_parameter("soa_f32"), |bch| {
            let mut work = base32.clone();
            bch.iter(|| {
                work.clone_from_slice(&base32);
                for blk in work.iter_mut() {
                    f32x::trace_block(&f32l, blk, Direction::Forward);
                }
                work[0].status[0]
            })
        });
        let refracts: Vec<bool> = f64l.surfaces.iter().map(|s| s.refract).collect();
        g.bench_function(BenchmarkId::from_parameter("sqrt_div_floor"), |bch| {
            let (mut x, mut y) = ([0.5f64; BLOCK], [1.5f64; BLOCK]);
            bch.iter(|| {
                for _ in 0..RAYS / BLOCK {
                    x = [0.5; BLOCK];
                    sqrt_div_floor(&refracts, &mut x, &mut y);
                }
                x[0] + y[BLOCK - 1]
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
