//! Benchmarks of the grasp planners and the tool's collision checks on the
//! light bulb among clutter: the oracle query on a 640x480 frame with a
//! 2,000-grasp set, the depth-image planner on the same frame, and the
//! ground-truth check of one grasp (pure-Rust BVH, and Embree with the
//! native feature).
use std::hint::black_box;
use std::time::Duration;

use avplug::geometry::look_at;
use avplug::geometry::mesh::TriangleMesh;
use avplug::grasp::{
    oracle_grasps, plan_depth_grasps, DepthPlannerParams, GraspSet, GraspSetParams, GroundTruthChecker,
    GroundTruthParams, OracleParams, SuctionCup, SuctionModel, ToolModel,
};
use avplug::render::bvh::MeshRayCaster;
use avplug::render::RayCaster;
use avplug::scene::BuiltinObject;
use avplug::sensor::Intrinsics;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn slab() -> TriangleMesh {
    let (lo, hi) = ([-0.5, -0.5, -0.02], [0.5, 0.5, 0.0]);
    let v: Vec<Point3<f64>> = (0..8)
        .map(|i| Point3::new([lo[0], hi[0]][i & 1], [lo[1], hi[1]][(i >> 1) & 1], [lo[2], hi[2]][i >> 2]))
        .collect();
    let t = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    TriangleMesh::new("table", v, t).unwrap()
}

fn planners(c: &mut Criterion) {
    let bulb = BuiltinObject::Lightbulb.prepared().unwrap();
    let model = SuctionModel::new(bulb.model.rigid_body().unwrap(), SuctionCup::default()).unwrap();
    let set = GraspSet::compute(&model, &GraspSetParams { count: 2000, ..GraspSetParams::default() }).unwrap();
    // The bulb upright at the origin, a flashlight lying 6 cm away and a
    // spray bottle standing 7 cm away on the other side.
    let pose = Isometry3::identity();
    let flashlight = &BuiltinObject::Flashlight.prepared().unwrap().model.mesh;
    let spray = &BuiltinObject::SprayBottle.prepared().unwrap().model.mesh;
    let lying = Isometry3::from_parts(
        Translation3::new(0.06, -0.08, 0.022),
        UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    );
    let neighbours =
        vec![flashlight.transformed(&lying), spray.transformed(&Isometry3::translation(-0.07, 0.02, 0.0)), slab()];
    let mut all = vec![bulb.model.mesh.transformed(&pose)];
    all.extend(neighbours.iter().cloned());
    let scene = MeshRayCaster::new(&all).unwrap();
    let intrinsics = Intrinsics::default();
    let focus = Point3::new(0.0, 0.0, 0.06);
    let t = 30f64.to_radians();
    let camera = look_at(&(focus + Vector3::new(t.sin(), 0.0, t.cos()) * 0.6), &focus, &Vector3::x()).unwrap();
    let frame = scene.render(&intrinsics, &camera).unwrap();
    let params = OracleParams::default();
    let visible = oracle_grasps(&set.grasps, &pose, &frame, 0, &intrinsics, &camera, &params).unwrap();
    assert!(!visible.is_empty());

    let mut group = c.benchmark_group("grasp_planners");
    group.bench_function("oracle_640x480_2000_grasps", |b| {
        b.iter(|| oracle_grasps(black_box(&set.grasps), &pose, &frame, 0, &intrinsics, &camera, &params).unwrap())
    });
    let mask: Vec<bool> = frame.ids.iter().map(|&id| id == 0).collect();
    let cup = SuctionCup::default();
    let depth_params = DepthPlannerParams::default();
    group.bench_function("depth_planner_640x480_bulb", |b| {
        b.iter(|| plan_depth_grasps(black_box(&frame.depth), &mask, &intrinsics, &camera, &cup, &depth_params).unwrap())
    });
    let everything: Vec<bool> = frame.depth.depth.iter().map(|&d| d > 0.0).collect();
    group.bench_function("depth_planner_640x480_full_mask", |b| {
        b.iter(|| {
            plan_depth_grasps(black_box(&frame.depth), &everything, &intrinsics, &camera, &cup, &depth_params).unwrap()
        })
    });

    let g = visible[0].grasp;
    let tool = ToolModel::default();
    let target_world = bulb.model.mesh.transformed(&pose);
    let obstacles = MeshRayCaster::new(&neighbours).unwrap();
    let check = GroundTruthChecker::new(&obstacles, &target_world, tool, GroundTruthParams::default()).unwrap();
    group.bench_function("ground_truth_one_grasp_bvh", |b| {
        b.iter(|| check.check(black_box(&g.contact), &g.approach).unwrap())
    });
    #[cfg(feature = "native")]
    {
        let device = avplug::backends::native::EmbreeDevice::new().unwrap();
        let mut builder = device.scene_builder().unwrap();
        for m in &neighbours {
            builder.add_mesh(m).unwrap();
        }
        let embree = builder.commit().unwrap();
        let check = GroundTruthChecker::new(&embree, &target_world, tool, GroundTruthParams::default()).unwrap();
        group.bench_function("ground_truth_one_grasp_embree", |b| {
            b.iter(|| check.check(black_box(&g.contact), &g.approach).unwrap())
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(Duration::from_secs(3));
    targets = planners
}
criterion_main!(benches);
