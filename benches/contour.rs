//! Contours and morphology of a 400x400 occupancy grid with ~20 blobs (the
//! size of the 0.4 m worksurface slice at 1 mm, or a 4 m one at 1 cm).
use avplug::geometry::{BinaryGrid, ChainApproximation, ContourTracer, Kernel, OpenCvContours};
use criterion::{criterion_group, criterion_main, Criterion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

/// 20 seeded blobs: discs and rectangles, some with holes.
fn blobs() -> BinaryGrid {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let mut g = BinaryGrid::new(400, 400);
    for i in 0..20 {
        let (cx, cy) = (rng.random_range(30..370) as i64, rng.random_range(30..370) as i64);
        let r = rng.random_range(8..28) as i64;
        for y in (cy - r).max(0)..(cy + r).min(400) {
            for x in (cx - r).max(0)..(cx + r).min(400) {
                let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                let inside = if i % 2 == 0 { d2 <= r * r } else { true };
                let hole = i % 5 == 0 && d2 <= (r / 3).pow(2);
                if inside && !hole {
                    g.set(x as usize, y as usize, true);
                }
            }
        }
    }
    g
}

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
