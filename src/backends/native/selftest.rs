//! `avplug selftest`: every native bridge on a small problem with a known
//! answer, so a broken library install shows up before an experiment.

use crate::backends::BridgeCheck;
use crate::{Error, Result};

/// Runs every bridge's known-answer check.
pub fn run() -> Vec<BridgeCheck> {
    type Check = fn() -> Result<String>;
    let checks: [(&'static str, Check); 4] =
        [("octomap", check_octomap), ("cgal", check_cgal), ("opencv", check_opencv), ("embree", check_embree)];
    checks.into_iter().map(|(library, check)| BridgeCheck { library, outcome: check() }).collect()
}

fn failure(library: &'static str, message: String) -> Error {
    Error::Native { library, message: format!("selftest: {message}") }
}

macro_rules! ensure {
    ($lib:expr, $cond:expr, $($fmt:tt)+) => {
        if !$cond {
            return Err(failure($lib, format!($($fmt)+)));
        }
    };
}

macro_rules! bail {
    ($lib:expr, $($fmt:tt)+) => {
        return Err(failure($lib, format!($($fmt)+)))
    };
}

/// OctoMap, 1 cm cells: a sensor sees the near face of a box at x = 0.5025 m
/// (a synthetic cloud on a 2.5 mm grid); a ray along +x hits the face within
/// one cell, the space before it is free and behind it unknown.
fn check_octomap() -> Result<String> {
    use super::OcTree;
    use crate::map::{InsertOptions, Occupancy, OccupancyMap, RayOutcome, UnknownPolicy};
    use nalgebra::{Point3, Vector3};
    const RES: f64 = 0.01;
    const FACE_X: f64 = 0.5025;
    let sensor = Point3::new(0.005, 0.005, 0.005);
    let n = 60;
    let cloud: Vec<_> = (0..=n)
        .flat_map(|i| {
            (0..=n).map(move |j| Point3::new(FACE_X, -0.0725 + 0.0025 * i as f64, -0.0725 + 0.0025 * j as f64))
        })
        .collect();
    let mut map = OcTree::new(RES)?;
    map.insert_point_cloud(&cloud, sensor, &InsertOptions::default())?;
    let expected = FACE_X - sensor.x;
    let distance = match map.cast_ray(sensor, Vector3::x(), 1.0, UnknownPolicy::Block)? {
        RayOutcome::Occupied { distance, .. } => distance,
        other => bail!("octomap", "ray into the box: {other:?}, expected a hit at {expected:.4} m"),
    };
    ensure!("octomap", (distance - expected).abs() <= RES, "hit at {distance:.4} m, expected {expected:.4} ± {RES} m");
    let before = map.classify(Point3::new(0.25, sensor.y, sensor.z))?;
    let behind = map.classify(Point3::new(0.75, sensor.y, sensor.z))?;
    ensure!(
        "octomap",
        before == Occupancy::Free && behind == Occupancy::Unknown,
        "labels {before:?} before / {behind:?} behind the face"
    );
    Ok(format!(
        "ray hits a box face at {distance:.4} m (expected {expected:.4} ± {RES}); free before it, unknown behind"
    ))
}

/// CGAL: unit square ⊕ unit square is a square of side 2 (area 4, four
/// vertices, no holes).
fn check_cgal() -> Result<String> {
    use super::CgalMinkowski;
    use crate::geometry::{MinkowskiSum, Polygon, PolygonWithHoles};
    let unit = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    let sum = CgalMinkowski.minkowski_sum(&PolygonWithHoles::without_holes(unit.clone()), &unit)?;
    ensure!("cgal", sum.len() == 1, "{} polygons, expected 1", sum.len());
    let area = sum[0].area();
    ensure!(
        "cgal",
        (area - 4.0).abs() < 1e-12 && sum[0].outer.vertices.len() == 4 && sum[0].holes.is_empty(),
        "area {area}, {} vertices, {} holes",
        sum[0].outer.vertices.len(),
        sum[0].holes.len()
    );
    Ok(format!("unit square ⊕ unit square: area {area} (expected 4), 4 vertices"))
}

/// OpenCV: a drawn ring traces to one outer boundary and one hole inside it,
/// a 5x5 square erodes to 3x3 under a 3x3 kernel, and the hull of a square's
/// corners and centre is the square.
fn check_opencv() -> Result<String> {
    use super::OpenCvContours;
    use crate::geometry::{BinaryGrid, ContourTracer, Kernel};
    use nalgebra::Point2;
    let tracer = OpenCvContours::new();
    let mut ring = BinaryGrid::new(12, 12);
    for y in 2..9 {
        for x in 2..9 {
            let inner = (4..7).contains(&x) && (4..7).contains(&y);
            ring.set(x, y, !inner);
        }
    }
    let contours = tracer.contours(&ring)?;
    let outers: Vec<usize> = (0..contours.len()).filter(|&i| !contours[i].is_hole).collect();
    let holes: Vec<usize> = (0..contours.len()).filter(|&i| contours[i].is_hole).collect();
    ensure!(
        "opencv",
        outers.len() == 1 && holes.len() == 1,
        "ring: {} outer(s), {} hole(s)",
        outers.len(),
        holes.len()
    );
    ensure!(
        "opencv",
        contours[holes[0]].parent == Some(outers[0]),
        "ring: the hole's parent is not the outer boundary"
    );

    let mut square = BinaryGrid::new(9, 9);
    for y in 2..7 {
        for x in 2..7 {
            square.set(x, y, true);
        }
    }
    let eroded = tracer.erode(&square, Kernel::Square(3), 1)?;
    ensure!(
        "opencv",
        eroded.count() == 9 && eroded.get(3, 3) && eroded.get(5, 5),
        "erosion: {} cells, not 3x3",
        eroded.count()
    );

    let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)].map(|(x, y)| Point2::new(x, y));
    let hull = tracer.convex_hull(&corners)?;
    ensure!("opencv", hull.vertices.len() == 4 && (hull.signed_area() - 1.0).abs() < 1e-12, "hull: {hull:?}");
    Ok("ring -> 1 outer + 1 hole, 5x5 eroded -> 3x3, hull of a square".into())
}

