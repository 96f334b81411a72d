//! Grasp sets: suction grasps sampled over an object's surface with their
//! robust quality, computed in parallel and cached on disk.
//!
//! The cache file is keyed by a SHA-256 of everything the qualities depend
//! on (the model code's [`MODEL_VERSION`], mesh vertices and triangles, mass,
//! centre of mass, every cup parameter, the sample count, jitter, gravity
//! model and seed), so neither a changed input nor changed code reads a
//! stale set. Format (little-endian): the magic
//! `AVPGRASP`, a `u32` format version, the 32-byte key, a `u64` grasp count,
//! 7 `f64` per grasp (contact xyz, approach xyz, quality) and a SHA-256 of
//! all preceding bytes. A file that fails any check (size, magic, version,
//! key, checksum, non-unit approach, quality outside [0, 1]) is recomputed
//! and overwritten, never trusted.

use std::io::Write;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use super::model::{Gravity, SuctionModel};
use super::{SuctionCup, SuctionGrasp};
use crate::{Error, Result};

const MAGIC: &[u8; 8] = b"AVPGRASP";
const FORMAT_VERSION: u32 = 1;

/// The version of the code that samples grasps and computes their quality
/// (this file's sampling, `SuctionModel`'s seal, wrench and perturbation
/// model). It is part of every cache key: bump it in the same change as
/// anything that changes a computed set, so that no cached set of the old
/// code is read again. The grasp-set fingerprint test
/// (`tests/data/grasp_fingerprints.json`) fails until it is bumped and the
/// fingerprints are regenerated.
pub const MODEL_VERSION: u32 = 2;
const HEADER_LEN: usize = 8 + 4 + 32 + 8;
const GRASP_LEN: usize = 7 * 8;

/// How a grasp set is sampled.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GraspSetParams {
    /// Number of grasps (surface points). Valid range 1..=10_000_000.
    /// Default 200: the simulation's oracle, like the paper's (§V-A, a
    /// precomputed Dex-Net set), matches a finite sample rather than a dense
    /// cover. The paper gives no size; 200 was chosen by a sweep (README,
    /// results) so that a fixed view's psi cone holds about one good grasp
    /// on the bulb and the direction of approach matters. Denser sets make
    /// nearly every view that sees the target graspable
    /// (`avplug views --grasp-count`).
    pub count: usize,
    /// Seed of the surface sampling and of every grasp's perturbations.
    pub seed: u64,
    /// Standard deviation (radians) of a random tilt of each approach away
    /// from the inward surface normal; 0 keeps approach = -normal.
    pub approach_jitter_rad: f64,
    /// Gravity in the object frame for the wrench test.
    pub gravity: Gravity,
}

impl Default for GraspSetParams {
    fn default() -> Self {
        GraspSetParams { count: 200, seed: 0, approach_jitter_rad: 0.0, gravity: Gravity::AlongApproach }
    }
}

impl GraspSetParams {
    /// Checks the count and jitter ranges.
    pub fn validate(&self) -> Result<()> {
        if !(1..=10_000_000).contains(&self.count) {
            return Err(Error::invalid("grasp set count", format!("{} is outside 1..=10000000", self.count)));
        }
        if !(self.approach_jitter_rad.is_finite() && (0.0..=1.0).contains(&self.approach_jitter_rad)) {
            return Err(Error::invalid(
                "grasp set approach jitter",
                format!("{} rad is outside [0, 1]", self.approach_jitter_rad),
            ));
        }
        if let Gravity::Direction(d) = self.gravity {
            if !(d.iter().all(|v| v.is_finite()) && d.norm() > 1e-12) {
                return Err(Error::invalid("grasp set gravity", format!("{d:?} has no direction")));
            }
        }
        Ok(())
    }
}

/// Where a grasp set came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum CacheOutcome {
    /// Read from a valid cache file.
    Loaded,
    /// No cache file: computed and written.
    Computed,
    /// The cache file was unusable (the reason is given): recomputed and rewritten.
    Recomputed(String),
}

