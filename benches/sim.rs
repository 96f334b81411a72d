//! Benchmarks of the simulated world: sampling tier scenes and rendering a
//! 10-object scene at 640x480.
use avplug::backends::Backends;
use avplug::geometry::View;
use avplug::geometry::{SphericalAngles, ViewSphere};

use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, SamplerOptions, Scene, SimScene};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point3;

fn sampling(c: &mut Criterion) {
    let env = Environment::new(EnvironmentKind::Tabletop);
    for tier in 1..=3 {
        let set = ObjectSet::tier(tier).unwrap();
        // Objects are prepared once per process; warm the caches.
        sample_scene(&env, &set, 0, &SamplerOptions::default()).unwrap();
        let mut seed = 0;
        c.bench_function(&format!("sample_tier{tier}"), |b| {
            b.iter(|| {
                seed += 1;
                sample_scene(&env, &set, seed, &SamplerOptions::default()).unwrap()
            })
        });
    }
}

fn rendering(c: &mut Criterion) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/tabletop_tier3.toml");
    let scene = Scene::load(path).unwrap();
    c.bench_function("build_sim_scene_tier3", |b| {
        b.iter(|| SimScene::new(scene.clone(), Backends::default().ray_casters).unwrap())
    });
    let sim = SimScene::new(scene, Backends::default().ray_casters).unwrap();
    let view = View::on_sphere(
        &ViewSphere::new(0.6).unwrap(),
        SphericalAngles { polar_deg: 45.0, azimuth_deg: 10.0 },
        Point3::origin(),
    );
    c.bench_function("render_640x480_tier3", |b| b.iter(|| sim.render(&view).unwrap()));
}

criterion_group!(benches, sampling, rendering);
criterion_main!(benches);
