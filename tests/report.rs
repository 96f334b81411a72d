//! Reports of experiments through the real binary: figures, confidence
//! intervals, and sharded runs joined by `avplug merge`.

#[cfg(feature = "native")]
use crate::support::{avplug, fails};

/// The summary without its timing fields (a rollout run twice is timed anew).
#[cfg(feature = "native")]
fn untimed_summary(dir: &std::path::Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    let mut rows: Vec<serde_json::Value> = serde_json::from_value(summary["cells"].clone()).unwrap();
    for r in &mut rows {
        let o = r.as_object_mut().unwrap();
        o.remove("planning_ms_mean");
        o.remove("planning_ms_p95");
    }
    rows
}

#[cfg(feature = "native")]
/// The rows without their timing, by key (an experiment appends them as they finish).
fn untimed_rows(dir: &std::path::Path) -> Vec<serde_json::Value> {
    let mut rows: Vec<serde_json::Value> = std::fs::read_to_string(dir.join("rollouts.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("planning_ms");
            v.as_object_mut().unwrap().remove("profile");
            v
        })
        .collect();
    rows.sort_by_key(|r| (r["scene_index"].as_u64(), r["policy"].as_str().map(String::from)));
    rows
}

#[cfg(feature = "native")]
fn run_ok(args: &[&str]) -> (String, String) {
    let o = avplug(args);
    let (stdout, stderr) =
        (String::from_utf8_lossy(&o.stdout).to_string(), String::from_utf8_lossy(&o.stderr).to_string());
    assert!(o.status.success(), "avplug {args:?} failed:\n{stdout}\n{stderr}");
    (stdout, stderr)
}

#[test]
#[cfg(feature = "native")]
fn two_shards_merged_give_the_unsharded_summary_and_gaps_and_conflicts_are_reported() {
    let root = tempfile::tempdir().unwrap();
    let dir = |name: &str| root.path().join(name);
    let path = |name: &str| dir(name).to_str().unwrap().to_string();
    let experiment = |out: &str, shard: &str| {
        let (all, shard_arg) = (path(out), shard.to_string());
        let mut args: Vec<&str> =
            "experiment --envs tabletop --tiers 1 --policies avplug,gridsearch --rollouts 3 --seed 9 --quiet"
                .split(' ')
                .collect();
        args.extend(["--shard", &shard_arg, "--out", &all]);
        run_ok(&args).0
    };
    let whole = experiment("all", "0/1");
    // The experiment reports its speed and its figures.
    assert!(whole.contains("rollouts/s"), "{whole}");
    for f in ["fig5_steps.png", "fig5_steps.svg", "distance.png", "distance.svg", "success.png", "success.svg"] {
        assert!(whole.contains(f), "{f} not printed:\n{whole}");
        assert!(dir("all").join(f).exists(), "{f}");
    }
    // Medians are printed with their intervals, `median [lo, hi]`.
    let avplug_line = whole.lines().find(|l| l.starts_with("| tabletop | 1 | avplug |")).unwrap();
    assert!(avplug_line.split('|').nth(4).unwrap().contains(" ["), "{avplug_line}");
    experiment("s0", "0/2");
    experiment("s1", "1/2");
    let (merged, _) = run_ok(&["merge", &path("s0"), &path("s1"), "--out", &path("merged")]);
    assert!(merged.contains("6 rollouts from 2 folders"), "{merged}");
    assert_eq!(
        untimed_summary(&dir("all")),
        untimed_summary(&dir("merged")),
        "merged shards differ from the unsharded run"
    );
    assert_eq!(untimed_rows(&dir("all")), untimed_rows(&dir("merged")), "the rows differ");
    for f in ["summary.md", "summary.csv", "fig5_steps.png", "distance.svg", "success.png", "spec.json"] {
        assert!(dir("merged").join(f).exists(), "merge wrote no {f}");
    }
    let png = image::open(dir("merged").join("fig5_steps.png")).unwrap();
    assert!(png.width() > 0 && png.height() > 0);

    // Merging again, with a shard given twice, drops the duplicates.
    let (again, _) = run_ok(&["merge", &path("s0"), &path("s1"), &path("all"), "--out", &path("merged")]);
    assert!(again.contains("6 rollouts from 4 folders (12 duplicates dropped)"), "{again}");

    // One shard alone: the other shard's rows are named as missing.
    let (_, stderr) = run_ok(&["merge", &path("s0"), "--out", &path("half")]);
    assert!(stderr.contains("2 of 6 rollouts are missing"), "{stderr}");
    assert!(stderr.contains("tabletop tier 1 scene 1 avplug (shard 1/2)"), "{stderr}");
    let strict = avplug(&["merge", &path("s0"), "--out", &path("strict"), "--strict"]);
    fails(&strict);

    // A shard run with another seed is refused.
    std::fs::create_dir_all(dir("other")).unwrap();
    std::fs::copy(dir("s1").join("rollouts.jsonl"), dir("other").join("rollouts.jsonl")).unwrap();
    let spec = std::fs::read_to_string(dir("s1").join("spec.json")).unwrap().replace("\"seed\": 9", "\"seed\": 10");
    std::fs::write(dir("other").join("spec.json"), spec).unwrap();
    let o = avplug(&["merge", &path("s0"), &path("other"), "--out", &path("bad")]);
    let stderr = fails(&o);
    assert!(stderr.contains("batch.seed"), "{stderr}");

    // A shard whose row disagrees with another's copy of it is refused.
    let rows = std::fs::read_to_string(dir("all").join("rollouts.jsonl")).unwrap();
    // A row of scene 0, which shard 0/2 holds (rows are appended in finishing order).
    let first: serde_json::Value = rows
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .find(|r| r["scene_index"] == 0)
        .expect("a row of scene 0");
    let mut changed = first.clone();
    changed["steps"] = serde_json::json!(first["steps"].as_u64().unwrap() + 1);
    std::fs::create_dir_all(dir("edited")).unwrap();
    std::fs::copy(dir("s0").join("spec.json"), dir("edited").join("spec.json")).unwrap();
    std::fs::write(dir("edited").join("rollouts.jsonl"), format!("{changed}\n")).unwrap();
    let o = avplug(&["merge", &path("s0"), &path("edited"), "--out", &path("bad")]);
    let stderr = fails(&o);
    assert!(stderr.contains("disagree on the rollout tabletop tier 1 scene 0"), "{stderr}");
}
