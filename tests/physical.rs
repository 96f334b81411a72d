//! Table II's protocol in simulation: the robot's counter, the protocol's
//! shape (60 rollouts keyed by start and repeat), the robot's grasp
//! pipeline, and resuming a physical run.

use std::collections::HashSet;
use std::path::Path;

use avplug::experiment::batch::{row_key, Protocol, Shard};
use avplug::experiment::physical::{
    paper_table_ii, physical_batch, physical_setup, PAPER_REPEATS, PAPER_STARTS, ROBOT_QUALITY_THRESHOLD,
};
use avplug::experiment::summary::summarize;
use avplug::experiment::RolloutRow;
use avplug::geometry::{SphericalAngles, ViewBounds, ViewSphere};
use avplug::render::bvh::MeshRayCaster;
use avplug::render::Ray;
use avplug::scene::{Environment, EnvironmentKind, SceneFile};
use avplug::sensor::color::HsvDetector;
use avplug::sim::setup::{GraspPlanner, RolloutSetup};
use nalgebra::Point3;

use crate::scene_files::GOOD_OBJECT;
#[cfg(feature = "cli")]
use crate::support::{avplug, ok};

#[test]
fn the_robot_counter_has_the_robots_bounds_radius_and_cabinet() {
    let env = Environment::new(EnvironmentKind::Robot);
    assert_eq!(env.view_bounds, ViewBounds::ROBOT);
    assert_eq!(env.view_bounds, ViewBounds { polar_deg: [45.0, 75.0], azimuth_deg: [-45.0, 45.0] });
    assert_eq!(env.sphere_radius, 0.5);
    assert_eq!(EnvironmentKind::Robot.name(), "robot");
    // The cabinet hangs just above the highest camera the bounds allow.
    let under = env.cabinet_underside();
    assert!((under - (0.5 * 45f64.to_radians().cos() + 0.005)).abs() < 1e-12, "{under}");
    let names: Vec<&str> = env.pieces().unwrap().iter().map(|p| p.0).collect();
    assert_eq!(names, ["counter", "back wall", "cabinet"]);
    let caster = MeshRayCaster::new(&[env.mesh().unwrap()]).unwrap();
    let sphere = ViewSphere::new(0.5).unwrap();
    let at = |polar: f64, azimuth: f64| sphere.point(SphericalAngles { polar_deg: polar, azimuth_deg: azimuth });
    let focal = Point3::new(0.0, 0.0, 1e-4);
    for az in [-45.0, 0.0, 45.0] {
        for polar in [45.0, 60.0, 75.0] {
            assert!(!caster.occluded_one(&Ray::segment(at(polar, az), focal)), "({polar}, {az}) blocked");
        }
        for polar in [20.0, 40.0, 44.0] {
            assert!(at(polar, az).z > under);
            assert!(caster.occluded_one(&Ray::segment(at(polar, az), focal)), "({polar}, {az}) inside the cabinet");
        }
    }
    // The grid over the bounds: 7 polar rows x 19 azimuths at 5 deg.
    let grid = env.view_bounds.grid(5.0).unwrap();
    assert_eq!(grid.len(), 7);
    assert!(grid.iter().all(|row| row.len() == 19));
    // A scene file naming the environment gets its radius unless it sets one.
    let file = SceneFile::parse(&format!("environment = \"robot\"\n{GOOD_OBJECT}"), Path::new("robot.toml")).unwrap();
    assert_eq!(file.environment().sphere_radius, 0.5);
    assert_eq!(file.environment().view_bounds, ViewBounds::ROBOT);
    let counter = SceneFile::parse(&format!("environment = \"counter\"\n{GOOD_OBJECT}"), Path::new("c.toml")).unwrap();
    assert_eq!(counter.environment().sphere_radius, 0.6);
}

