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

criterion_group! { name = benches; config = Criterion::default().sample_size(20); targets = step }
criterion_main!(benches);
