//! Joining the output folders of sharded runs (`avplug experiment --shard
//! I/N`) into one: their rows, checked against each other and against the
//! experiment's spec, and what is still missing.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::experiment::batch::{read_rows, rewrite_rows, row_key, BatchSpec, RowKey, Shard};
use crate::experiment::RolloutRow;
use crate::sim::setup::RolloutSetup;
use crate::{Error, Result};

/// The row file of an experiment folder.
pub const ROWS_FILE: &str = "rollouts.jsonl";
/// The spec file of an experiment folder.
pub const SPEC_FILE: &str = "spec.json";

/// What an experiment folder's rows were run with: `spec.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecFile {
    /// The batch (with the shard the folder ran).
    pub batch: BatchSpec,
    /// The rollouts' setup ([`RolloutSetup`] as JSON, kept as a value so a
    /// folder written by another version still compares field by field).
    pub setup: serde_json::Value,
}

impl SpecFile {
    /// The spec of `batch` run with `setup`.
    pub fn new(batch: &BatchSpec, setup: &RolloutSetup) -> Result<SpecFile> {
        let setup = serde_json::to_value(setup).map_err(|e| Error::invalid("rollout setup", e.to_string()))?;
        Ok(SpecFile { batch: batch.clone(), setup })
    }

    /// The first field (a dotted path) in which `self` and `other` differ
    /// as shards of one experiment, with its value in each; `None` when they agree.
    pub fn difference(&self, other: &SpecFile) -> Result<Option<(String, String, String)>> {
        Ok(first_difference(&self.comparable()?, &other.comparable()?, ""))
    }

    /// What must agree between shards: everything but the shard and the
    /// grasp-set cache folder (a machine's own).
    fn comparable(&self) -> Result<serde_json::Value> {
        let mut v = serde_json::to_value(self).map_err(|e| Error::invalid("spec", e.to_string()))?;
        if let Some(batch) = v.get_mut("batch").and_then(|b| b.as_object_mut()) {
            batch.remove("shard");
        }
        if let Some(setup) = v.get_mut("setup").and_then(|s| s.as_object_mut()) {
            setup.remove("cache_dir");
        }
        Ok(v)
    }
}

/// Writes `spec` as `dir/spec.json`.
pub fn write_spec(dir: &Path, spec: &SpecFile) -> Result<PathBuf> {
    let path = dir.join(SPEC_FILE);
    let text = serde_json::to_string_pretty(spec).map_err(|e| Error::invalid("spec", e.to_string()))?;
    std::fs::write(&path, text + "\n").map_err(|e| Error::io(&path, e))?;
    Ok(path)
}

/// Prepares the experiment folder `dir` for `batch` run with `setup`:
/// creates it and writes its `spec.json`. Returns the first difference (a
/// dotted field, its value before and now) from the spec an earlier run
/// left there, whose rows are then reused as they are.
pub fn prepare_folder(dir: &Path, batch: &BatchSpec, setup: &RolloutSetup) -> Result<Option<(String, String, String)>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let spec = SpecFile::new(batch, setup)?;
    let difference = match read_spec(dir)? {
        Some(earlier) => earlier.difference(&spec)?,
        None => None,
    };
    write_spec(dir, &spec)?;
    Ok(difference)
}

/// `dir/spec.json`, or `None` when the folder has none (written before
/// specs were recorded, or rows joined by hand).
pub fn read_spec(dir: &Path) -> Result<Option<SpecFile>> {
    let path = dir.join(SPEC_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map(Some).map_err(|e| Error::BadFile { path, problem: e.to_string() }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Error::io(path, e)),
    }
}

/// The first place where `a` and `b` differ, as (path, value in a, value in b).
fn first_difference(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => first_difference(p, q, &sub),
                    (p, q) => Some((
                        sub,
                        p.map_or("(absent)".into(), |v| v.to_string()),
                        q.map_or("(absent)".into(), |v| v.to_string()),
                    )),
                }
            })
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            x.iter().zip(y).enumerate().find_map(|(i, (p, q))| first_difference(p, q, &format!("{path}[{i}]")))
        }
        _ if a == b => None,
        _ => Some((path.to_string(), a.to_string(), b.to_string())),
    }
}

/// A row as compared between shards: without its timing, which a rerun of
/// the same rollout measures anew.
fn outcome(row: &RolloutRow) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(row).map_err(|e| Error::invalid("rollout row", e.to_string()))?;
    if let Some(o) = v.as_object_mut() {
        o.remove("planning_ms");
        o.remove("profile");
    }
    Ok(v)
}

