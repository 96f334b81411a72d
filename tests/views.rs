//! Which grid views give a grasp at once, and the occluded-start initial view.

use avplug::backends::Backends;
use avplug::geometry::View;
use avplug::geometry::{SphericalAngles, ViewSphere};
use avplug::planner::TargetKnowledge;
use avplug::scene::SimScene;
use avplug::sim::setup::{prepare_target, InitialViewDraw, RolloutSetup};
#[cfg(feature = "native")]
use avplug::sim::views::reachable_grid_views;
use avplug::sim::views::{draw_initial_view, feasible_view, graspable_grid_view, survey_views, ViewJudge};
use avplug::sim::{initial_view, workspace_of};
use nalgebra::Point3;

use crate::support::test_scene;

fn scene(name: &str) -> SimScene {
    SimScene::load(test_scene(name), Backends::default().ray_casters).expect("scene")
}

fn view(sim: &SimScene, polar: f64, azimuth: f64) -> View {
    let sphere = ViewSphere::new(sim.scene().environment.sphere_radius).unwrap();
    View::on_sphere(&sphere, SphericalAngles { polar_deg: polar, azimuth_deg: azimuth }, Point3::origin())
}

fn setup() -> RolloutSetup {
    RolloutSetup { cache_dir: None, ..RolloutSetup::default() }
}

/// Judges views of `sim` with `setup` (the judge borrows the obstacle caster it is given).
fn with_judge<R>(sim: &SimScene, setup: &RolloutSetup, f: impl FnOnce(&mut ViewJudge, &TargetKnowledge) -> R) -> R {
    let target = prepare_target(sim, setup).unwrap();
    let obstacles = sim.obstacle_caster().unwrap();
    let mut judge = ViewJudge::new(sim, obstacles, setup, &target).unwrap();
    f(&mut judge, &target)
}

#[test]
fn hidden_targets_are_not_graspable_and_the_gap_only_from_some_views() {
    let sim = scene("hidden");
    let setup = setup();
    // The rollout tests' initial view: the box hides the target completely.
    let front = with_judge(&sim, &setup, |judge, _| judge.judge(&view(&sim, 60.0, 0.0)).unwrap());
    assert_eq!(front.target_pixels, 0, "{front:?}");
    assert!(!front.graspable && front.good_grasps == 0, "{front:?}");

    // The counter scene with a gap (259 grid views, cheaper than the tabletop's 630).
    let sim = scene("gap");
    let target = prepare_target(&sim, &setup).unwrap();
    let verdicts = survey_views(&sim, &setup, &target).unwrap();
    let grid: usize =
        workspace_of(&sim).unwrap().bounds.grid(setup.planner.grid_step_deg).unwrap().iter().map(Vec::len).sum();
    assert_eq!(verdicts.len(), grid);
    let graspable = verdicts.iter().filter(|v| v.graspable).count();
    assert!(graspable > 0 && graspable < verdicts.len(), "{graspable} of {}", verdicts.len());
    // A graspable view sees the target and a good grasp on it; a hidden one cannot be graspable.
    for v in &verdicts {
        assert!(!v.graspable || (v.target_pixels > 0 && v.good_grasps > 0), "{v:?}");
    }
    // The feasibility check, which renders only views near clear grasps,
    // finds a view the survey calls graspable.
    let start = view(&sim, 85.0, -90.0);
    let witness = feasible_view(&sim, &setup, &target, &start).unwrap().expect("the gap scene is feasible");
    let angles = SphericalAngles::of(&witness.position.coords).unwrap();
    let surveyed = verdicts.iter().find(|v| {
        (v.angles.polar_deg - angles.polar_deg).abs() < 1e-6 && (v.angles.azimuth_deg - angles.azimuth_deg).abs() < 1e-6
    });
    assert!(surveyed.expect("a grid view").graspable, "{angles:?}");
    // With psi = 0 no grasp is executable from any view: infeasible.
    let mut strict = setup.clone();
    strict.planner.psi_deg = 0.0;
    assert!(feasible_view(&sim, &strict, &target, &start).unwrap().is_none());
}

