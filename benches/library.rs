//! Time to load and analyse the whole lens library (index + every JSON, import, first-order data at
//! every tabulated zoom position, exact on-axis bundle check), in parallel with rayon.
use criterion::{criterion_group, criterion_main, Criterion};
use plenosim::optics::library::{find_library_dir, load_library};

fn bench(c: &mut Criterion) {
    let dir = match find_library_dir(None) {
        Ok(d) => d,
        Err(e) => {
            eprintln!("library bench skipped: {e}");
            return;
        }
    };
    let mut g = c.benchmark_group("library");
    g.sample_size(10);
    g.bench_function("load_and_analyse_all", |b| {
        b.iter(|| {
            let lib = load_library(&dir).expect("library");
            assert!(lib.lenses.len() > 600);
            lib
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