#[test]
fn the_paper_protocol_has_60_rollouts_keyed_by_tier_start_and_repeat() {
    let spec = physical_batch(vec![1, 2, 3], 0, Shard::WHOLE, PAPER_STARTS, PAPER_REPEATS);
    assert_eq!(spec.protocol, Protocol::Physical { starts: 5, repeats: 3 });
    let keys = spec.keys();
    assert_eq!(spec.total(), 60);
    assert_eq!(keys.len(), 60);
    let unique: HashSet<_> = keys.iter().map(|k| k.1.clone()).collect();
    assert_eq!(unique.len(), 60, "every rollout has its own key");
    for tier in 1..=3 {
        for start in 0..PAPER_STARTS {
            let repeats = |policy: &str| -> Vec<Option<usize>> {
                keys.iter()
                    .filter(|(_, k)| k.tier == tier && k.policy == policy && k.start == Some(start))
                    .map(|(_, k)| k.repeat)
                    .collect()
            };
            assert_eq!(repeats("gridsearch"), [Some(0)], "tier {tier} start {start}");
            assert_eq!(repeats("avplug"), [Some(0), Some(1), Some(2)], "tier {tier} start {start}");
        }
    }
    assert!(
        keys.iter().all(|(_, k)| k.env == "robot" && k.scene_index == 0),
        "one scene per tier, in the robot environment"
    );
    // Shards split the 15 (scene, start) jobs and together hold every key once.
    let mut sharded: Vec<_> = (0..4)
        .flat_map(|i| physical_batch(vec![1, 2, 3], 0, Shard::new(i, 4).unwrap(), 5, 3).keys().into_iter().map(|k| k.1))
        .collect();
    sharded.sort();
    let mut all: Vec<_> = unique.into_iter().collect();
    all.sort();
    assert_eq!(sharded, all);
    assert!(physical_batch(vec![1, 2, 3], 0, Shard::new(3, 4).unwrap(), 5, 3).total() > 0, "the fourth shard has work");
}

#[test]
fn the_physical_setup_is_the_robots_pipeline() {
    let setup = physical_setup(RolloutSetup::default(), HsvDetector::default());
    assert!(matches!(setup.grasp_planner, GraspPlanner::Depth { .. }));
    let GraspPlanner::Depth { planner, .. } = setup.grasp_planner else { unreachable!() };
    assert_eq!(planner.max_normal_angle_deg, 10.0);
    assert_eq!(setup.planner.quality_threshold, ROBOT_QUALITY_THRESHOLD);
    assert_eq!(ROBOT_QUALITY_THRESHOLD, 0.8);
    assert!(setup.depth_noise.is_some() && setup.target_detector.is_some());
    // Table I's setup serializes as before: no grasp planner or noise fields.
    let table1 = serde_json::to_value(RolloutSetup::default()).unwrap();
    assert!(table1.get("grasp_planner").is_none() && table1.get("depth_noise").is_none(), "{table1}");
    let physical = serde_json::to_value(&setup).unwrap();
    assert_eq!(physical["grasp_planner"]["kind"], "depth");
}

fn row(
    tier: u32, policy: &str, start: Option<usize>, repeat: Option<usize>, success: bool, steps: usize,
) -> RolloutRow {
    let text = format!(
        r#"{{"env":"robot","tier":{tier},"policy":"{policy}","scene_index":0,"seed":1,"success":{success},"steps":{steps},"distance_m":{d},"align_distance_m":0.0,"attempts":1,"planning_ms":1.0,"initial_view_deg":[60.0,0.0],"ended":"x"}}"#,
        d = 0.1 * steps as f64
    );
    RolloutRow { start, repeat, ..serde_json::from_str(&text).unwrap() }
}

#[test]
fn rows_without_start_and_repeat_parse_and_keep_their_table1_key() {
    let old = row(1, "avplug", None, None, true, 2);
    let key = row_key(&old);
    assert_eq!((key.env.as_str(), key.tier, key.scene_index, key.policy.as_str()), ("robot", 1, 0, "avplug"));
    assert_eq!((key.start, key.repeat), (None, None));
    let value = serde_json::to_value(&old).unwrap();
    assert!(value.get("start").is_none() && value.get("repeat").is_none(), "{value}");
    let new = row(1, "avplug", Some(4), Some(2), true, 2);
    let back: RolloutRow = serde_json::from_str(&serde_json::to_string(&new).unwrap()).unwrap();
    assert_eq!(row_key(&back).start, Some(4));
    assert_eq!(row_key(&back).repeat, Some(2));
}

