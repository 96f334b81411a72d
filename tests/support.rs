//! Fixture builders shared by the integration tests (`mod support;` in
//! tests/tests.rs) and the benches (`#[path = "../tests/support.rs"] mod support;`):
//! repository paths and views, the binary run as a user would (with the
//! test run's own grasp cache), a synthetic
//! depth frame, the box scene of the occupancy-map tests, binary grids,
//! polygons and closed meshes, and the map-insert timing loop of the map
//! benches.
//!
//! Each bench is its own crate and uses only some of these items.
#![allow(dead_code)]

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use avplug::geometry::mesh::TriangleMesh;
use avplug::geometry::View;
use avplug::geometry::{BinaryGrid, Contour, MinkowskiSum, Polygon, PolygonWithHoles, SphericalAngles, ViewSphere};
use avplug::map::{Aabb, InsertOptions, Occupancy, OccupancyMap, RayOutcome, UnknownPolicy};
use avplug::sensor::{look_at, DepthImage, Intrinsics};
use avplug::Error;
use nalgebra::{Point2, Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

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
pub fn avplug_command() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_avplug"));
    command.env("AVPLUG_CACHE", test_cache_dir()).env_remove("RUST_LOG");
    command
}

/// Runs the built `avplug` with `args`, as a user would.
pub fn avplug(args: &[&str]) -> Output {
    avplug_command().args(args).output().expect("run avplug")
}

/// The standard output of a run that must have succeeded (else a panic showing both streams).
pub fn ok(out: &Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    stdout
}

/// The standard error of a run that must have failed (else a panic showing its output).
pub fn fails(out: &Output) -> String {
    assert!(!out.status.success(), "avplug succeeded where it should fail:\n{}", String::from_utf8_lossy(&out.stdout));
    stderr(out)
}

/// The standard error of a run, as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).to_string()
}

// ---------------------------------------------------------------- planning on recordings

/// `avplug render SCENE --view POLAR,AZIMUTH --out OUT`: a frame folder.
pub fn render_frame(scene: &str, view: &str, out: &Path) {
    ok(&avplug(&["render", scene, "--view", view, "--out", out.to_str().unwrap()]));
}

/// `avplug plan RECORDING --json --backends pure` with `extra`, parsed.
pub fn plan_recording_json(recording: &Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["plan", recording.to_str().unwrap(), "--json", "--backends", "pure"];
    args.extend_from_slice(extra);
    serde_json::from_str(&ok(&avplug(&args))).expect("plan JSON")
}

/// Per frame of a plan: target pixels, pixels without depth, the branch.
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
pub const VIEW_RADIUS: f64 = 0.6;

