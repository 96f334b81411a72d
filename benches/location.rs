//! The planner's location stage (§IV-B) on the slices AVPLUG's hidden-target
//! steps see in `scenes/test/hidden.toml`: `estimate_location` with the
//! native contours and CGAL's exact sums (the native default), and with the
//! decomposed fill (the pure default), for the light bulb's eight footprints.
//!
//! `location_<view>/cgal` is the stage as `avplug rollout --stages` reports it
//! for that view (the slice is taken from the policy's own step).
// The benches' fixtures and the tests' (`fixtures::support`); a bench uses a few.
#[allow(unused)]
mod fixtures;

use avplug::backends::Backends;
use avplug::geometry::SumFill;
use avplug::planner::estimate_location;
use avplug::sim::{make_policy, PolicyKind};
use criterion::{criterion_group, criterion_main, Criterion};
use fixtures::HiddenScene;

fn location(c: &mut Criterion) {
    let backends = Backends::default();
    let scene = HiddenScene::load(&backends);
    let HiddenScene { sim, setup, target, .. } = &scene;
    let footprints = &target.prior.footprints;
    for (name, polar, azimuth) in [("hidden_60_0", 60.0, 0.0), ("hidden_75_10", 75.0, 10.0)] {
        let (view, obs, grasps) = scene.observe(polar, azimuth);
        let mut policy = make_policy(PolicyKind::Avplug, setup, sim, target, &view, 0).unwrap();
        policy.set_inspection(true);
        policy.plan(&view, &obs, &grasps, true).unwrap();
        let insight = policy.insight().expect("AVPLUG keeps its step internals when inspecting");
        assert_eq!(insight.branch, "hidden-target", "the view {name} must not see the target");
        let slice = insight.slice.clone().expect("the hidden-target step's slice");
        let mut group = c.benchmark_group(format!("location_{name}"));
        for (label, fill) in [(backends.minkowski.name(), SumFill::Polygon), ("decomposed", SumFill::Decomposed)] {
            group.bench_function(label, |b| {
                b.iter(|| {
                    estimate_location(&slice, footprints, backends.contours.as_ref(), backends.minkowski.as_ref(), fill)
                        .unwrap()
                })
            });
        }
        group.finish();
    }
}

criterion_group! { name = benches; config = Criterion::default().sample_size(30); targets = location }
criterion_main!(benches);