/// Embree: a plane 0.75 m in front of the default camera renders to that
/// depth at every pixel, with its id everywhere.
fn check_embree() -> Result<String> {
    use super::EmbreeDevice;
    use crate::geometry::TriangleMesh;
    use crate::render::RayCaster;
    use crate::sensor::Intrinsics;
    use nalgebra::{Isometry3, Point3};
    let distance = 0.75;
    let h = 5.0;
    let plane = TriangleMesh::new(
        "plane",
        vec![
            Point3::new(-h, -h, distance),
            Point3::new(h, -h, distance),
            Point3::new(h, h, distance),
            Point3::new(-h, h, distance),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    )?;
    let device = EmbreeDevice::new()?;
    let mut builder = device.scene_builder()?;
    builder.add_mesh_with_id(7, &plane)?;
    let scene = builder.commit()?;
    let start = std::time::Instant::now();
    let frame = scene.render(&Intrinsics::default(), &Isometry3::identity())?;
    let elapsed = start.elapsed();
    let worst = frame.depth.depth.iter().map(|&d| (f64::from(d) - distance).abs()).fold(0.0, f64::max);
    ensure!("embree", frame.ids.iter().all(|&id| id == 7), "some pixels do not show the plane's id 7");
    ensure!("embree", worst <= 1e-6 * distance, "max depth error {worst:.1e} m");
    Ok(format!(
        "plane at {distance} m, 640x480: max depth error {worst:.1e} m, all ids 7, {:.1} ms",
        elapsed.as_secs_f64() * 1e3
    ))
}