/// A rollout of the spec that no folder holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissingRow {
    /// Its key.
    pub key: RowKey,
    /// Its scene's index in the whole batch: shard `I/N` runs the scenes with `scene % N == I`.
    pub scene: usize,
}

/// The folders' rows, joined.
#[derive(Debug, Clone)]
pub struct Merged {
    /// Every row, once, in the order `avplug experiment` reports them.
    pub rows: Vec<RolloutRow>,
    /// The whole experiment's spec (shard 0/1), when some folder recorded one.
    pub spec: Option<SpecFile>,
    /// The shard each folder ran, as its spec says (`None`: no spec).
    pub shards: Vec<(PathBuf, Option<Shard>)>,
    /// Rows found more than once (the same rollout in two folders; kept once).
    pub duplicates: usize,
    /// Rows outside the spec (another tier, policy or more scenes), left out.
    pub ignored: Vec<RowKey>,
    /// Rollouts of the spec that no folder holds, in job order.
    pub missing: Vec<MissingRow>,
}

impl Merged {
    /// The number of shards the folders were run as, if they all agree on it.
    pub fn shard_count(&self) -> Option<usize> {
        let mut counts = self.shards.iter().filter_map(|s| s.1.map(Shard::count));
        let first = counts.next()?;
        counts.all(|n| n == first).then_some(first)
    }

    /// The shards that miss rows, when the folders agree on their count.
    pub fn shards_missing_rows(&self) -> Option<Vec<Shard>> {
        let n = self.shard_count()?;
        let mut absent: Vec<usize> = self.missing.iter().map(|m| m.scene % n).collect();
        absent.sort_unstable();
        absent.dedup();
        absent.into_iter().map(|i| Shard::new(i, n)).collect::<Result<_>>().ok()
    }
}

/// The folders a merge into `out` reads: `dirs` without repeats (the same
/// folder by any path), then `out` itself when it already holds rows,
/// since rows there are joined, never overwritten. The flag says whether
/// `out` was added.
pub fn merge_inputs(dirs: &[PathBuf], out: &Path) -> (Vec<PathBuf>, bool) {
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    };
    let mut inputs: Vec<PathBuf> = Vec::new();
    for d in dirs {
        if !inputs.iter().any(|x| same(x, d)) {
            inputs.push(d.clone());
        }
    }
    let add_out = out.join(ROWS_FILE).exists() && !inputs.iter().any(|d| same(d, out));
    if add_out {
        inputs.push(out.to_path_buf());
    }
    (inputs, add_out)
}

/// Joins the rows of the experiment folders `dirs`. Rows are keyed by
/// (env, tier, scene index, policy, start, repeat); the same key in two folders must have
/// the same outcome (everything but `planning_ms`), else this is an error,
/// as it is when two folders' specs differ in anything but the shard and
/// the cache folder.
pub fn merge_dirs(dirs: &[PathBuf]) -> Result<Merged> {
    if dirs.is_empty() {
        return Err(Error::invalid("merge", "needs at least one experiment folder"));
    }
    let mut reference: Option<(PathBuf, SpecFile, serde_json::Value)> = None;
    let mut shards = Vec::new();
    for dir in dirs {
        if !dir.is_dir() {
            return Err(Error::invalid("merge", format!("{} is not a folder", dir.display())));
        }
        let spec = read_spec(dir)?;
        shards.push((dir.clone(), spec.as_ref().map(|s| s.batch.shard)));
        let Some(spec) = spec else { continue };
        let comparable = spec.comparable()?;
        match &reference {
            None => reference = Some((dir.clone(), spec, comparable)),
            Some((ref_dir, _, ref_value)) => {
                if let Some((path, a, b)) = first_difference(ref_value, &comparable, "") {
                    return Err(Error::invalid(
                        "shards",
                        format!(
                            "{} and {} were run with different experiments: {path} is {a} in one and {b} in the other",
                            ref_dir.join(SPEC_FILE).display(),
                            dir.join(SPEC_FILE).display()
                        ),
                    ));
                }
            }
        }
    }
    let mut seen: HashMap<RowKey, (usize, serde_json::Value)> = HashMap::new();
    let mut rows: Vec<RolloutRow> = Vec::new();
    let mut duplicates = 0;
    for (d, dir) in dirs.iter().enumerate() {
        let path = dir.join(ROWS_FILE);
        if !path.exists() {
            return Err(Error::invalid("merge", format!("{} has no {ROWS_FILE}", dir.display())));
        }
        for row in read_rows(&path)? {
            let key = row_key(&row);
            let this = outcome(&row)?;
            match seen.get(&key) {
                Some((first, other)) => {
                    if let Some((field, a, b)) = first_difference(other, &this, "") {
                        return Err(Error::invalid(
                            "shards",
                            format!(
                                "{} and {} disagree on the rollout {}: {field} is {a} in one and {b} in the other",
                                dirs[*first].join(ROWS_FILE).display(),
                                path.display(),
                                key
                            ),
                        ));
                    }
                    duplicates += 1;
                }
                None => {
                    seen.insert(key, (d, this));
                    rows.push(row);
                }
            }
        }
    }
    let spec = reference.map(|(_, mut spec, _)| {
        spec.batch.shard = Shard::WHOLE;
        spec
    });
    let (rows, ignored, missing) = match &spec {
        Some(spec) => order_by_spec(rows, &spec.batch),
        None => (order_by_first_seen(rows), Vec::new(), Vec::new()),
    };
    Ok(Merged { rows, spec, shards, duplicates, ignored, missing })
}