#[test]
fn the_summary_averages_repeats_per_start_and_sets_table_ii_beside() {
    // Start 0: repeats take 1, 3 and fail; start 1: 2, 2, 2; start 2: 6, 4, 5.
    let mut rows = Vec::new();
    for (start, steps) in [(0, [Some(1), Some(3), None]), (1, [Some(2); 3]), (2, [Some(6), Some(4), Some(5)])] {
        for (r, s) in steps.iter().enumerate() {
            rows.push(row(2, "avplug", Some(start), Some(r), s.is_some(), s.unwrap_or(259)));
        }
        rows.push(row(2, "gridsearch", Some(start), Some(0), true, 10 * (start + 1)));
    }
    let summary = summarize(&rows);
    let avplug = summary.iter().find(|r| r.policy == "avplug").unwrap();
    assert!(avplug.per_start);
    assert_eq!((avplug.rollouts, avplug.successes, avplug.sample_size), (9, 8, 3));
    // Per-start means 2, 2, 5: median 2, IQR 3.5 - 2 = 1.5.
    assert_eq!(avplug.steps_median, Some(2.0));
    assert_eq!(avplug.steps_iqr, Some(1.5));
    assert_eq!(avplug.paper, paper_table_ii(2, "avplug"));
    assert_eq!(avplug.paper, Some([2.0, 1.0, 0.6, 0.3]));
    let grid = summary.iter().find(|r| r.policy == "gridsearch").unwrap();
    assert_eq!(grid.steps_median, Some(20.0));
    assert_eq!(grid.paper, Some([6.5, 9.2, 0.6, 0.5]));
    // Table I rows are summarised per rollout, as before.
    let plain: Vec<RolloutRow> = rows.iter().map(|r| RolloutRow { start: None, repeat: None, ..r.clone() }).collect();
    let avplug = summarize(&plain).into_iter().find(|r| r.policy == "avplug").unwrap();
    assert!(!avplug.per_start);
    assert_eq!(avplug.sample_size, 8);
    assert_eq!(avplug.steps_median, Some(2.5));
}

#[cfg(feature = "cli")]
#[test]
#[cfg(feature = "native")]
fn a_physical_run_resumes_where_it_stopped_and_reports_table_ii() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    let run = || {
        ok(&avplug(&[
            "experiment",
            "--protocol",
            "physical",
            "--tiers",
            "1",
            "--starts",
            "1",
            "--repeats",
            "2",
            "--quiet",
            "--out",
            out,
        ]))
    };
    let first = run();
    assert!(first.contains("| robot | 1 | gridsearch |") && first.contains("| robot | 1 | avplug |"), "{first}");
    assert!(first.contains("5.0 / 10.0, 0.6 / 0.5"), "Table II's GridSearch cell beside ours:\n{first}");
    assert!(first.contains("as the paper averages AVPLUG's 3 runs per start"), "{first}");
    let rows_path = dir.path().join("rollouts.jsonl");
    let full = std::fs::read_to_string(&rows_path).unwrap();
    let rows: Vec<RolloutRow> = full.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let keys: Vec<_> = rows.iter().map(|r| (r.policy.as_str(), r.start, r.repeat)).collect();
    assert_eq!(keys, [("avplug", Some(0), Some(0)), ("avplug", Some(0), Some(1)), ("gridsearch", Some(0), Some(0))]);
    let spec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("spec.json")).unwrap()).unwrap();
    assert_eq!(spec["batch"]["protocol"]["kind"], "physical");
    assert_eq!(spec["setup"]["grasp_planner"]["kind"], "depth");
    // Interrupted: the last row lost.
    let mut lines: Vec<&str> = full.lines().collect();
    let dropped: RolloutRow = serde_json::from_str(lines.pop().unwrap()).unwrap();
    std::fs::write(&rows_path, lines.join("\n") + "\n").unwrap();
    let second = run();
    assert!(second.contains("3 rollouts (1 run now, 2 resumed)"), "{second}");
    let again: Vec<RolloutRow> =
        std::fs::read_to_string(&rows_path).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert_eq!(again.len(), 3);
    let rerun = again.iter().find(|r| row_key(r) == row_key(&dropped)).expect("the lost rollout is run again");
    // The same seeds give the same rollout (noise, detector and policy included).
    assert_eq!(
        (rerun.success, rerun.steps, rerun.attempts, &rerun.ended, rerun.initial_view_deg),
        (dropped.success, dropped.steps, dropped.attempts, &dropped.ended, dropped.initial_view_deg)
    );
    assert_eq!(rerun.distance_m, dropped.distance_m);
}
