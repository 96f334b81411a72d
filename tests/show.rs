//! `avplug show TRACE --step K`: the step pictures of a traced rollout, through the real binary.

use crate::support::{avplug, fails};

#[test]
fn a_trace_without_a_header_is_refused_with_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("old.jsonl");
    std::fs::write(&trace, "{\"step\":0,\"view\":{\"position\":[0.0,0.0,0.6],\"focal_point\":[0.0,0.0,0.0]}}\n")
        .unwrap();
    let out = avplug(&["show", trace.to_str().unwrap(), "--step", "0"]);
    let err = fails(&out);
    assert!(err.contains("has no header line"), "{err}");
}

#[cfg(feature = "native")]
mod replay {
    use std::path::Path;

    use super::*;
    use crate::support::{ok, test_scene};

    /// Runs `rollout` on the hidden-target scene (a copy in `dir`) with a trace; returns the trace path.
    /// A traced rollout in a fresh temporary folder (kept alive by the guard).
    fn traced_rollout_in_temp() -> (tempfile::TempDir, std::path::PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let trace = traced_rollout(dir.path());
        (dir, trace)
    }

    fn traced_rollout(dir: &Path) -> std::path::PathBuf {
        let scene = dir.join("hidden.toml");
        std::fs::copy(test_scene("hidden"), &scene).unwrap();
        let trace = dir.join("trace.jsonl");
        let out = avplug(&[
            "rollout",
            scene.to_str().unwrap(),
            "--initial",
            "60,0",
            "--trace",
            trace.to_str().unwrap(),
            "--json",
        ]);
        ok(&out);
        trace
    }

    /// The robot's pipeline draws depth noise from the rollout's seed; the
    /// replay must draw the same noise to make the same decisions.
    #[test]
    fn a_noisy_robot_pipeline_rollout_replays_to_its_last_step() {
        let dir = tempfile::tempdir().unwrap();
        let scene = dir.path().join("hidden.toml");
        std::fs::copy(test_scene("hidden"), &scene).unwrap();
        let trace = dir.path().join("robot.jsonl");
        let (scene, trace_arg) = (scene.to_str().unwrap(), trace.to_str().unwrap());
        let args = ["rollout", scene, "--pipeline", "robot", "--seed", "3", "--initial", "60,0", "--trace", trace_arg];
        ok(&avplug(&args));
        // Header, one record per planning call, result: the last record's step.
        let text = std::fs::read_to_string(&trace).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let record: serde_json::Value = serde_json::from_str(lines[lines.len() - 2]).unwrap();
        let last = record["step"].as_u64().unwrap();
        assert!(last >= 1, "the rollout should move at least once");
        let last = last.to_string();
        let shown = ok(&show(&trace, &last, &dir.path().join("shown")));
        assert!(shown.contains(&format!("step {last} of")), "{shown}");
    }

    fn show(trace: &Path, step: &str, out: &Path) -> std::process::Output {
        avplug(&["show", trace.to_str().unwrap(), "--step", step, "--out", out.to_str().unwrap()])
    }

    /// Pixels of the PNG that are not white.
    fn inked_pixels(path: &Path, size: (u32, u32)) -> usize {
        let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8();
        assert_eq!(img.dimensions(), size, "{}", path.display());
        img.pixels().filter(|p| p.0 != [255, 255, 255]).count()
    }

    #[test]
    fn the_hidden_target_step_draws_every_panel() {
        let (dir, trace) = traced_rollout_in_temp();
        let header: serde_json::Value =
            serde_json::from_str(std::fs::read_to_string(&trace).unwrap().lines().next().unwrap()).unwrap();
        assert_eq!(header["avplug_trace"], 1);
        assert_eq!(header["policy"], "avplug");
        let pics = dir.path().join("pics");
        let out = show(&trace, "0", &pics);
        let stdout = ok(&out);
        assert!(stdout.contains("hidden-target"), "{stdout}");
        assert!(!stdout.contains("not drawn"), "{stdout}");
        for panel in ["a_depth", "b_slice", "c_location", "d_views", "e_quality", "scene3d"] {
            let png = pics.join(format!("step000_{panel}.png"));
            let inked = inked_pixels(&png, (640, 480));
            assert!(inked > 640 * 480 / 10, "{panel}: only {inked} non-white pixels");
            let svg = std::fs::read_to_string(pics.join(format!("step000_{panel}.svg"))).unwrap();
            assert!(svg.contains("<svg") && svg.contains("<rect"), "{panel}.svg");
        }
        assert!(inked_pixels(&pics.join("step000.png"), (1800, 1000)) > 1800 * 1000 / 5);
        assert!(pics.join("step000.svg").exists());
    }

