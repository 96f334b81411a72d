//! Benchmarks of the object world: generating the built-in objects and the
//! light bulb's stable poses.
use avplug::scene::BuiltinObject;
use criterion::{criterion_group, criterion_main, Criterion};

fn generate(c: &mut Criterion) {
    for object in BuiltinObject::ALL {
        c.bench_function(&format!("generate_{}", object.name()), |b| b.iter(|| object.model().unwrap()));
    }
}

fn stable_poses(c: &mut Criterion) {
    let bulb = BuiltinObject::Lightbulb.model().unwrap();
    c.bench_function("stable_poses_lightbulb", |b| b.iter(|| bulb.stable_poses().unwrap()));
    let poses = bulb.stable_poses().unwrap();
    c.bench_function("footprint_lightbulb", |b| b.iter(|| poses[0].footprint(&bulb.mesh.vertices, 0.5).unwrap()));
}

criterion_group!(benches, generate, stable_poses);
criterion_main!(benches);
