//! Benchmarks of the planar geometry: exact Minkowski sums (paper §IV-B).
use avplug::backends::native::CgalMinkowski;
use std::f64::consts::TAU;

use avplug::geometry::{MinkowskiSum, Polygon, PolygonWithHoles};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Point2;

/// A star-shaped, non-convex polygon: `n` vertices alternating between two radii.
fn star(n: usize, inner: f64, outer: f64, centre: (f64, f64)) -> Polygon {
    let vertices = (0..n)
        .map(|i| {
            let a = TAU * i as f64 / n as f64;
            let r = if i % 2 == 0 { outer } else { inner };
            Point2::new(centre.0 + r * a.cos(), centre.1 + r * a.sin())
        })
        .collect();
    Polygon { vertices }
}

/// A smooth star-shaped polygon: `n` vertices on `r(a) = base + bump cos(lobes a)`.
fn lobed(n: usize, base: f64, bump: f64, lobes: f64) -> Polygon {
    let vertices = (0..n)
        .map(|i| TAU * i as f64 / n as f64)
        .map(|a| {
            let r = base + bump * (lobes * a).cos();
            Point2::new(r * a.cos(), r * a.sin())
        })
        .collect();
    Polygon { vertices }
}

/// A regular `n`-gon of circumradius `r` around the origin.
fn regular(n: usize, r: f64) -> Polygon {
    Polygon {
        vertices: (0..n).map(|i| TAU * i as f64 / n as f64).map(|a| Point2::new(r * a.cos(), r * a.sin())).collect(),
    }
}

fn minkowski(c: &mut Criterion) {
    // Sizes in metres, as on the worksurface: a 0.2 m clutter blob, a 3 cm footprint.
    let footprint = regular(20, 0.03);
    let blob = PolygonWithHoles::without_holes(lobed(100, 0.15, 0.04, 5.0));
    c.bench_function("minkowski_lobed100_plus_20gon", |b| {
        b.iter(|| CgalMinkowski.minkowski_sum(&blob, &footprint).unwrap())
    });
    // 50 sharp spikes: many more convolution segments cross.
    let spiky = PolygonWithHoles::without_holes(star(100, 0.12, 0.2, (0.0, 0.0)));
    c.bench_function("minkowski_spiky100_plus_20gon", |b| {
        b.iter(|| CgalMinkowski.minkowski_sum(&spiky, &footprint).unwrap())
    });

    // A 0.4 m table outline with four star-shaped holes, two of which close.
    let mut holes = vec![
        star(40, 0.03, 0.05, (-0.08, -0.08)),
        star(40, 0.03, 0.05, (0.08, 0.08)),
        star(24, 0.01, 0.02, (-0.08, 0.08)),
        star(24, 0.01, 0.02, (0.08, -0.08)),
    ];
    for h in &mut holes {
        h.vertices.reverse();
    }
    let table = PolygonWithHoles { outer: star(100, 0.18, 0.2, (0.0, 0.0)), holes };
    c.bench_function("minkowski_star100_4holes_plus_20gon", |b| {
        b.iter(|| CgalMinkowski.minkowski_sum(&table, &footprint).unwrap())
    });
}

criterion_group!(benches, minkowski);
criterion_main!(benches);
