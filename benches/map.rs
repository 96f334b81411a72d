//! OctoMap benchmarks: inserting a synthetic 640x480 frame at 1 cm (plain,
//! discretized, limited to a workspace box) and 10k ray casts (serial and
//! batched in parallel).
//!
//! The frame is analytic: a camera on the 0.6 m view sphere (polar angle
//! 35 deg) looks at the origin of a 1.2 m x 1.2 m table (z = 0) with three
//! boxes on it; each pixel's depth is the nearest ray hit.
use avplug::backends::native::OcTree;
use std::hint::black_box;

use avplug::map::{Aabb, InsertOptions, OccupancyMap, RayBatches, UnknownPolicy};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point3;

// The benches' fixtures and the tests' (`fixtures::support`); a bench uses a few.
#[allow(unused)]
mod fixtures;
use fixtures::bench_insert;
use fixtures::support::{synthetic_frame, VIEW_RADIUS};

const RESOLUTION: f64 = 0.01;

fn inserts(c: &mut Criterion) {
    let (eye, points) = synthetic_frame();
    let workspace = Aabb::new(Point3::new(-0.25, -0.25, -0.02), Point3::new(0.25, 0.25, 0.28)).unwrap();
    let mut group = c.benchmark_group("octomap_insert_640x480_1cm");
    group.sample_size(10);
    let cases = [
        ("plain", InsertOptions::default()),
        ("discretized", InsertOptions { discretize: true, ..Default::default() }),
        ("box_limited", InsertOptions { bounds: Some(workspace), ..Default::default() }),
    ];
    for (name, options) in cases {
        group.bench_function(name, |b| bench_insert(b, || OcTree::new(RESOLUTION).unwrap(), &points, eye, &options));
    }
    group.finish();
}

fn ray_casts(c: &mut Criterion) {
    let (eye, points) = synthetic_frame();
    let mut map = OcTree::new(RESOLUTION).unwrap();
    map.insert_point_cloud(&points, eye, &InsertOptions::default()).unwrap();
    // Planner-like queries: from just above the worksurface outward over the
    // upper hemisphere, unknown cells passable, up to the view sphere.
    let rays = fixtures::planner_like_rays(7, 10_000);
    let mut group = c.benchmark_group("octomap_cast_10k_rays");
    group.sample_size(20);
    group.bench_function("serial", |b| {
        b.iter(|| {
            for (o, d) in &rays {
                black_box(map.cast_ray(*o, *d, VIEW_RADIUS, UnknownPolicy::PassThrough).unwrap());
            }
        })
    });
    group.bench_function("batched_parallel", |b| {
        b.iter(|| black_box(map.cast_rays(&rays, VIEW_RADIUS, UnknownPolicy::PassThrough).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, inserts, ray_casts);
criterion_main!(benches);
