//! `--rerun FILE.rrd` on `plan` and `rollout`: the recording read back with
//! rerun's own decoder (with the `rerun` feature), or a clear error (without).

use crate::support::{avplug, fails, render_frame, test_scene};

#[test]
fn rerun_and_rerun_spawn_exclude_each_other() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("x.rrd");
    let err = fails(&avplug(&["plan", "frames", "--rerun", rrd.to_str().unwrap(), "--rerun-spawn"]));
    assert!(err.contains("--rerun-spawn") && err.contains("cannot be used with"), "{err}");
}

#[cfg(not(feature = "rerun"))]
#[test]
fn without_the_feature_rerun_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    render_frame(&test_scene("hidden"), "60,0", &dir.path().join("frames/000"));
    let rrd = dir.path().join("x.rrd");
    let frames = dir.path().join("frames");
    let err =
        fails(&avplug(&["plan", frames.to_str().unwrap(), "--backends", "pure", "--rerun", rrd.to_str().unwrap()]));
    assert!(err.contains("built without rerun support") && err.contains("--features rerun"), "{err}");
    assert!(!rrd.exists());
}

#[cfg(feature = "rerun")]
mod with_rerun {
    use super::*;
    use crate::support::ok;
    use crate::support::plan_recording_json as plan;
    use avplug::viz::rerun::read_recording;

    #[test]
    fn a_plan_recording_holds_one_step_per_frame_with_the_hidden_target_internals() {
        let dir = tempfile::tempdir().unwrap();
        let frames = dir.path().join("frames");
        let hidden = test_scene("hidden");
        render_frame(&hidden, "60,0", &frames.join("000"));
        render_frame(&hidden, "75,10", &frames.join("001"));
        let rrd = dir.path().join("out/plan.rrd");
        let recorded = plan(&frames, &["--rerun", rrd.to_str().unwrap()]);
        // Recording turns the policy's inspection on; the decision stays the same.
        let plain = plan(&frames, &[]);
        assert_eq!(recorded["decision"], plain["decision"]);

        let contents = read_recording(&rrd).expect("rerun decodes the recording");
        assert_eq!(contents.application.as_deref(), Some("avplug plan"));
        assert_eq!(contents.planning_calls, [0, 1]);
        for entity in [
            "world/camera",
            "world/camera/depth",
            "world/camera/target_mask",
            "world/camera_path",
            "world/points",
            "world/map/occupied",
            "world/map_bounds",
            "world/slice",
            "world/location",
            "world/candidate_locations",
            "world/candidate_views",
            "world/chosen_view",
            "decision",
            "planning_ms",
        ] {
            assert!(contents.entities.iter().any(|e| e == entity), "{entity} missing from {:?}", contents.entities);
        }
        // One decision line per frame, naming the branch and the move the plan printed.
        assert_eq!(contents.decisions.len(), 2, "{:?}", contents.decisions);
        let next = &recorded["decision"]["view"]["position"];
        let moved = format!(
            "move to ({:.3}, {:.3}, {:.3})",
            next[0].as_f64().unwrap(),
            next[1].as_f64().unwrap(),
            next[2].as_f64().unwrap()
        );
        assert!(
            contents.decisions[1].contains("hidden-target") && contents.decisions[1].contains(&moved),
            "{:?}",
            contents.decisions
        );
        // The camera and its images are logged at each step; the map grows.
        assert_eq!(contents.rows["world/camera/depth"], 2);
    }

    #[test]
    fn a_rollout_recording_ends_with_the_chosen_grasp() {
        let dir = tempfile::tempdir().unwrap();
        let rrd = dir.path().join("rollout.rrd");
        let out = ok(&avplug(&[
            "rollout",
            &test_scene("hidden"),
            "--initial",
            "60,0",
            "--backends",
            "pure",
            "--rerun",
            rrd.to_str().unwrap(),
            "--json",
        ]));
        let result: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(result["success"], true, "{result}");
        let contents = read_recording(&rrd).expect("rerun decodes the recording");
        assert_eq!(contents.application.as_deref(), Some("avplug rollout"));
        // Every planning call is one step: the moves, then the successful attempt.
        let calls = result["steps"].as_u64().unwrap() as usize - result["align_steps"].as_u64().unwrap() as usize
            + result["attempts"].as_u64().unwrap() as usize;
        assert_eq!(contents.planning_calls, (0..calls as i64).collect::<Vec<_>>());
        assert_eq!(contents.decisions.len(), calls);
        assert!(contents.decisions.last().unwrap().contains("grasp at"), "{:?}", contents.decisions);
        assert!(contents.entities.iter().any(|e| e == "world/chosen_grasp"));
        assert!(contents.entities.iter().any(|e| e == "world/grasps"));
    }

    #[test]
    fn spawning_without_a_viewer_on_the_path_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let out = crate::support::avplug_command()
            .args(["rollout", &test_scene("hidden"), "--initial", "60,0", "--rerun-spawn"])
            .env("PATH", dir.path())
            .output()
            .unwrap();
        let err = fails(&out);
        assert!(err.contains("rerun viewer") && err.contains("Rerun Viewer executable"), "{err}");
    }

    #[test]
    fn unreadable_recordings_and_unwritable_targets_are_clear_errors() {
        let dir = tempfile::tempdir().unwrap();
        let not_rrd = dir.path().join("notes.rrd");
        std::fs::write(&not_rrd, "these are not rerun messages").unwrap();
        let err = read_recording(&not_rrd).unwrap_err().to_string();
        assert!(err.contains("notes.rrd") && err.contains("not a rerun recording"), "{err}");
        let missing = read_recording(&dir.path().join("absent.rrd")).unwrap_err().to_string();
        assert!(missing.contains("absent.rrd"), "{missing}");

        // A file where the recording's folder should be.
        let blocker = dir.path().join("blocker");
        std::fs::write(&blocker, "").unwrap();
        let target = blocker.join("x.rrd");
        let err = fails(&avplug(&[
            "rollout",
            &test_scene("hidden"),
            "--initial",
            "60,0",
            "--rerun",
            target.to_str().unwrap(),
        ]));
        assert!(err.contains("blocker"), "{err}");
    }
}