/// Suction grasps sampled over one object with their robust qualities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspSet {
    /// Hex SHA-256 of the inputs (the cache key).
    pub key: String,
    /// The cup the qualities were computed with.
    pub cup: SuctionCup,
    /// The sampling parameters.
    pub params: GraspSetParams,
    /// The grasps in the object frame, in sampling order.
    pub grasps: Vec<SuctionGrasp>,
}

impl GraspSet {
    /// The cache key of a set for `model` and `params`.
    pub fn cache_key(model: &SuctionModel, params: &GraspSetParams) -> Result<[u8; 32]> {
        let obj = model.object();
        let mut h = Sha256::new();
        h.update(b"avplug grasp set\0");
        h.update(FORMAT_VERSION.to_le_bytes());
        h.update(MODEL_VERSION.to_le_bytes());
        h.update((obj.mesh.vertices.len() as u64).to_le_bytes());
        for v in &obj.mesh.vertices {
            for c in v.iter() {
                h.update(c.to_le_bytes());
            }
        }
        h.update((obj.mesh.triangles.len() as u64).to_le_bytes());
        for t in &obj.mesh.triangles {
            for i in t {
                h.update(i.to_le_bytes());
            }
        }
        h.update(obj.mass_kg.to_le_bytes());
        for c in obj.center_of_mass.iter() {
            h.update(c.to_le_bytes());
        }
        let json = |e: serde_json::Error| Error::invalid("grasp set parameters", e.to_string());
        h.update(serde_json::to_vec(model.cup()).map_err(json)?);
        h.update(serde_json::to_vec(params).map_err(json)?);
        Ok(h.finalize().into())
    }

    /// Samples `params.count` grasps over the surface (area-weighted points,
    /// approach = inward triangle normal, optionally jittered) and computes
    /// each one's robust quality in parallel. Deterministic for a seed,
    /// whatever the thread count: grasp `i` draws its perturbations from its
    /// own ChaCha stream `i + 1` (stream 0 samples the surface).
    pub fn compute(model: &SuctionModel, params: &GraspSetParams) -> Result<GraspSet> {
        params.validate()?;
        let key = Self::cache_key(model, params)?;
        let axes = sample_surface(model, params)?;
        let grasps = axes
            .par_iter()
            .enumerate()
            .map(|(i, (contact, approach))| {
                let quality = model.quality(contact, approach, params.gravity, &mut grasp_rng(params.seed, i))?;
                Ok(SuctionGrasp { contact: *contact, approach: *approach, quality })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(GraspSet { key: hex(&key), cup: *model.cup(), params: *params, grasps })
    }

    /// Each grasp's Dex-Net seal rate ([`SuctionModel::seal_rate`]) under
    /// `model`, on the same perturbation streams as its quality.
    pub fn seal_rates(&self, model: &SuctionModel) -> Result<Vec<f64>> {
        self.grasps
            .par_iter()
            .enumerate()
            .map(|(i, g)| {
                model.seal_rate(&g.contact, &g.approach, self.params.gravity, &mut grasp_rng(self.params.seed, i))
            })
            .collect()
    }

    /// The cache file of this key in `dir`.
    pub fn cache_path(dir: &Path, key: &[u8; 32]) -> PathBuf {
        dir.join(format!("grasps-{}.bin", hex(key)))
    }

    /// Loads the set from `cache_dir` if a valid file is there; otherwise
    /// computes it and writes the file (creating the directory). Threads of
    /// one process asking for the same key at once wait for the first one:
    /// the set is computed once and the others load it.
    pub fn load_or_compute(
        model: &SuctionModel, params: &GraspSetParams, cache_dir: &Path,
    ) -> Result<(GraspSet, CacheOutcome)> {
        params.validate()?;
        let key = Self::cache_key(model, params)?;
        let path = Self::cache_path(cache_dir, &key);
        let slot = key_lock(&path);
        let _computing = slot.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let outcome = match std::fs::read(&path) {
            Ok(bytes) => match decode(&bytes, &key, params.count) {
                Ok(grasps) => {
                    let set = GraspSet { key: hex(&key), cup: *model.cup(), params: *params, grasps };
                    return Ok((set, CacheOutcome::Loaded));
                }
                Err(reason) => {
                    tracing::warn!("grasp cache {} is unusable ({reason}); recomputing", path.display());
                    CacheOutcome::Recomputed(reason)
                }
            },
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => CacheOutcome::Computed,
            Err(e) => return Err(Error::io(&path, e)),
        };
        let set = Self::compute(model, params)?;
        set.write_cache_file(&path, &key)?;
        Ok((set, outcome))
    }

    /// Writes the set's cache file atomically (temporary file, then rename).
    /// Each writer has its own temporary file, so threads and processes that
    /// compute the same set at once each rename a whole file into place.
    fn write_cache_file(&self, path: &Path, key: &[u8; 32]) -> Result<()> {
        static WRITERS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let dir = path.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let bytes = encode(key, &self.grasps);
        let writer = WRITERS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = path.with_extension(format!("tmp{}-{writer}", std::process::id()));
        let write = || -> std::io::Result<()> {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(&bytes)?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)
        };
        write().map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::io(path, e)
        })
    }

    /// Mean quality over the set.
    pub fn mean_quality(&self) -> f64 {
        if self.grasps.is_empty() {
            return 0.0;
        }
        self.grasps.iter().map(|g| g.quality).sum::<f64>() / self.grasps.len() as f64
    }

    /// Fraction of grasps with quality at least `threshold`.
    pub fn fraction_at_least(&self, threshold: f64) -> f64 {
        if self.grasps.is_empty() {
            return 0.0;
        }
        self.grasps.iter().filter(|g| g.quality >= threshold).count() as f64 / self.grasps.len() as f64
    }

    /// Counts of qualities in `bins` equal bins over [0, 1] (q = 1 in the last).
    pub fn quality_histogram(&self, bins: usize) -> Vec<usize> {
        let bins = bins.max(1);
        let mut h = vec![0; bins];
        for g in &self.grasps {
            h[((g.quality * bins as f64) as usize).min(bins - 1)] += 1;
        }
        h
    }
}