/// Ray parameter of the first hit of `origin + t dir` with the box `[min, max]`, if any.
pub fn ray_box(origin: &Point3<f64>, dir: &Vector3<f64>, min: &Point3<f64>, max: &Point3<f64>) -> Option<f64> {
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

// ---------------------------------------------------------------- occupancy-map box scene

// A sensor at a 2 cm cell centre looks along +x at a box whose near face
// (x = 1.005 m) lies inside the cell layer [1.00, 1.02]; every coordinate is
// kept off cell boundaries so no answer depends on rounding.

/// Map resolution of the box scene (m).
pub const RES: f64 = 0.02;
/// x of the box's near face (m).
pub const FACE_X: f64 = 1.005;

/// The sensor of the box scene, at a cell centre.
pub fn sensor() -> Point3<f64> {
    Point3::new(0.01, 0.01, 0.01)
}

/// The box's corner nearest the sensor.
pub fn box_min() -> Point3<f64> {
    Point3::new(FACE_X, -0.195, -0.195)
}

/// The box's far corner.
pub fn box_max() -> Point3<f64> {
    Point3::new(1.205, 0.215, 0.215)
}

/// Points on the faces of the box `[min, max]` that face `origin`, on a grid
/// of `spacing` (edges included).
pub fn box_faces_seen_from(
    origin: &Point3<f64>, min: &Point3<f64>, max: &Point3<f64>, spacing: f64,
) -> Vec<Point3<f64>> {
    let mut points = Vec::new();
    for axis in 0..3 {
        for (plane, outward) in [(min[axis], -1.0), (max[axis], 1.0)] {
            if (origin[axis] - plane) * outward <= 0.0 {
                continue; // back face
            }
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let nu = ((max[u] - min[u]) / spacing).round() as usize;
            let nv = ((max[v] - min[v]) / spacing).round() as usize;
            for i in 0..=nu {
                for j in 0..=nv {
                    let mut p = Point3::origin();
                    p[axis] = plane;
                    p[u] = min[u] + (max[u] - min[u]) * i as f64 / nu as f64;
                    p[v] = min[v] + (max[v] - min[v]) * j as f64 / nv as f64;
                    points.push(p);
                }
            }
        }
    }
    points
}

/// The box cloud with a lone point beside the box, and the workspace box
/// that excludes that point (in y): `(workspace, lone point, cloud)`.
pub fn box_cloud_with_outlier() -> (Aabb, Point3<f64>, Vec<Point3<f64>>) {
    let workspace = Aabb::new(Point3::new(0.5, -0.3, -0.3), Point3::new(1.3, 0.3, 0.3)).unwrap();
    let lone = Point3::new(FACE_X, 0.605, 0.01);
    let mut cloud = box_cloud();
    cloud.push(lone);
    (workspace, lone, cloud)
}

/// What a box-cloud insert limited to `workspace` must give (see
/// [`box_cloud_with_outlier`]): cells before the workspace and the lone point
/// stay unknown, those inside are carved and hit as usual, and no known cell
/// lies outside the workspace rounded out to cells.
pub fn assert_insert_kept_to(bounded: &dyn OccupancyMap, workspace: &Aabb, lone: Point3<f64>) {
    assert_eq!(bounded.classify(on_axis(0.21)).unwrap(), Occupancy::Unknown);
    assert_eq!(bounded.classify(lone).unwrap(), Occupancy::Unknown);
    for x in [0.51, 0.71, 0.93] {
        assert_eq!(bounded.classify(on_axis(x)).unwrap(), Occupancy::Free, "x = {x}");
    }
    assert_eq!(bounded.classify(on_axis(1.01)).unwrap(), Occupancy::Occupied);
    let everything = Aabb::new(Point3::new(-2.0, -2.0, -2.0), Point3::new(2.0, 2.0, 2.0)).unwrap();
    let inside = |c: &Point3<f64>| (0..3).all(|i| c[i] >= workspace.min[i] - RES && c[i] <= workspace.max[i] + RES);
    let leaves = bounded.leaves_in_box(&everything).unwrap();
    assert!(!leaves.is_empty());
    assert!(leaves.iter().all(|l| inside(&l.center)));
}

/// The box faces the sensor sees (only the near face), on a 5 mm grid.
pub fn box_cloud() -> Vec<Point3<f64>> {
    box_faces_seen_from(&sensor(), &box_min(), &box_max(), 0.005)
}

/// `map`, fresh, with the box cloud inserted from the sensor with `options`.
pub fn with_box_scene<M: OccupancyMap>(mut map: M, options: &InsertOptions) -> M {
    map.insert_point_cloud(&box_cloud(), sensor(), options).unwrap();
    map
}

/// A box-scene map seen from the sensor sideways (+y): the neighbouring cell
/// was never crossed, so it blocks as unknown one cell away, and passing
/// through unknown space the ray is clear.
pub fn assert_sideways_unknown(map: &impl OccupancyMap) {
    match map.cast_ray(sensor(), Vector3::y(), 1.0, UnknownPolicy::Block).unwrap() {
        RayOutcome::Unknown { point, distance } => {
            assert!((distance - RES).abs() < 1e-6, "{distance}");
            assert!((point - Point3::new(0.01, 0.03, 0.01)).norm() < 1e-6, "{point:?}");
        }
        other => panic!("expected unknown, got {other:?}"),
    }
    assert_eq!(map.cast_ray(sensor(), Vector3::y(), 1.0, UnknownPolicy::PassThrough).unwrap(), RayOutcome::Clear);
}

/// An empty map is unknown everywhere: only a ray passing through unknown space is clear.
pub fn assert_empty_is_unknown(empty: &impl OccupancyMap) {
    assert_eq!(empty.cast_ray(sensor(), Vector3::z(), 1.0, UnknownPolicy::PassThrough).unwrap(), RayOutcome::Clear);
    assert!(matches!(
        empty.cast_ray(sensor(), Vector3::z(), 1.0, UnknownPolicy::Block).unwrap(),
        RayOutcome::Unknown { .. }
    ));
}

/// The point at `x` on the sensor's +x axis.
pub fn on_axis(x: f64) -> Point3<f64> {
    Point3::new(x, sensor().y, sensor().z)
}

/// The `what` of an `InvalidInput` error; panics on anything else.
pub fn invalid_what(result: Result<impl std::fmt::Debug, Error>) -> String {
    match result {
        Err(Error::InvalidInput { what, .. }) => what,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

// ---------------------------------------------------------------- binary grids

/// A grid with the cells of the given half-open rectangles `(x0, y0, x1, y1)` set.
pub fn grid_with(width: usize, height: usize, rects: &[(usize, usize, usize, usize)]) -> BinaryGrid {
    let mut g = BinaryGrid::new(width, height);
    for &(x0, y0, x1, y1) in rects {
        for y in y0..y1 {
            for x in x0..x1 {
                g.set(x, y, true);
            }
        }
    }
    g
}

/// A 7x7 block at (2, 2) of a 12x12 grid with its 3x3 centre cleared.
pub fn ring() -> BinaryGrid {
    let mut g = grid_with(12, 12, &[(2, 2, 9, 9)]);
    for y in 4..7 {
        for x in 4..7 {
            g.set(x, y, false);
        }
    }
    g
}

/// A 15x15 grid: a 13x13 block with a 9x9 hole holding a 3x3 island.
pub fn island_in_a_hole() -> BinaryGrid {
    let mut g = grid_with(15, 15, &[(1, 1, 14, 14)]);
    for y in 3..12 {
        for x in 3..12 {
            g.set(x, y, false);
        }
    }
    for y in 6..9 {
        for x in 6..9 {
            g.set(x, y, true);
        }
    }
    g
}

/// The coordinates of the set cells in raster order.
pub fn set_cells(g: &BinaryGrid) -> Vec<(usize, usize)> {
    (0..g.height).flat_map(|y| (0..g.width).map(move |x| (x, y))).filter(|&(x, y)| g.get(x, y)).collect()
}

/// 20 seeded blobs on a 400x400 grid: discs and rectangles, some with holes.
pub fn blobs() -> BinaryGrid {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let mut g = BinaryGrid::new(400, 400);
    for i in 0..20 {
        let (cx, cy) = (rng.random_range(30..370) as i64, rng.random_range(30..370) as i64);
        let r = rng.random_range(8..28) as i64;
        for y in (cy - r).max(0)..(cy + r).min(400) {
            for x in (cx - r).max(0)..(cx + r).min(400) {
                let d2 = (x - cx).pow(2) + (y - cy).pow(2);
                let inside = if i % 2 == 0 { d2 <= r * r } else { true };
                let hole = i % 5 == 0 && d2 <= (r / 3).pow(2);
                if inside && !hole {
                    g.set(x as usize, y as usize, true);
                }
            }
        }
    }
    g
}

// ---------------------------------------------------------------- polygons

/// The polygon through a contour's pixel coordinates.
pub fn pixel_polygon(c: &Contour) -> Polygon {
    Polygon { vertices: c.points.iter().map(|&(x, y)| Point2::new(f64::from(x), f64::from(y))).collect() }
}

/// The axis-aligned square with lower-left corner `(x0, y0)`, counter-clockwise.
pub fn square(x0: f64, y0: f64, side: f64) -> Polygon {
    Polygon::from_xy(&[(x0, y0), (x0 + side, y0), (x0 + side, y0 + side), (x0, y0 + side)])
}

/// The axis-aligned square of side `side` centred at the origin.
pub fn centred_square(side: f64) -> Polygon {
    square(-side / 2.0, -side / 2.0, side)
}

/// A polygon with holes from its parts.
pub fn region(outer: Polygon, holes: Vec<Polygon>) -> PolygonWithHoles {
    PolygonWithHoles { outer, holes }
}

/// A 10x10 plate with a 4x4 cavity at [3,7]^2 that opens to the top edge
/// through a slot 1 wide (x in [4.5, 5.5]).
pub fn slot_plate() -> Polygon {
    Polygon::from_xy(&[
        (0.0, 0.0),
        (10.0, 0.0),
        (10.0, 10.0),
        (5.5, 10.0),
        (5.5, 7.0),
        (7.0, 7.0),
        (7.0, 3.0),
        (3.0, 3.0),
        (3.0, 7.0),
        (4.5, 7.0),
        (4.5, 10.0),
        (0.0, 10.0),
    ])
}

/// `ring` has exactly the vertices `expected`, each coordinate within `tol`,
/// in the same cyclic order from any start.
pub fn assert_same_ring_within(ring: &Polygon, expected: &[(f64, f64)], tol: f64) {
    let n = expected.len();
    assert_eq!(ring.vertices.len(), n, "vertex count of {:?}", ring.vertices);
    let close = |p: &Point2<f64>, q: (f64, f64)| (p.x - q.0).abs() < tol && (p.y - q.1).abs() < tol;
    assert!(
        (0..n).any(|s| (0..n).all(|i| close(&ring.vertices[(s + i) % n], expected[i]))),
        "{:?} is not the ring {expected:?}",
        ring.vertices
    );
}

/// The one polygon with holes that `backend` sums `region` and `convex` to.
pub fn single_sum(backend: &dyn MinkowskiSum, region: &PolygonWithHoles, convex: &Polygon) -> PolygonWithHoles {
    let mut out = backend.minkowski_sum(region, convex).expect("valid input");
    assert_eq!(out.len(), 1, "a polygon with holes sums to one polygon with holes: {out:?}");
    out.pop().unwrap()
}

/// The problem of an `InvalidInput` about `expected_what`; panics on anything else.
pub fn expect_invalid(result: avplug::Result<Vec<PolygonWithHoles>>, expected_what: &str) -> String {
    match result {
        Err(Error::InvalidInput { what, problem }) => {
            assert_eq!(what, expected_what, "problem was: {problem}");
            problem
        }
        other => panic!("expected InvalidInput about {expected_what}, got {other:?}"),
    }
}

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

// ---------------------------------------------------------------- bench helpers

/// Planner-like ray queries over the synthetic frame's table: from just
/// above the worksurface outward over the upper hemisphere (seeded).
pub fn planner_like_rays(seed: u64, count: usize) -> Vec<(Point3<f64>, Vector3<f64>)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let origin = Point3::new(rng.random_range(-0.2..0.2), rng.random_range(-0.2..0.2), 0.015);
            let (polar, azimuth) = (rng.random_range(0.0..85f64.to_radians()), rng.random_range(-1.6..1.6));
            (origin, Vector3::new(polar.sin() * f64::cos(azimuth), polar.sin() * f64::sin(azimuth), polar.cos()))
        })
        .collect()
}

