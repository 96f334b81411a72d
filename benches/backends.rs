//! Native and pure-Rust backends side by side on the same inputs: OctoMap vs
//! `VoxelMap` (640x480 frame at 1 cm, discretized and plain; 10k rays), CGAL vs
//! `PureMinkowski` (100-gon ⊕ 20-gon), OpenCV vs `PureContours` (contours
//! and morphology of a 400x400 grid). The inputs are those of benches/map.rs,
//! benches/geometry.rs and benches/contour.rs.
use avplug::backends::native::{CgalMinkowski, OcTree, OpenCvContours};
use std::f64::consts::TAU;
use std::hint::black_box;

use avplug::geometry::{ContourTracer, Kernel, MinkowskiSum, Polygon, PolygonWithHoles, PureContours, PureMinkowski};
use avplug::map::{InsertOptions, OccupancyMap, RayBatches, UnknownPolicy, VoxelMap};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point2;

// The benches' fixtures and the tests' (`fixtures::support`); a bench uses a few.
#[allow(unused)]
mod fixtures;
use fixtures::support::{synthetic_frame, VIEW_RADIUS};
use fixtures::{bench_insert, blobs};

const RESOLUTION: f64 = 0.01;

fn occupancy(c: &mut Criterion) {
    let (eye, points) = synthetic_frame();
    for (name, options) in [
        ("insert_640x480_1cm_discretized", InsertOptions { discretize: true, ..Default::default() }),
        ("insert_640x480_1cm_plain", InsertOptions::default()),
    ] {
        let mut group = c.benchmark_group(name);
        group.sample_size(10);
        group.bench_function("octomap", |b| {
            bench_insert(b, || OcTree::new(RESOLUTION).unwrap(), &points, eye, &options)
        });
        group.bench_function("voxel_map", |b| {
            bench_insert(b, || VoxelMap::new(RESOLUTION).unwrap(), &points, eye, &options)
        });
        group.finish();
    }

    let mut native = OcTree::new(RESOLUTION).unwrap();
    let mut pure = VoxelMap::new(RESOLUTION).unwrap();
    native.insert_point_cloud(&points, eye, &InsertOptions::default()).unwrap();
    pure.insert_point_cloud(&points, eye, &InsertOptions::default()).unwrap();
    let rays = fixtures::planner_like_rays(7, 10_000);
    assert_eq!(
        native.cast_rays(&rays, VIEW_RADIUS, UnknownPolicy::PassThrough).unwrap(),
        pure.cast_rays(&rays, VIEW_RADIUS, UnknownPolicy::PassThrough).unwrap()
    );
    let mut group = c.benchmark_group("cast_10k_rays_batched");
    group.sample_size(20);
    group.bench_function("octomap", |b| {
        b.iter(|| black_box(native.cast_rays(&rays, VIEW_RADIUS, UnknownPolicy::PassThrough).unwrap()))
    });
    group.bench_function("voxel_map", |b| {
        b.iter(|| black_box(pure.cast_rays(&rays, VIEW_RADIUS, UnknownPolicy::PassThrough).unwrap()))
    });
    group.finish();
}

fn regular(n: usize, r: f64) -> Polygon {
    Polygon {
        vertices: (0..n).map(|i| TAU * i as f64 / n as f64).map(|a| Point2::new(r * a.cos(), r * a.sin())).collect(),
    }
}

fn lobed(n: usize, base: f64, bump: f64, lobes: f64) -> Polygon {
    Polygon {
        vertices: (0..n)
            .map(|i| TAU * i as f64 / n as f64)
            .map(|a| {
                let r = base + bump * (lobes * a).cos();
                Point2::new(r * a.cos(), r * a.sin())
            })
            .collect(),
    }
}

fn star(n: usize, inner: f64, outer: f64) -> Polygon {
    Polygon {
        vertices: (0..n)
            .map(|i| {
                let a = TAU * i as f64 / n as f64;
                let r = if i % 2 == 0 { outer } else { inner };
                Point2::new(r * a.cos(), r * a.sin())
            })
            .collect(),
    }
}

fn minkowski(c: &mut Criterion) {
    let footprint = regular(20, 0.03);
    for (name, region) in [
        ("minkowski_lobed100_plus_20gon", PolygonWithHoles::without_holes(lobed(100, 0.15, 0.04, 5.0))),
        ("minkowski_spiky100_plus_20gon", PolygonWithHoles::without_holes(star(100, 0.12, 0.2))),
    ] {
        let mut group = c.benchmark_group(name);
        group.bench_function("cgal", |b| {
            b.iter(|| CgalMinkowski.minkowski_sum(black_box(&region), &footprint).unwrap())
        });
        group.bench_function("pure", |b| {
            b.iter(|| PureMinkowski.minkowski_sum(black_box(&region), &footprint).unwrap())
        });
        group.finish();
    }
}

fn contours(c: &mut Criterion) {
    let grid = blobs();
    let (native, pure) = (OpenCvContours::new(), PureContours::new());
    assert_eq!(native.contours(&grid).unwrap(), pure.contours(&grid).unwrap());
    let tracers: [(&str, &dyn ContourTracer); 2] = [("opencv", &native), ("pure", &pure)];
    let mut group = c.benchmark_group("contours_400x400_20_blobs");
    for (name, t) in tracers {
        group.bench_function(name, |b| b.iter(|| t.contours(black_box(&grid)).unwrap()));
    }
    group.finish();
    let mut group = c.benchmark_group("dilate_400x400_ellipse7");
    for (name, t) in tracers {
        group.bench_function(name, |b| b.iter(|| t.dilate(black_box(&grid), Kernel::Ellipse(7), 1).unwrap()));
    }
    group.finish();
}

criterion_group!(benches, occupancy, minkowski, contours);
criterion_main!(benches);