/// The rows in the spec's job order, the keys outside it, and the spec's
/// rollouts without a row.
fn order_by_spec(rows: Vec<RolloutRow>, batch: &BatchSpec) -> (Vec<RolloutRow>, Vec<RowKey>, Vec<MissingRow>) {
    let mut by_key: HashMap<RowKey, RolloutRow> = rows.into_iter().map(|r| (row_key(&r), r)).collect();
    let mut ordered = Vec::new();
    let mut missing = Vec::new();
    for (scene, key) in batch.keys() {
        match by_key.remove(&key) {
            Some(r) => ordered.push(r),
            None => missing.push(MissingRow { key, scene }),
        }
    }
    let mut ignored: Vec<RowKey> = by_key.into_keys().collect();
    ignored.sort();
    (ordered, ignored, missing)
}

/// Without a spec: environments and policies in first-seen order, tiers and
/// scenes increasing.
fn order_by_first_seen(mut rows: Vec<RolloutRow>) -> Vec<RolloutRow> {
    let mut envs: Vec<String> = Vec::new();
    let mut policies: Vec<String> = Vec::new();
    for r in &rows {
        if !envs.contains(&r.env) {
            envs.push(r.env.clone());
        }
        if !policies.contains(&r.policy) {
            policies.push(r.policy.clone());
        }
    }
    let pos = |v: &[String], x: &str| v.iter().position(|e| e == x).unwrap_or(usize::MAX);
    rows.sort_by_key(|r| (pos(&envs, &r.env), r.tier, r.scene_index, r.start, pos(&policies, &r.policy), r.repeat));
    rows
}