/// The lock of one cache file in this process: held while its set is read or
/// computed, so one key is computed once however many threads want it.
/// Entries are a path and an empty mutex each, one per distinct set.
fn key_lock(path: &Path) -> std::sync::Arc<std::sync::Mutex<()>> {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static LOCKS: OnceLock<Mutex<HashMap<PathBuf, Arc<Mutex<()>>>>> = OnceLock::new();
    let mut locks = LOCKS.get_or_init(Default::default).lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    locks.entry(path.to_path_buf()).or_default().clone()
}

/// Area-weighted surface points with their (jittered) inward normals.
fn sample_surface(model: &SuctionModel, params: &GraspSetParams) -> Result<Vec<(Point3<f64>, Vector3<f64>)>> {
    let mesh = &model.object().mesh;
    let mut cdf = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0;
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        total += 0.5 * (b - a).cross(&(c - a)).norm();
        cdf.push(total);
    }
    if !(total > 0.0 && total.is_finite()) {
        return Err(Error::Mesh { name: "grasp object".into(), problem: "surface area is zero".into() });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    rng.set_stream(0);
    let mut out = Vec::with_capacity(params.count);
    while out.len() < params.count {
        let x = rng.random::<f64>() * total;
        let k = cdf.partition_point(|&c| c <= x).min(cdf.len() - 1);
        let [a, b, c] = mesh.triangles[k].map(|i| mesh.vertices[i as usize]);
        let n = (b - a).cross(&(c - a));
        let Some(n) = Unit::try_new(n, 0.0) else { continue };
        let (mut u, mut v) = (rng.random::<f64>(), rng.random::<f64>());
        if u + v > 1.0 {
            (u, v) = (1.0 - u, 1.0 - v);
        }
        let p = a + (b - a) * u + (c - a) * v;
        let mut approach = -n.into_inner();
        if params.approach_jitter_rad > 0.0 {
            let helper = if approach.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
            let e1 = approach.cross(&helper).normalize();
            let e2 = approach.cross(&e1);
            let phi = rng.random::<f64>() * std::f64::consts::TAU;
            let axis = Unit::new_normalize(e1 * phi.cos() + e2 * phi.sin());
            let angle = rng.sample::<f64, _>(StandardNormal) * params.approach_jitter_rad;
            approach = (UnitQuaternion::from_axis_angle(&axis, angle) * approach).normalize();
        }
        out.push((p, approach));
    }
    Ok(out)
}

