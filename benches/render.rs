//! Embree ray caster: a 640x480 render of a cluttered tabletop (10 objects of
//! 10k–50k triangles each on a table plane), 10k batched rays, and the scene build.
use avplug::backends::native::{BuildQuality, EmbreeDevice, EmbreeScene};
use std::f64::consts::PI;

use avplug::geometry::look_at;
use avplug::geometry::TriangleMesh;
use avplug::render::{Ray, RayCaster, RenderByRays};
use avplug::sensor::Intrinsics;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A UV sphere: `2 * slices * (stacks - 1)` triangles.
fn uv_sphere(centre: Point3<f64>, radius: f64, stacks: u32, slices: u32) -> TriangleMesh {
    let mut v = vec![centre + Vector3::z() * radius, centre - Vector3::z() * radius];
    for i in 1..stacks {
        let theta = PI * i as f64 / stacks as f64;
        for j in 0..slices {
            let phi = 2.0 * PI * j as f64 / slices as f64;
            v.push(centre + radius * Vector3::new(theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()));
        }
    }
    let ring = |i: u32, j: u32| 2 + (i - 1) * slices + j % slices;
    let mut t = Vec::new();
    for j in 0..slices {
        t.push([0, ring(1, j), ring(1, j + 1)]);
        t.push([1, ring(stacks - 1, j + 1), ring(stacks - 1, j)]);
        for i in 1..stacks - 1 {
            t.push([ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)]);
            t.push([ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)]);
        }
    }
    TriangleMesh::new("sphere", v, t).unwrap()
}

/// A capped cylinder standing on `base`: `2 * slices * (rings + 1)` triangles.
fn cylinder(base: Point3<f64>, radius: f64, height: f64, rings: u32, slices: u32) -> TriangleMesh {
    let mut v = vec![base, base + Vector3::z() * height];
    for i in 0..=rings {
        let z = height * i as f64 / rings as f64;
        for j in 0..slices {
            let phi = 2.0 * PI * j as f64 / slices as f64;
            v.push(base + Vector3::new(radius * phi.cos(), radius * phi.sin(), z));
        }
    }
    let at = |i: u32, j: u32| 2 + i * slices + j % slices;
    let mut t = Vec::new();
    for j in 0..slices {
        t.push([0, at(0, j + 1), at(0, j)]);
        t.push([1, at(rings, j), at(rings, j + 1)]);
        for i in 0..rings {
            t.push([at(i, j), at(i, j + 1), at(i + 1, j + 1)]);
            t.push([at(i, j), at(i + 1, j + 1), at(i + 1, j)]);
        }
    }
    TriangleMesh::new("cylinder", v, t).unwrap()
}

/// Ten objects of 10k–50k triangles in a 0.4 m x 0.4 m worksurface, plus the table.
fn clutter() -> Vec<TriangleMesh> {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut meshes = vec![TriangleMesh::new(
        "table",
        vec![
            Point3::new(-0.5, -0.5, 0.0),
            Point3::new(0.5, -0.5, 0.0),
            Point3::new(0.5, 0.5, 0.0),
            Point3::new(-0.5, 0.5, 0.0),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )
    .unwrap()];
    for k in 0..10 {
        let at = Point3::new(rng.random_range(-0.17..0.17), rng.random_range(-0.17..0.17), 0.0);
        let size = rng.random_range(0.02..0.04);
        let detail = rng.random_range(0.0..1.0);
        meshes.push(if k % 2 == 0 {
            let stacks = 72 + (detail * 83.0) as u32; // 2 * slices * (stacks - 1): 10k..50k
            uv_sphere(at + Vector3::z() * size, size, stacks, stacks + 2)
        } else {
            let slices = 100 + (detail * 110.0) as u32;
            cylinder(at, size, 3.0 * size, slices / 2, slices)
        });
    }
    meshes
}

fn build(device: &EmbreeDevice, meshes: &[TriangleMesh], quality: BuildQuality) -> EmbreeScene {
    let mut b = device.scene_builder_with_quality(quality).unwrap();
    for m in meshes {
        b.add_mesh(m).unwrap();
    }
    b.commit().unwrap()
}

fn render(c: &mut Criterion) {
    let meshes = clutter();
    let triangles: Vec<usize> = meshes[1..].iter().map(|m| m.triangles.len()).collect();
    eprintln!("objects' triangles: {triangles:?} (total {})", triangles.iter().sum::<usize>());
    let device = EmbreeDevice::new().unwrap();
    let scene = build(&device, &meshes, BuildQuality::default());
    let k = Intrinsics::default();
    let eye = Point3::new(0.3, -0.2, 0.5);
    let pose = look_at(&eye, &Point3::origin(), &Vector3::x()).unwrap();
    let frame = scene.render(&k, &pose).unwrap();
    let objects = frame.ids.iter().filter(|&&id| id != 0 && id != avplug::render::NO_HIT).count();
    eprintln!("object pixels: {objects} of {}", frame.ids.len());

    c.bench_function("embree_render_640x480_10_objects", |b| b.iter(|| scene.render(&k, &pose).unwrap()));
    // What the f64 depths (docs/conventions.md §8) cost: Embree's own f32 depths, same buffers.
    let (mut depth, mut ids) = (vec![0f32; k.width * k.height], vec![0u32; k.width * k.height]);
    c.bench_function("embree_render_640x480_10_objects_embree_f32_depth", |b| {
        b.iter(|| scene.render_embree_depth_into(&k, &pose, &mut depth, &mut ids).unwrap())
    });
    c.bench_function("embree_render_640x480_10_objects_into", |b| {
        b.iter(|| scene.render_into(&k, &pose, &mut depth, &mut ids).unwrap())
    });
    c.bench_function("embree_render_640x480_via_single_rays", |b| {
        b.iter(|| RenderByRays(&scene).render(&k, &pose).unwrap())
    });
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let rays: Vec<Ray> = (0..10_000)
        .map(|_| {
            let target = Point3::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), 0.0);
            Ray::new(eye, (target - eye).normalize())
        })
        .collect();
    c.bench_function("embree_intersect_10k_rays", |b| b.iter(|| scene.intersect(&rays).unwrap()));
    c.bench_function("embree_occluded_10k_rays", |b| b.iter(|| scene.occluded(&rays).unwrap()));
    let mut g = c.benchmark_group("embree_build");
    g.sample_size(10);
    for q in [BuildQuality::Low, BuildQuality::Medium] {
        g.bench_function(format!("embree_build_10_objects_{q:?}"), |b| b.iter(|| build(&device, &meshes, q)));
    }
    g.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
