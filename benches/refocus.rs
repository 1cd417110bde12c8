//! Light-field benches (issue 9 rows "one refocus", "shift search", "decode"): one refocus of a
//! 129 × 129 × 9 × 9 RGB f32 light field with each method, a full shift search, and decoding a
//! 1161 × 1161 RGB raw; a plain copy of the same bytes (1 and 2 threads) is the in-run baseline.
//! Throughput is reported in bytes of light field read (refocus) or written (decode).
//! Quick run: `cargo bench --bench refocus -- --warm-up-time 1 --measurement-time 2`.
use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use plenosim::lightfield::decode::{DecodeOptions, Decoder, Interpolation};
use plenosim::lightfield::synthetic::{light_field_with_disparity, Texture};
use plenosim::lightfield::{search_shift, PlanarImage, RefocusMethod, Refocuser, SearchOptions, ShiftRange};
use rayon::prelude::*;

fn star_lf(channels: usize) -> plenosim::lightfield::LightField {
    light_field_with_disparity(129, 9, channels, 0.37, Texture::Star { spokes: 16, r0_px: 12.0 }, 0.0, 1).unwrap()
}

fn copy_baseline(c: &mut Criterion) {
    let n = 129 * 129 * 81 * 3;
    let src = vec![1.0f32; n];
    let mut dst = vec![0.0f32; n];
    let mut g = c.benchmark_group("copy");
    g.throughput(Throughput::Bytes((n * 4) as u64));
    g.bench_function("1 thread", |b| b.iter(|| dst.copy_from_slice(black_box(&src))));
    g.bench_function("rayon", |b| {
        b.iter(|| {
            dst.par_chunks_mut(1 << 16)
                .zip(src.par_chunks(1 << 16))
                .for_each(|(d, s)| d.copy_from_slice(s))
        })
    });
    g.finish();
}

fn refocus(c: &mut Criterion) {
    let lf = star_lf(3);
    let mut g = c.benchmark_group("refocus 129x129x9x9 RGB");
    g.throughput(Throughput::Bytes(lf.bytes() as u64));
    for method in RefocusMethod::ALL {
        let r = Refocuser::new(&lf, method);
        g.bench_with_input(BenchmarkId::new("refocus", method.name()), &r, |b, r| {
            b.iter(|| r.refocus(black_box(0.371)).unwrap())
        });
    }
    g.sample_size(10);
    g.bench_function("phase-shift prepare (once per light field)", |b| {
        b.iter(|| Refocuser::new(black_box(&lf), RefocusMethod::PhaseShift))
    });
    g.finish();
}

fn search(c: &mut Criterion) {
    let lf = star_lf(3);
    let mut g = c.benchmark_group("shift search -1..1 RGB");
    g.sample_size(10);
    for method in RefocusMethod::ALL {
        let opts = SearchOptions { method, ..SearchOptions::new(ShiftRange::new(-1.0, 1.0).unwrap()) };
        let n = search_shift(&lf, &opts).unwrap().evaluations;
        println!("search with {method}: {n} evaluations");
        g.bench_function(method.name(), |b| b.iter(|| search_shift(black_box(&lf), &opts).unwrap()));
    }
    g.finish();
}

/// A 1161 × 1161 white image (129 × 129 microlens images, pitch 9 px, MICs on pixel centres) and a raw.
fn raw_and_white(rotation_rad: f64) -> (PlanarImage, PlanarImage) {
    let (w, p) = (1161usize, 9.0f64);
    let c0 = (w as f64 - 1.0) / 2.0;
    let (s, co) = rotation_rad.sin_cos();
    let mut white = vec![0.0f32; w * w];
    for y in 0..w {
        for x in 0..w {
            let (dx, dy) = (x as f64 - c0, y as f64 - c0);
            let (u, v) = ((co * dx + s * dy) / p, (-s * dx + co * dy) / p);
            let (fu, fv) = ((u - u.round()) * p, (v - v.round()) * p);
            let r = fu.hypot(fv);
            white[y * w + x] = (0.05 + if r < 4.4 { 0.5 + 0.5 * (std::f64::consts::PI * r / 4.4).cos() } else { 0.0 }) as f32;
        }
    }
    let raw: Vec<f32> = (0..3).flat_map(|ch| white.iter().map(move |v| v * (0.3 + 0.2 * ch as f32))).collect();
    (PlanarImage::new(w, w, 3, raw).unwrap(), PlanarImage::new(w, w, 1, white).unwrap())
}

fn decode(c: &mut Criterion) {
    let mut g = c.benchmark_group("decode 1161x1161 RGB");
    for (name, rot, interp) in
        [("exact", 0.0, Interpolation::Auto), ("bilinear (rotated 0.5°)", 0.5f64.to_radians(), Interpolation::Auto)]
    {
        let (raw, white) = raw_and_white(rot);
        let dec = Decoder::from_white(&white, &DecodeOptions { interpolation: interp, ..Default::default() }).unwrap();
        let lf = dec.decode(&raw).unwrap();
        println!("decode {name}: mode {:?}, light field {:?}", dec.mode(), dec.shape());
        g.throughput(Throughput::Bytes(lf.bytes() as u64));
        g.bench_function(name, |b| b.iter(|| dec.decode(black_box(&raw)).unwrap()));
        if rot == 0.0 {
            g.sample_size(10);
            g.bench_function("calibrate from white (MIC detection)", |b| {
                b.iter(|| Decoder::from_white(black_box(&white), &DecodeOptions::default()).unwrap())
            });
            g.sample_size(100);
        }
    }
    g.finish();
}

criterion_group!(benches, copy_baseline, refocus, search, decode);
criterion_main!(benches);