/// Writes the merged rows (and the whole experiment's spec, when known) into `dir`.
pub fn write_merged(dir: &Path, merged: &Merged) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    rewrite_rows(&dir.join(ROWS_FILE), &merged.rows)?;
    if let Some(spec) = &merged.spec {
        write_spec(dir, spec)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::batch::SceneSource;
    use crate::scene::{EnvironmentKind, PoseDraw};
    use crate::sim::setup::PolicyKind;

    fn batch(shard: (usize, usize)) -> BatchSpec {
        BatchSpec {
            envs: vec![EnvironmentKind::Tabletop],
            scenes: SceneSource::Tiers(vec![1]),
            policies: vec![PolicyKind::Avplug, PolicyKind::Gridsearch],
            rollouts: 3,
            seed: 5,
            shard: Shard::try_from(shard).unwrap(),
            occluder_poses: PoseDraw::default(),
            feasible_only: false,
            protocol: Default::default(),
        }
    }

    fn row(index: usize, policy: &str, steps: usize, planning_ms: f64) -> RolloutRow {
        RolloutRow {
            env: "tabletop".into(),
            tier: 1,
            objects: None,
            policy: policy.into(),
            scene_index: index,
            seed: index as u64,
            success: true,
            steps,
            align_steps: 0,
            distance_m: 0.1 * steps as f64,
            align_distance_m: 0.2,
            attempts: 1,
            planning_ms,
            initial_view_deg: [45.0, 10.0],
            occluded_start: true,
            scene_redraws: 0,
            start: None,
            repeat: None,
            profile: Default::default(),
            ended: "grasp succeeded".into(),
        }
    }

    fn folder(root: &Path, name: &str, shard: (usize, usize), rows: &[RolloutRow]) -> PathBuf {
        let dir = root.join(name);
        std::fs::create_dir_all(&dir).unwrap();
        write_spec(&dir, &SpecFile::new(&batch(shard), &RolloutSetup::default()).unwrap()).unwrap();
        rewrite_rows(&dir.join(ROWS_FILE), rows).unwrap();
        dir
    }

    #[test]
    fn shards_join_in_job_order_with_duplicates_dropped_and_gaps_reported() {
        let root = tempfile::tempdir().unwrap();
        // Scenes 0 and 2 are shard 0/2, scene 1 is shard 1/2.
        let a = folder(
            root.path(),
            "a",
            (0, 2),
            &[row(2, "avplug", 1, 3.0), row(0, "avplug", 0, 1.0), row(0, "gridsearch", 4, 1.0)],
        );
        let b = folder(root.path(), "b", (1, 2), &[row(1, "gridsearch", 7, 2.0), row(0, "avplug", 0, 9.0)]);
        let m = merge_dirs(&[a, b]).unwrap();
        let keys: Vec<(usize, String)> = m.rows.iter().map(|r| (r.scene_index, r.policy.clone())).collect();
        assert_eq!(
            keys,
            vec![(0, "avplug".into()), (0, "gridsearch".into()), (1, "gridsearch".into()), (2, "avplug".into())]
        );
        assert_eq!(m.rows[0].planning_ms, 1.0, "the first folder's copy is kept");
        assert_eq!(m.duplicates, 1);
        let missing: Vec<(usize, String)> = m.missing.iter().map(|x| (x.scene, x.key.policy.clone())).collect();
        assert_eq!(missing, vec![(1, "avplug".into()), (2, "gridsearch".into())]);
        assert_eq!(m.shard_count(), Some(2));
        assert_eq!(m.spec.unwrap().batch.shard, Shard::WHOLE);
    }

    #[test]
    fn disagreeing_rows_and_specs_are_refused_by_name() {
        let root = tempfile::tempdir().unwrap();
        let a = folder(root.path(), "a", (0, 2), &[row(0, "avplug", 0, 1.0)]);
        let changed = RolloutRow { steps: 3, ..row(0, "avplug", 0, 1.0) };
        let b = folder(root.path(), "b", (1, 2), &[changed]);
        let e = merge_dirs(&[a.clone(), b]).unwrap_err().to_string();
        assert!(
            e.contains("tabletop tier 1 scene 0 avplug") && e.contains("steps is 0 in one and 3 in the other"),
            "{e}"
        );
        let c = root.path().join("c");
        std::fs::create_dir_all(&c).unwrap();
        write_spec(&c, &SpecFile::new(&BatchSpec { seed: 6, ..batch((1, 2)) }, &RolloutSetup::default()).unwrap())
            .unwrap();
        rewrite_rows(&c.join(ROWS_FILE), &[]).unwrap();
        let e = merge_dirs(&[a, c]).unwrap_err().to_string();
        assert!(e.contains("batch.seed") && e.contains('5') && e.contains('6'), "{e}");
    }

    #[test]
    fn folders_without_a_spec_join_in_first_seen_order_and_rows_outside_the_spec_are_left_out() {
        let root = tempfile::tempdir().unwrap();
        let plain = root.path().join("plain");
        std::fs::create_dir_all(&plain).unwrap();
        rewrite_rows(
            &plain.join(ROWS_FILE),
            &[row(1, "gridsearch", 2, 1.0), row(0, "avplug", 0, 1.0), row(7, "avplug", 1, 1.0)],
        )
        .unwrap();
        let m = merge_dirs(std::slice::from_ref(&plain)).unwrap();
        assert!(m.spec.is_none() && m.missing.is_empty());
        let order: Vec<usize> = m.rows.iter().map(|r| r.scene_index).collect();
        assert_eq!(order, vec![0, 1, 7]);
        let with_spec = folder(root.path(), "spec", (0, 1), &[]);
        let m = merge_dirs(&[with_spec, plain]).unwrap();
        assert_eq!(m.ignored.len(), 1, "scene 7 is outside 3 rollouts");
        assert_eq!(m.rows.len(), 2);
        assert_eq!(m.missing.len(), 4);
        assert!(merge_dirs(&[]).is_err());
        assert!(merge_dirs(&[root.path().join("absent")]).is_err());
    }
}