/// Fig. 8's failure as a scene: the true tool clears the gap, but a map
/// check with a tool twice as wide refuses every grasp through it. Some
/// grid view is graspable, yet no view gives GridSearch a grasp that
/// succeeds, so the batch replaces the scene.
#[test]
fn a_scene_whose_clear_grasps_the_map_check_refuses_is_infeasible() {
    let sim = scene("gap");
    let setup = setup();
    let target = prepare_target(&sim, &setup).unwrap();
    let start = view(&sim, 85.0, -90.0);
    assert!(feasible_view(&sim, &setup, &target, &start).unwrap().is_some());
    let mut wide = setup.clone();
    wide.planner.tool_radius = 0.06;
    assert!(graspable_grid_view(&sim, &wide, &target).unwrap().is_some(), "the ground truth still clears the gap");
    assert!(feasible_view(&sim, &wide, &target, &start).unwrap().is_none());
}

/// With the per-view map, GridSearch succeeds from every start from which
/// the scene is feasible, and no later than at the feasibility witness; a
/// start whose horizon ends before any such view is infeasible.
#[test]
#[cfg(feature = "native")]
fn gridsearch_succeeds_from_every_start_the_feasibility_rule_accepts() {
    use avplug::sim::{run_rollout, PolicyKind};
    let sim = scene("gap");
    let setup = setup();
    let target = prepare_target(&sim, &setup).unwrap();
    let (mut feasible, mut checked) = (0, 0);
    for (polar, azimuth) in [(85.0, -90.0), (70.0, 0.0), (55.0, 45.0), (60.0, 90.0)] {
        let start = view(&sim, polar, azimuth);
        let reachable = reachable_grid_views(&sim, &setup, &start).unwrap();
        let Some(witness) = feasible_view(&sim, &setup, &target, &start).unwrap() else { continue };
        feasible += 1;
        let r = run_rollout(&sim, PolicyKind::Gridsearch, &setup, &target, 0, Some(start), false, |_, _| {}).unwrap();
        assert!(r.success, "from ({polar}, {azimuth}): {}", r.ended);
        let at = reachable.iter().position(|v| v.position == witness.position).expect("the witness is reachable");
        assert!(r.steps <= at, "from ({polar}, {azimuth}): {} steps, witness at {at}", r.steps);
        checked += 1;
    }
    assert!(feasible > 0 && checked == feasible);
    // A horizon of one move reaches two views: from the far corner, none near a clear grasp.
    let mut short = setup.clone();
    short.planner.max_steps = 1;
    let corner = view(&sim, 85.0, -90.0);
    assert_eq!(reachable_grid_views(&sim, &short, &corner).unwrap().len(), 2);
    assert!(feasible_view(&sim, &short, &target, &corner).unwrap().is_none());
}

#[test]
fn occluded_starts_are_seeded_grid_views_without_a_clear_grasp() {
    let sim = scene("hidden");
    let setup = setup();
    with_judge(&sim, &setup, |judge, target| occluded_draws_check(&sim, &setup, judge, target));
    assert!("sideways".parse::<InitialViewDraw>().unwrap_err().to_string().contains("uniform or occluded"));
}

fn occluded_draws_check(sim: &SimScene, setup: &RolloutSetup, judge: &mut ViewJudge, target: &TargetKnowledge) {
    let workspace = workspace_of(sim).unwrap();
    let mut distinct = std::collections::HashSet::new();
    for seed in 0..6u64 {
        let drawn = draw_initial_view(sim, setup, target, InitialViewDraw::Occluded, seed).unwrap();
        assert!(drawn.occluded);
        assert_eq!(drawn, draw_initial_view(sim, setup, target, InitialViewDraw::Occluded, seed).unwrap(), "seeded");
        let v = drawn.view;
        let verdict = judge.judge(&v).unwrap();
        assert!(!verdict.graspable, "seed {seed}: {verdict:?}");
        assert!(workspace.bounds.contains(verdict.angles), "{verdict:?}");
        assert_eq!(v.focal_point, Point3::origin());
        distinct.insert(format!("{:.3?}", v.position));
        let uniform = draw_initial_view(sim, setup, target, InitialViewDraw::Uniform, seed).unwrap();
        assert!(!uniform.occluded);
        assert_eq!(uniform.view, initial_view(&workspace, setup.planner.grid_step_deg, seed).unwrap());
    }
    assert!(distinct.len() > 1, "the draw ignores the seed");
}

