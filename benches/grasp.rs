//! Benchmarks of the suction grasp model: one robust quality (100 samples),
//! a 2,000-grasp set on a ~10k-triangle light-bulb-like surface, and loading
//! that set from the cache.
use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Duration;

use avplug::geometry::mesh::TriangleMesh;
use avplug::grasp::{GraspSet, GraspSetParams, Gravity, RigidBody, SuctionCup, SuctionModel};
use avplug::render::bvh::MeshRayCaster;
use avplug::render::{Ray, RayCaster};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Point3, Vector3};

// The tests' fixtures; a bench uses a few of them.
#[path = "../tests/support.rs"]
#[allow(unused)]
mod support;
use support::revolution;

/// An A19-like bulb: 60 mm glass dome on a neck and a 26 mm screw base, 110 mm tall.
fn bulb() -> TriangleMesh {
    let mut p = vec![(0.0, 0.0), (0.0125, 0.0)];
    for k in 0..=8 {
        p.push((0.013, 0.002 + 0.023 * k as f64 / 8.0));
    }
    for k in 1..=10 {
        let s = k as f64 / 10.0;
        p.push((0.013 + s * (0.0224 - 0.013), 0.025 + s * 0.035));
    }
    let t0 = (-0.02f64 / 0.03).asin();
    for k in 1..36 {
        let t = t0 + (PI / 2.0 - t0) * k as f64 / 36.0;
        p.push((0.03 * t.cos(), 0.08 + 0.03 * t.sin()));
    }
    p.push((0.0, 0.11));
    revolution(&p, 96)
}

/// A 10 cm cube centred at the origin (two triangles a face).
fn cube() -> TriangleMesh {
    let v: Vec<Point3<f64>> = (0..8)
        .map(|i| {
            Point3::new(
                if i & 1 == 0 { -0.05 } else { 0.05 },
                if i & 2 == 0 { -0.05 } else { 0.05 },
                if i & 4 == 0 { -0.05 } else { 0.05 },
            )
        })
        .collect();
    let faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let t = faces.iter().flat_map(|f| [[f[0], f[1], f[2]], [f[0], f[2], f[3]]]).collect();
    TriangleMesh::new("cube", v, t).unwrap()
}

fn bulb_model() -> SuctionModel {
    let object = RigidBody::new(bulb(), 0.03, Point3::new(0.0, 0.0, 0.065)).unwrap();
    SuctionModel::new(object, SuctionCup::default()).unwrap()
}

fn benches(c: &mut Criterion) {
    let model = bulb_model();
    let triangles = model.object().mesh.triangles.len();
    // The bulb's pole, where 96 fan triangles meet (the costliest spot), and
    // the side of its dome.
    for (name, contact, approach) in [
        ("pole", Point3::new(0.0, 0.0, 0.11), -Vector3::z()),
        ("dome_side", Point3::new(0.03, 0.0, 0.08), -Vector3::x()),
    ] {
        c.bench_function(&format!("grasp_quality_100_samples_bulb_{triangles}_tris_{name}"), |b| {
            b.iter(|| model.quality_seeded(black_box(&contact), &approach, Gravity::AlongApproach, 1).unwrap())
        });
    }
    let cube =
        SuctionModel::new(RigidBody::new(cube(), 0.05, Point3::origin()).unwrap(), SuctionCup::default()).unwrap();
    c.bench_function("grasp_quality_100_samples_cube_12_tris", |b| {
        b.iter(|| {
            cube.quality_seeded(black_box(&Point3::new(0.0, 0.0, 0.05)), &-Vector3::z(), Gravity::AlongApproach, 1)
        })
    });

    let rays: Vec<Ray> = (0..10_000)
        .map(|i| {
            let t = i as f64 * 0.618;
            Ray::new(Point3::new(0.2 * t.cos(), 0.2 * t.sin(), 0.06), Vector3::new(-t.cos(), -t.sin(), 0.1 * t.sin()))
        })
        .collect();
    let caster = MeshRayCaster::new(std::slice::from_ref(&model.object().mesh)).unwrap();
    c.bench_function("bvh_intersect_10k_rays_bulb", |b| b.iter(|| caster.intersect(black_box(&rays)).unwrap()));
    c.bench_function("bvh_build_bulb", |b| {
        b.iter(|| MeshRayCaster::new(std::slice::from_ref(black_box(&model.object().mesh))).unwrap())
    });

    let params = GraspSetParams { count: 2000, seed: 1, ..GraspSetParams::default() };
    let mut group = c.benchmark_group("grasp_set");
    group.sample_size(10);
    group.bench_function("compute_2000_bulb", |b| b.iter(|| GraspSet::compute(&model, black_box(&params)).unwrap()));
    let dir = tempfile::tempdir().unwrap();
    GraspSet::load_or_compute(&model, &params, dir.path()).unwrap();
    group.bench_function("cache_load_2000_bulb", |b| {
        b.iter(|| {
            let (set, _) = GraspSet::load_or_compute(&model, black_box(&params), dir.path()).unwrap();
            assert_eq!(set.grasps.len(), 2000);
            set
        })
    });
    group.finish();
}

criterion_group! {
    name = grasp;
    config = Criterion::default().warm_up_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(grasp);
