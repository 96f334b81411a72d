//! One AVPLUG planning step (map update, target location, candidate rays,
//! scoring, grasp checks; not the simulator's rendering), from a view that
//! does not see the target (the hidden branch, with Minkowski sums) and from
//! one that does, plus GridSearch's step.
//!
//! `*_step_*` times the whole `Policy::plan` call; `avplug_stages_*/<stage>`
//! reports the time the policy's own stopwatch records for one stage of
//! that call (each sample runs fresh policies and sums only that stage).
// The benches' fixtures and the tests' (`fixtures::support`); a bench uses a few.
#[allow(unused)]
mod fixtures;

use std::time::Duration;

use avplug::backends::Backends;
use avplug::sim::{make_policy, PolicyKind};
use criterion::{criterion_group, criterion_main, Criterion};
use fixtures::HiddenScene;

fn step(c: &mut Criterion) {
    let scene = HiddenScene::load(&Backends::default());
    let HiddenScene { sim, setup, target, .. } = &scene;
    for (name, polar, azimuth) in [("hidden", 60.0, 0.0), ("visible", 30.0, 90.0)] {
        let (view, obs, grasps) = scene.observe(polar, azimuth);
        for kind in [PolicyKind::Avplug, PolicyKind::Gridsearch] {
            c.bench_function(&format!("{}_step_{name}_view", kind.name()), |b| {
                b.iter_batched(
                    || make_policy(kind, setup, sim, target, &view, 0).unwrap(),
                    |mut policy| policy.plan(&view, &obs, &grasps, true).unwrap(),
                    criterion::BatchSize::LargeInput,
                )
            });
        }
        // The stages the AVPLUG step runs from this view.
        let probe = make_policy(PolicyKind::Avplug, setup, sim, target, &view, 0)
            .unwrap()
            .plan(&view, &obs, &grasps, true)
            .unwrap();
        let mut group = c.benchmark_group(format!("avplug_stages_{name}_view"));
        for stage in probe.stages.iter().map(|s| s.stage.clone()) {
            group.bench_function(&stage, |b| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        let mut policy = make_policy(PolicyKind::Avplug, setup, sim, target, &view, 0).unwrap();
                        let plan = policy.plan(&view, &obs, &grasps, true).unwrap();
                        let ms: f64 = plan.stages.iter().filter(|s| s.stage == stage).map(|s| s.ms).sum();
                        total += Duration::from_secs_f64(ms / 1e3);
                    }
                    total
                })
            });
        }
        group.finish();
    }
}

/// `FramePlanner::observe` on 640x480 frames of a tier-2 scene, each
/// observed again by a planner that has taken it in once: the call
/// `python/bench/observe.py` times through the Python package.
fn frame_planner(c: &mut Criterion) {
    use avplug::planner::recorded::{prepare_target_source, FramePlanSetup, FramePlanner};
    use avplug::planner::Workspace;
    use avplug::scene::file::ObjectSource;
    use avplug::scene::SimScene;
    use avplug::sensor::frames::RecordedFrame;

    let sim = SimScene::load("scenes/tabletop_tier2.toml", Backends::default().ray_casters).unwrap();
    let setup = FramePlanSetup::default();
    let target_name = sim.scene().target().object.model.name.clone();
    let target = prepare_target_source(&ObjectSource::named(&target_name, 1.0).unwrap(), &setup).unwrap();
    let workspace = Workspace::of_environment(&sim.scene().environment, None, None, None).unwrap();
    let mut group = c.benchmark_group("frame_planner");
    for (polar, azimuth) in [(60.0, 0.0), (45.0, 40.0), (70.0, -30.0)] {
        let view = avplug::sim::RolloutSession::view_at(
            &sim,
            avplug::geometry::SphericalAngles { polar_deg: polar, azimuth_deg: azimuth },
        )
        .unwrap();
        let frame = sim.render(&view).unwrap().frame;
        let frame_copy = frame.clone();
        let recorded = RecordedFrame {
            source: format!("view {polar},{azimuth}"),
            stamp: None,
            intrinsics: frame.intrinsics,
            world_from_camera: frame.world_from_camera,
            invalid_depth_pixels: frame.depth.no_return_pixels(),
            sentinel_depth_pixels: 0,
            depth: frame.depth,
            mask: Some(frame.target_mask),
            color: None,
            adjustments: Vec::new(),
        };
        // The per-frame diagnostics every record carries, alone.
        group.bench_function(format!("diagnose_{polar}_{azimuth}"), |b| {
            b.iter(|| {
                avplug::planner::recorded::diagnose(
                    &frame_copy,
                    0,
                    &workspace,
                    avplug::planner::recorded::max_range(&setup, &workspace),
                    setup.planner.workspace_height,
                )
            })
        });
        let mut planner = FramePlanner::new(&target, workspace.clone(), &setup).unwrap();
        planner.observe(recorded.clone(), None).unwrap();
        group.bench_function(format!("observe_{polar}_{azimuth}"), |b| {
            b.iter(|| planner.observe(recorded.clone(), None).unwrap())
        });
    }
    group.finish();
}

criterion_group! { name = benches; config = Criterion::default().sample_size(20); targets = step, frame_planner }
criterion_main!(benches);