#[cfg(feature = "cli")]
#[test]
#[cfg(feature = "native")]
fn the_views_command_maps_the_grid_and_rollouts_start_occluded() {
    let gap = test_scene("gap");
    let out = crate::support::avplug(&["views", &gap]);
    crate::support::ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let percent: f64 = text
        .split(": ")
        .nth(1)
        .and_then(|t| t.split(" %").next())
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("no percentage in {text}"));
    assert!(percent > 0.0 && percent < 100.0, "{text}");
    // 7 polar rows of 37 views each, drawn as a map under an azimuth ruler
    // (the ends and every 45 deg) and above a legend.
    let rows: Vec<&str> = text.lines().filter(|l| l.trim_start().starts_with("polar")).collect();
    assert_eq!(rows.len(), 7, "{text}");
    assert!(rows.iter().all(|r| r.len() == rows[0].len()) && rows[0].starts_with("  polar   55 |"), "{text}");
    assert!(text.contains('#'), "{text}");
    let lines: Vec<&str> = text.lines().collect();
    let ruler = lines.iter().position(|l| l.starts_with("  azimuth")).unwrap_or_else(|| panic!("{text}"));
    let labels: Vec<&str> = lines[ruler].split_whitespace().skip(1).collect();
    assert_eq!(labels, ["-90", "-45", "0", "45", "90"], "{text}");
    // One tick per label, under the columns of those azimuths (5 deg a column from -90).
    let ticks: Vec<usize> = lines[ruler + 1].match_indices('\'').map(|(k, _)| k).collect();
    let cells = rows[0].find('|').unwrap() + 1;
    assert_eq!(ticks, [0, 9, 18, 27, 36].map(|c| cells + c), "{text}");
    assert!(lines[ruler + 2].starts_with("  polar"), "{text}");
    assert!(text.contains("# graspable") && text.contains("blank: hidden"), "{text}");

    let path = test_scene("hidden");

    // A seeded rollout with the default occluded start cannot succeed without moving.
    let out = crate::support::avplug(&["rollout", &path, "--seed", "3", "--json"]);
    crate::support::ok(&out);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(r["steps"].as_u64().unwrap() >= 1 || r["success"] == false, "{r}");
}

#[test]
#[cfg(feature = "native")]
/// Uninspected, GridSearch defers its map updates and the simulator renders
/// only the pixels and grasps it uses; inspected, it updates at once from
/// whole frames. The decisions are the same.
fn gridsearch_decides_the_same_deferred_from_partial_frames_or_eager_from_whole_ones() {
    use avplug::planner::GridSearchMap;
    use avplug::sim::{run_rollout, PolicyKind};
    let sim = scene("hidden");
    let start = view(&sim, 60.0, 0.0);
    for map in [GridSearchMap::View, GridSearchMap::Accumulated] {
        let mut setup = setup();
        setup.planner.gridsearch_map = map;
        let target = prepare_target(&sim, &setup).unwrap();
        let run = |inspect: bool| {
            let mut checks = Vec::new();
            let r = run_rollout(&sim, PolicyKind::Gridsearch, &setup, &target, 0, Some(start), inspect, |record, _| {
                checks.push(record.reasons.grasps_colliding)
            })
            .unwrap();
            assert_eq!(r.times.partial_observations, if inspect { 0 } else { r.times.observations });
            (r.success, r.steps, r.distance_m, r.ended, checks)
        };
        let (deferred, eager) = (run(false), run(true));
        assert!(deferred.0 && deferred.1 > 5, "{map:?}: {deferred:?}");
        assert_eq!(deferred, eager, "{map:?}");
    }
}

