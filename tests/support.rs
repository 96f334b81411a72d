//! Fixture builders shared by the integration tests (`mod support;` in
//! tests/tests.rs) and the benches (`#[path = "../tests/support.rs"] mod support;`):
//! repository paths and views, the binary run as a user would (with the
//! test run's own grasp cache), a synthetic depth frame, the `what` of an
//! invalid-input error, a binary grid of blobs, closed meshes, and the
//! map-insert timing loop of the map benches.
//!
//! Each bench is its own crate and uses only some of these items (its
//! `mod support;` allows the rest to be unused).

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
#[cfg(feature = "cli")]
use std::process::{Command, Output};

#[cfg(feature = "native")]
use avplug::geometry::look_at;
use avplug::geometry::mesh::TriangleMesh;
use avplug::geometry::View;
use avplug::geometry::{SphericalAngles, ViewSphere};
#[cfg(feature = "native")]
use avplug::sensor::{DepthImage, Intrinsics};
use avplug::Error;
use nalgebra::Point3;
#[cfg(feature = "native")]
use nalgebra::Vector3;

// ---------------------------------------------------------------- files and views

/// A path in the repository (scene files, meshes).
pub fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

/// The path of the test scene `scenes/test/<name>.toml`.
pub fn test_scene(name: &str) -> String {
    format!("{}/scenes/test/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

/// Writes `text` to `path`.
pub fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

/// The view from `(polar, azimuth)` (degrees) on the 0.6 m sphere, looking at the origin.
pub fn view(polar: f64, azimuth: f64) -> View {
    View::on_sphere(
        &ViewSphere::new(0.6).unwrap(),
        SphericalAngles { polar_deg: polar, azimuth_deg: azimuth },
        Point3::origin(),
    )
}

// ---------------------------------------------------------------- the binary

/// The grasp cache of this test run: a fresh directory under cargo's
/// target tmp dir, so no test depends on (or fills) the user's
/// `~/.cache/avplug`, and every run starts from an empty cache.
#[cfg(any(feature = "cli", feature = "native"))]
pub fn test_cache_dir() -> &'static Path {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        tempfile::Builder::new().prefix("grasp-cache-").tempdir_in(env!("CARGO_TARGET_TMPDIR")).expect("test cache dir")
    })
    .path()
}

/// The built `avplug`, set up as the tests run it: the test run's own grasp
/// cache and no log filter. `AVPLUG_EMBREE_CONFIG` passes through, so the
/// whole suite can be run under one Embree kernel set
/// (`AVPLUG_EMBREE_CONFIG=isa=sse4.2 cargo test`).
#[cfg(feature = "cli")]
pub fn avplug_command() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_avplug"));
    command.env("AVPLUG_CACHE", test_cache_dir()).env_remove("RUST_LOG");
    command
}

/// Runs the built `avplug` with `args`, as a user would.
#[cfg(feature = "cli")]
pub fn avplug(args: &[&str]) -> Output {
    avplug_command().args(args).output().expect("run avplug")
}

/// The standard output of a run that must have succeeded (else a panic showing both streams).
#[cfg(feature = "cli")]
pub fn ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    stdout
}

/// The standard error of a run that must have failed (else a panic showing its output).
#[cfg(feature = "cli")]
pub fn fails(out: &Output) -> String {
    assert!(!out.status.success(), "avplug succeeded where it should fail:\n{}", String::from_utf8_lossy(&out.stdout));
    stderr(out)
}

/// The standard error of a run, as text.
#[cfg(feature = "cli")]
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

// ---------------------------------------------------------------- planning on recordings

/// `avplug render SCENE --view POLAR,AZIMUTH --out OUT`: a frame folder.
#[cfg(feature = "cli")]
pub fn render_frame(scene: &str, view: &str, out: &Path) {
    ok(&avplug(&["render", scene, "--view", view, "--out", out.to_str().unwrap()]));
}

/// `avplug plan RECORDING --json --backends pure` with `extra`, parsed.
#[cfg(feature = "cli")]
pub fn plan_recording_json(recording: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["plan", recording.to_str().unwrap(), "--json", "--backends", "pure"];
    args.extend_from_slice(extra);
    serde_json::from_str(&ok(&avplug(&args))).expect("plan JSON")
}