/// Grasp `i`'s perturbation stream: ChaCha stream `i + 1` of `seed`
/// (stream 0 samples the surface), whatever thread computes it.
fn grasp_rng(seed: u64, i: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(i as u64 + 1);
    rng
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn encode(key: &[u8; 32], grasps: &[SuctionGrasp]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + grasps.len() * GRASP_LEN + 32);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(key);
    out.extend_from_slice(&(grasps.len() as u64).to_le_bytes());
    for g in grasps {
        for v in g.contact.iter().chain(g.approach.iter()).chain(std::iter::once(&g.quality)) {
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    let digest: [u8; 32] = Sha256::digest(&out).into();
    out.extend_from_slice(&digest);
    out
}

/// Decodes and checks a cache file; the error says why it is unusable.
fn decode(bytes: &[u8], key: &[u8; 32], expected_count: usize) -> std::result::Result<Vec<SuctionGrasp>, String> {
    if bytes.len() < HEADER_LEN + 32 {
        return Err(format!("{} bytes is too short", bytes.len()));
    }
    let (body, digest) = bytes.split_at(bytes.len() - 32);
    if Sha256::digest(body).as_slice() != digest {
        return Err("checksum mismatch".into());
    }
    if &body[..8] != MAGIC {
        return Err("not a grasp cache file".into());
    }
    let version = u32::from_le_bytes(body[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(format!("format version {version}, expected {FORMAT_VERSION}"));
    }
    if &body[12..44] != key {
        return Err("key does not match the inputs".into());
    }
    let count = u64::from_le_bytes(body[44..52].try_into().expect("8 bytes")) as usize;
    if count != expected_count || body.len() != HEADER_LEN + count * GRASP_LEN {
        return Err(format!("holds {count} grasps in {} bytes, expected {expected_count}", body.len()));
    }
    body[HEADER_LEN..]
        .chunks_exact(GRASP_LEN)
        .enumerate()
        .map(|(i, c)| {
            let f = |k: usize| f64::from_le_bytes(c[8 * k..8 * k + 8].try_into().expect("8 bytes"));
            let g = SuctionGrasp {
                contact: Point3::new(f(0), f(1), f(2)),
                approach: Vector3::new(f(3), f(4), f(5)),
                quality: f(6),
            };
            let finite = g.contact.iter().all(|v| v.is_finite());
            if !finite || !((g.approach.norm() - 1.0).abs() < 1e-9) || !(0.0..=1.0).contains(&g.quality) {
                return Err(format!("grasp {i} is malformed: {g:?}"));
            }
            Ok(g)
        })
        .collect()
}

/// `$AVPLUG_CACHE`, else `$XDG_CACHE_HOME/avplug`, else `~/.cache/avplug`, else
/// `./.avplug-cache`; a variable set to the empty string counts as unset (as
/// the XDG base directory specification says of its own).
pub fn default_cache_dir() -> PathBuf {
    let var = |name: &str| std::env::var_os(name).filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(d) = var("AVPLUG_CACHE") {
        return d;
    }
    if let Some(d) = var("XDG_CACHE_HOME") {
        return d.join("avplug");
    }
    if let Some(h) = var("HOME") {
        return h.join(".cache").join("avplug");
    }
    PathBuf::from(".avplug-cache")
}