/// The judge's quick test, from the pixels around the contacts of the grasps
/// that could decide it, agrees with its whole-frame verdict on every grid view.
#[test]
fn the_partial_graspable_test_agrees_with_the_whole_frame_verdict() {
    let sim = scene("gap");
    let setup = setup();
    let views = avplug::sim::views::grid_views(&sim, setup.planner.grid_step_deg).unwrap();
    let (mut graspable, mut agree) = (0, 0);
    with_judge(&sim, &setup, |judge, _| {
        for v in views.iter().step_by(3) {
            let whole = judge.judge_whole_frame(v).unwrap().graspable;
            assert_eq!(judge.graspable(v).unwrap(), whole, "{:?}", v.angles());
            graspable += usize::from(whole);
            agree += 1;
        }
    });
    assert!(graspable > 0 && graspable < agree, "{graspable} of {agree} graspable");
}

/// The judge renders only the target's window and the pixels around the
/// good grasps' contacts; its verdicts are those of the whole frame, in the
/// gap scene and in a cluttered one.
#[test]
fn the_judge_from_windows_gives_the_whole_frame_verdicts() {
    use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, SamplerOptions, Scene};
    let setup = setup();
    let env = Environment::new(EnvironmentKind::Counter);
    let file = sample_scene(&env, &ObjectSet::tier(3).unwrap(), 4, &SamplerOptions::default()).unwrap();
    let sampled = Scene::from_file(file, "".as_ref(), "sampled".as_ref()).unwrap();
    let clutter = SimScene::new(sampled, Backends::default().ray_casters).unwrap();
    for (sim, every) in [(scene("gap"), 1), (clutter, 3)] {
        let views = avplug::sim::views::grid_views(&sim, setup.planner.grid_step_deg).unwrap();
        let (mut seen, mut graspable) = (0, 0);
        with_judge(&sim, &setup, |judge, _| {
            for v in views.iter().step_by(every) {
                let whole = judge.judge_whole_frame(v).unwrap();
                assert_eq!(judge.judge(v).unwrap(), whole, "{:?}", v.angles());
                seen += usize::from(whole.target_pixels > 0);
                graspable += usize::from(whole.graspable);
            }
        });
        assert!(seen > 0 && graspable > 0, "{seen} views see the target, {graspable} graspable");
    }
}

/// Over a cell's scenes, each scene gets its map under its name, then the
/// summary; the scenes run in parallel and the verdicts do not depend on
/// the thread count.
#[cfg(feature = "cli")]
#[test]
#[cfg(feature = "native")]
fn the_views_command_maps_every_scene_of_a_cell_the_same_on_any_thread_count() {
    use crate::support::{avplug_command, ok};
    let args = ["views", "--env", "counter", "--tier", "1", "--count", "2", "--all-scenes"];
    let text = ok(&avplug_command().args(args).output().unwrap());
    let names: Vec<&str> = text.lines().filter(|l| l.starts_with("counter tier 1 scene")).collect();
    assert_eq!(names.len(), 2, "{text}");
    assert_eq!(text.matches("  azimuth").count(), 2, "{text}");
    assert_eq!(text.matches("# graspable").count(), 2, "{text}");
    let last = text.lines().last().unwrap();
    assert!(last.starts_with("graspable views over 2 scenes"), "{text}");
    // Each map follows its scene's line.
    let at = |needle: &str| text.find(needle).unwrap();
    assert!(at("scene 0:") < at("  azimuth") && text.rfind("  azimuth").unwrap() > at("scene 1:"), "{text}");
    let brief = ok(&avplug_command().args(args).arg("--brief").output().unwrap());
    assert_eq!(brief.lines().count(), 3, "{brief}");
    assert!(brief.lines().zip(names.iter()).all(|(a, b)| a == *b), "{brief}");
    // One thread: the same verdicts, in the same order.
    let one = avplug_command().args(args).arg("--json").env("RAYON_NUM_THREADS", "1").output().unwrap();
    let surveys: serde_json::Value = serde_json::from_str(&ok(&one)).unwrap();
    let surveys = surveys.as_array().unwrap();
    assert_eq!(surveys.len(), 2);
    for (survey, name) in surveys.iter().zip(&names) {
        let percent = 100.0 * survey["graspable_fraction"].as_f64().unwrap();
        let views = survey["views"].as_array().unwrap().len();
        let line = format!("{}: {percent:.1} % of {views} grid views graspable", survey["scene"].as_str().unwrap());
        assert_eq!(&line, name);
    }
}
