//! Benchmarks of the native bridges (filled per library).
use criterion::{criterion_group, criterion_main, Criterion};

fn versions(c: &mut Criterion) {
    c.bench_function("native_versions", |b| b.iter(avplug::backends::native_versions));
}

criterion_group!(benches, versions);
criterion_main!(benches);