    #[test]
    fn the_grasp_step_says_which_panels_are_absent() {
        let (dir, trace) = traced_rollout_in_temp();
        let pics = dir.path().join("pics");
        let out = show(&trace, "1", &pics);
        let stdout = ok(&out);
        assert!(stdout.contains("c_location not drawn") && stdout.contains("d_views not drawn"), "{stdout}");
        assert!(pics.join("step001_a_depth.png").exists() && !pics.join("step001_d_views.png").exists());
    }

    #[test]
    fn a_step_beyond_the_trace_is_a_clear_error() {
        let (dir, trace) = traced_rollout_in_temp();
        let err = fails(&show(&trace, "7", &dir.path().join("pics")));
        assert!(err.contains("--step 7 is beyond the trace") && err.contains("steps 0 to 2"), "{err}");
    }

    #[test]
    fn a_tampered_view_is_reported_as_a_mismatch() {
        let (dir, trace) = traced_rollout_in_temp();
        let text = std::fs::read_to_string(&trace).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        // The step-1 record: move its observed view by 2 cm.
        let k = lines.iter().position(|l| l.contains("\"step\":1")).unwrap();
        let mut record: serde_json::Value = serde_json::from_str(&lines[k]).unwrap();
        let x = record["view"]["position"][0].as_f64().unwrap();
        record["view"]["position"][0] = serde_json::json!(x + 0.02);
        lines[k] = record.to_string();
        std::fs::write(&trace, lines.join("\n") + "\n").unwrap();
        let err = fails(&show(&trace, "1", &dir.path().join("pics")));
        assert!(err.contains("does not match the trace") && err.contains("step 1"), "{err}");
    }

    /// The trace checks the scene's content, not its bytes: comments,
    /// blank lines and another spelling of the same numbers pass.
    #[test]
    fn a_comment_or_formatting_edit_of_the_scene_file_is_not_a_change() {
        let (dir, trace) = traced_rollout_in_temp();
        let scene = dir.path().join("hidden.toml");
        let text = std::fs::read_to_string(&scene).unwrap();
        let edited =
            format!("# my notes on this scene\n\n{}\n# the end\n", text.replace("x = -0.12", "x   =   -0.120"));
        assert_ne!(edited, text);
        std::fs::write(&scene, edited).unwrap();
        let shown = ok(&show(&trace, "1", &dir.path().join("pics")));
        assert!(shown.contains("step 1 of"), "{shown}");
    }

    /// The trace stores the scene relative to its own folder (created if
    /// missing): the two moved together still replay.
    #[test]
    fn a_trace_and_its_scene_moved_together_still_replay() {
        let root = tempfile::tempdir().unwrap();
        let project = root.path().join("project");
        std::fs::create_dir_all(&project).unwrap();
        let scene = project.join("hidden.toml");
        std::fs::copy(test_scene("hidden"), &scene).unwrap();
        let trace = project.join("traces/new/trace.jsonl");
        let (s, t) = (scene.to_str().unwrap(), trace.to_str().unwrap());
        ok(&avplug(&["rollout", s, "--initial", "60,0", "--trace", t, "--json"]));
        let header: serde_json::Value =
            serde_json::from_str(std::fs::read_to_string(&trace).unwrap().lines().next().unwrap()).unwrap();
        assert_eq!(header["scene"], "../../hidden.toml");
        let moved = root.path().join("moved");
        std::fs::rename(&project, &moved).unwrap();
        let shown = ok(&show(&moved.join("traces/new/trace.jsonl"), "1", &moved.join("pics")));
        assert!(shown.contains("step 1 of"), "{shown}");
    }

    #[test]
    fn a_changed_scene_file_is_a_clear_error() {
        let (dir, trace) = traced_rollout_in_temp();
        let scene = dir.path().join("hidden.toml");
        let text = std::fs::read_to_string(&scene).unwrap();
        std::fs::write(&scene, text.replace("x = -0.12", "x = -0.10")).unwrap();
        let err = fails(&show(&trace, "0", &dir.path().join("pics")));
        assert!(err.contains("changed since the trace was written"), "{err}");
    }
}