/// Per frame of a plan: target pixels, pixels without depth, the branch.
#[cfg(feature = "cli")]
pub fn frame_outcomes(plan: &serde_json::Value) -> Vec<(u64, u64, String)> {
    plan["records"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            (
                r["target_pixels"].as_u64().unwrap(),
                r["invalid_depth_pixels"].as_u64().unwrap(),
                r["plan"]["reasons"]["branch"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// Asserts that two JSON values agree, numbers to the relative `tol` (the
/// same pose read along different routes differs in the last bits).
#[cfg(feature = "cli")]
pub fn assert_json_close(a: &serde_json::Value, b: &serde_json::Value, tol: f64, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= tol * (1.0 + x.abs()), "{at}: {x} vs {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (k, (u, v)) in x.iter().zip(y).enumerate() {
                assert_json_close(u, v, tol, &format!("{at}[{k}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>(), "{at}");
            for (k, u) in x {
                assert_json_close(u, &y[k], tol, &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}
// ---------------------------------------------------------------- depth frame

/// Radius of the view sphere the synthetic frame is taken from (m).
#[cfg(feature = "native")]
pub const VIEW_RADIUS: f64 = 0.6;

/// Ray parameter of the first hit of `origin + t dir` with the box `[min, max]`, if any.
#[cfg(feature = "native")]
fn ray_box(origin: &Point3<f64>, dir: &Vector3<f64>, min: &Point3<f64>, max: &Point3<f64>) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for i in 0..3 {
        let inv = 1.0 / dir[i];
        let (a, b) = ((min[i] - origin[i]) * inv, (max[i] - origin[i]) * inv);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

/// An analytic 640x480 frame: a camera on the 0.6 m view sphere (polar angle
/// 35 deg) looks at the origin of a 1.2 m x 1.2 m table (z = 0) with three
/// boxes on it; each pixel's depth is the nearest ray hit. Returns the camera
/// position and the frame's world points.
#[cfg(feature = "native")]
pub fn synthetic_frame() -> (Point3<f64>, Vec<Point3<f64>>) {
    let k = Intrinsics::default();
    let polar = 35f64.to_radians();
    let eye = Point3::new(VIEW_RADIUS * polar.sin(), 0.0, VIEW_RADIUS * polar.cos());
    let pose = look_at(&eye, &Point3::origin(), &Vector3::x()).unwrap();
    let table = (Point3::new(-0.6, -0.6, -1.0), Point3::new(0.6, 0.6, 0.0));
    let boxes = [
        (Point3::new(-0.10, -0.05, 0.0), Point3::new(0.00, 0.05, 0.12)),
        (Point3::new(0.04, 0.05, 0.0), Point3::new(0.12, 0.15, 0.08)),
        (Point3::new(-0.05, -0.18, 0.0), Point3::new(0.05, -0.10, 0.20)),
    ];
    let mut depth = vec![DepthImage::NO_RETURN; k.width * k.height];
    for v in 0..k.height {
        for u in 0..k.width {
            // Camera-frame z of the pixel ray is 1, so the ray parameter is the depth.
            let dir = pose.rotation * k.pixel_ray(u as f64, v as f64);
            let hit = std::iter::once(&table)
                .chain(&boxes)
                .filter_map(|(lo, hi)| ray_box(&eye, &dir, lo, hi))
                .fold(f64::INFINITY, f64::min);
            if hit.is_finite() {
                depth[v * k.width + u] = hit as f32;
            }
        }
    }
    let image = DepthImage { width: k.width, height: k.height, depth };
    (eye, image.deproject(&k, &pose, None).unwrap())
}

// ---------------------------------------------------------------- errors

/// The `what` of an `InvalidInput` error; panics on anything else.
pub fn invalid_what(result: Result<impl std::fmt::Debug, Error>) -> String {
    match result {
        Err(Error::InvalidInput { what, .. }) => what,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

// ---------------------------------------------------------------- binary grids

// ---------------------------------------------------------------- meshes

/// The triangle (0, 0, 1), (1, 0, 1), (0, 1, 1): counter-clockwise seen from +z.
pub fn triangle_at_z1() -> TriangleMesh {
    TriangleMesh::new(
        "tri",
        vec![Point3::new(0.0, 0.0, 1.0), Point3::new(1.0, 0.0, 1.0), Point3::new(0.0, 1.0, 1.0)],
        vec![[0, 1, 2]],
    )
    .unwrap()
}

/// An axis-aligned box centred at `c` with half-extents `h`, wound outward.
pub fn cuboid(c: [f64; 3], h: [f64; 3]) -> TriangleMesh {
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = vertices.len() as u32;
            for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                let mut p = c;
                p[axis] += sign * h[axis];
                p[u] += su * h[u];
                p[v] += sv * h[v];
                vertices.push(Point3::from(p));
            }
            // (u, v, axis) is right-handed, so u->v is counter-clockwise seen from +axis.
            if sign > 0.0 {
                triangles.extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
            } else {
                triangles.extend([[base, base + 2, base + 1], [base, base + 3, base + 2]]);
            }
        }
    }
    TriangleMesh::new("cuboid", vertices, triangles).unwrap()
}

/// An axis-aligned box from `lo` to `hi`, wound outward.
pub fn block(lo: [f64; 3], hi: [f64; 3]) -> TriangleMesh {
    let c = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0];
    let h = [(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0, (hi[2] - lo[2]) / 2.0];
    cuboid(c, h)
}

/// A closed surface of revolution about z; `profile` runs from the bottom
/// pole to the top pole as `(radius, z)`, both poles with radius 0.
pub fn revolution(profile: &[(f64, f64)], segments: usize) -> TriangleMesh {
    let rings = &profile[1..profile.len() - 1];
    let mut vertices = vec![Point3::new(0.0, 0.0, profile[0].1)];
    for &(r, z) in rings {
        for j in 0..segments {
            let phi = 2.0 * PI * j as f64 / segments as f64;
            vertices.push(Point3::new(r * phi.cos(), r * phi.sin(), z));
        }
    }
    let top = vertices.len() as u32;
    vertices.push(Point3::new(0.0, 0.0, profile[profile.len() - 1].1));
    let idx = |k: usize, j: usize| (1 + k * segments + j % segments) as u32;
    let mut triangles = Vec::new();
    for j in 0..segments {
        triangles.push([0, idx(0, j + 1), idx(0, j)]);
        for k in 0..rings.len() - 1 {
            triangles.push([idx(k, j), idx(k, j + 1), idx(k + 1, j + 1)]);
            triangles.push([idx(k, j), idx(k + 1, j + 1), idx(k + 1, j)]);
        }
        triangles.push([top, idx(rings.len() - 1, j), idx(rings.len() - 1, j + 1)]);
    }
    TriangleMesh::new("revolution", vertices, triangles).unwrap()
}

/// One `#[test]` per generic case: `fn case()` calling `super::case::<$backend>()`
/// (the known-answer modules instantiate their cases once per backend).
macro_rules! tests_for_backend {
    ($backend:ty: $($case:ident),+ $(,)?) => {
        $(
            #[test]
            fn $case() {
                super::$case::<$backend>();
            }
        )+
    };
}
pub(crate) use tests_for_backend;