/// Times inserting `points` seen from `eye` into a fresh map from `new_map`,
/// one map per iteration made outside the timed part.
pub fn bench_insert<M: OccupancyMap>(
    b: &mut criterion::Bencher, new_map: impl Fn() -> M, points: &[Point3<f64>], eye: Point3<f64>,
    options: &InsertOptions,
) {
    b.iter_batched(
        new_map,
        |mut map| {
            map.insert_point_cloud(std::hint::black_box(points), eye, options).unwrap();
            map
        },
        criterion::BatchSize::PerIteration,
    )
}

// ---------------------------------------------------------------- the planner benches' scene

/// `scenes/test/hidden.toml` as the planner benches use it: the scene, the
/// default rollout setup (grasp sets cached in the temp dir), the target and
/// its workspace.
pub struct HiddenScene {
    pub sim: avplug::scene::SimScene,
    pub setup: avplug::experiment::runner::RolloutSetup,
    pub target: avplug::planner::TargetKnowledge,
    pub workspace: avplug::planner::Workspace,
}

impl HiddenScene {
    /// The scene, rendered with `backends`' ray casters.
    pub fn load(backends: &avplug::backends::Backends) -> Self {
        use avplug::experiment::runner::{prepare_target, RolloutSetup};
        let sim =
            avplug::scene::SimScene::load(&repo("scenes/test/hidden.toml"), backends.ray_casters.clone()).unwrap();
        let setup = RolloutSetup { cache_dir: Some(test_cache_dir().to_path_buf()), ..RolloutSetup::default() };
        let target = prepare_target(&sim, &setup).unwrap();
        let workspace = avplug::experiment::world::workspace_of(&sim).unwrap();
        HiddenScene { sim, setup, target, workspace }
    }

    /// The view from `(polar, azimuth)` at the worksurface centre, its whole
    /// observation and the oracle's grasps on it.
    pub fn observe(&self, polar: f64, azimuth: f64) -> (View, avplug::sensor::Frame, Vec<avplug::grasp::SuctionGrasp>) {
        use avplug::planner::{ObservationUse, World};
        let view = View::on_sphere(
            &self.workspace.sphere,
            SphericalAngles { polar_deg: polar, azimuth_deg: azimuth },
            Point3::origin(),
        );
        let obstacles = self.sim.obstacle_caster().unwrap();
        let (oracle, tool) = (self.setup.oracle, self.setup.tool);
        let mut world = avplug::experiment::world::SimWorld::new(
            &self.sim,
            obstacles,
            self.target.grasps.clone(),
            oracle,
            tool,
            0.75,
        )
        .unwrap();
        let observation = world.observe(&view, &ObservationUse::EVERYTHING).unwrap();
        let grasps = world.plan_grasps(&view, &observation).unwrap();
        (view, observation, grasps)
    }
}
