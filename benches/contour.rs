//! Contours and morphology of a 400x400 occupancy grid with ~20 blobs (the
//! size of the 0.4 m worksurface slice at 1 mm, or a 4 m one at 1 cm).
use avplug::backends::native::OpenCvContours;
use avplug::geometry::{ChainApproximation, ContourTracer, Kernel};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

// The benches' fixtures and the tests' (`fixtures::support`); a bench uses a few.
#[allow(unused)]
mod fixtures;
use fixtures::blobs;

fn contour(c: &mut Criterion) {
    let grid = blobs();
    let all = OpenCvContours::new();
    let simple = OpenCvContours::with_approximation(ChainApproximation::Simple);
    c.bench_function("contours_400x400_20_blobs", |b| b.iter(|| all.contours(black_box(&grid)).unwrap()));
    c.bench_function("contours_400x400_20_blobs_simple", |b| b.iter(|| simple.contours(black_box(&grid)).unwrap()));
    c.bench_function("erode_400x400_square3", |b| {
        b.iter(|| all.erode(black_box(&grid), Kernel::Square(3), 1).unwrap())
    });
    c.bench_function("dilate_400x400_square3", |b| {
        b.iter(|| all.dilate(black_box(&grid), Kernel::Square(3), 1).unwrap())
    });
    c.bench_function("dilate_400x400_ellipse7", |b| {
        b.iter(|| all.dilate(black_box(&grid), Kernel::Ellipse(7), 1).unwrap())
    });
    let contours = all.contours(&grid).unwrap();
    let holes = contours.iter().filter(|k| k.is_hole).count();
    let simple_count = contours.iter().filter(|k| k.is_simple()).count();
    eprintln!("grid: {} set cells, {} contours ({holes} holes, {simple_count} simple)", grid.count(), contours.len());
    c.bench_function("to_polygon_and_is_simple_400x400", |b| {
        b.iter(|| {
            contours
                .iter()
                .map(|k| k.to_polygon(0.001, nalgebra::Point2::origin()).unwrap().is_simple())
                .filter(|&s| s)
                .count()
        })
    });
}

criterion_group!(benches, contour);
criterion_main!(benches);
