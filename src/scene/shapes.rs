//! Closed-shell builders: surfaces of revolution, swept tubes, prisms, boxes.
//!
//! Every builder returns a watertight mesh with outward (counter-clockwise)
//! triangles. Sizes are in metres; nothing here validates beyond the
//! preconditions each function names.

use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};

use crate::geometry::TriangleMesh;
use crate::{Error, Result};

/// Flips every triangle when the enclosed volume came out negative, so the
/// builders need not track handedness case by case.
fn orient_outward(mut mesh: TriangleMesh) -> TriangleMesh {
    if mesh.signed_volume() < 0.0 {
        for t in &mut mesh.triangles {
            t.swap(1, 2);
        }
    }
    mesh
}

/// A surface of revolution about the z axis.
///
/// `profile` lists `(radius, z)` from the bottom pole to the top pole: the
/// first and last points must have radius 0 and every point between a
/// positive radius. `radial(r, z, theta)` may displace the radius of each
/// ring vertex (threads, ridges); pass `|r, _, _| r` for a plain solid.
pub fn revolve(profile: &[(f64, f64)], segments: usize, radial: impl Fn(f64, f64, f64) -> f64) -> Result<TriangleMesh> {
    let n = profile.len();
    if n < 3 || segments < 3 {
        return Err(Error::invalid("profile", "needs 3 or more points and 3 or more segments"));
    }
    if profile[0].0 != 0.0 || profile[n - 1].0 != 0.0 || profile[1..n - 1].iter().any(|p| !(p.0 > 0.0)) {
        return Err(Error::invalid("profile", "must start and end on the axis with positive radii between"));
    }
    let rings = n - 2;
    let mut vertices = Vec::with_capacity(rings * segments + 2);
    vertices.push(Point3::new(0.0, 0.0, profile[0].1));
    for &(r, z) in &profile[1..n - 1] {
        for j in 0..segments {
            let theta = std::f64::consts::TAU * j as f64 / segments as f64;
            let rr = radial(r, z, theta);
            vertices.push(Point3::new(rr * theta.cos(), rr * theta.sin(), z));
        }
    }
    vertices.push(Point3::new(0.0, 0.0, profile[n - 1].1));
    let top = (vertices.len() - 1) as u32;
    let at = |ring: usize, j: usize| (1 + ring * segments + j % segments) as u32;
    let triangles = capped_rings(rings, segments, 0, top, at);
    Ok(orient_outward(TriangleMesh { vertices, triangles }))
}

/// A tube of circular cross-section `radius` (`sides` vertices a ring) along
/// the polyline `path`, closed by flat caps perpendicular to the first and
/// last segments. Frames are carried along by parallel transport, so the
/// tube does not twist. The caller keeps the bend radius above `radius`.
pub fn sweep_tube(path: &[Point3<f64>], radius: f64, sides: usize) -> Result<TriangleMesh> {
    if path.len() < 2 || sides < 3 || !(radius > 0.0) {
        return Err(Error::invalid("tube", "needs 2 or more path points, 3 or more sides and a positive radius"));
    }
    let tangents: Vec<Vector3<f64>> = (0..path.len())
        .map(|i| {
            let (a, b) = (path[i.saturating_sub(1)], path[(i + 1).min(path.len() - 1)]);
            (b - a).normalize()
        })
        .collect();
    if tangents.iter().any(|t| !t.iter().all(|c| c.is_finite())) {
        return Err(Error::invalid("tube", "path has repeated points"));
    }
    let seed = if tangents[0].x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
    let mut normal = (seed - tangents[0] * seed.dot(&tangents[0])).normalize();
    let mut vertices = Vec::with_capacity(path.len() * sides + 2);
    for (i, p) in path.iter().enumerate() {
        if i > 0 {
            if let Some(q) = UnitQuaternion::rotation_between(&tangents[i - 1], &tangents[i]) {
                normal = q * normal;
            }
            normal = (normal - tangents[i] * normal.dot(&tangents[i])).normalize();
        }
        let binormal = tangents[i].cross(&normal);
        for j in 0..sides {
            let phi = std::f64::consts::TAU * j as f64 / sides as f64;
            vertices.push(p + radius * (phi.cos() * normal + phi.sin() * binormal));
        }
    }
    let rings = path.len();
    vertices.push(path[0]);
    vertices.push(path[rings - 1]);
    let (start, end) = ((rings * sides) as u32, (rings * sides + 1) as u32);
    let at = |ring: usize, j: usize| (ring * sides + j % sides) as u32;
    let triangles = capped_rings(rings, sides, start, end, at);
    Ok(orient_outward(TriangleMesh { vertices, triangles }))
}

/// The triangles of `rings` rings of `per_ring` vertices each (vertex `j`
/// of ring `i` at `at(i, j)`, `j` taken modulo `per_ring`): quads between
/// neighbouring rings, and fans to the cap vertices `first` and `last`.
fn capped_rings(
    rings: usize, per_ring: usize, first: u32, last: u32, at: impl Fn(usize, usize) -> u32,
) -> Vec<[u32; 3]> {
    let mut triangles = Vec::with_capacity(2 * per_ring * rings);
    for j in 0..per_ring {
        triangles.push([first, at(0, j + 1), at(0, j)]);
        triangles.push([last, at(rings - 1, j), at(rings - 1, j + 1)]);
    }
    for i in 0..rings - 1 {
        for j in 0..per_ring {
            let (a, b, c, d) = (at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j));
            triangles.push([a, b, c]);
            triangles.push([a, c, d]);
        }
    }
    triangles
}

/// A prism: the convex polygon `outline` given as `(x, z)` pairs in the x-z
/// plane, extruded along y from `y0` to `y1`.
pub fn prism_xz(outline: &[(f64, f64)], y0: f64, y1: f64) -> Result<TriangleMesh> {
    let n = outline.len();
    if n < 3 || !(y1 > y0) {
        return Err(Error::invalid("prism", "needs a polygon of 3 or more points and y1 > y0"));
    }
    let turn = |i: usize| {
        let (a, b, c) = (outline[i], outline[(i + 1) % n], outline[(i + 2) % n]);
        (b.0 - a.0) * (c.1 - b.1) - (b.1 - a.1) * (c.0 - b.0)
    };
    let first = turn(0).signum();
    if (0..n).any(|i| turn(i) * first <= 0.0) {
        return Err(Error::invalid("prism", "outline must be strictly convex"));
    }
    let mut vertices: Vec<Point3<f64>> = outline.iter().map(|&(x, z)| Point3::new(x, y0, z)).collect();
    vertices.extend(outline.iter().map(|&(x, z)| Point3::new(x, y1, z)));
    let n32 = n as u32;
    let mut triangles = Vec::with_capacity(4 * n);
    for i in 1..n32 - 1 {
        triangles.push([0, i + 1, i]);
        triangles.push([n32, n32 + i, n32 + i + 1]);
    }
    for i in 0..n32 {
        let j = (i + 1) % n32;
        triangles.push([i, j, n32 + j]);
        triangles.push([i, n32 + j, n32 + i]);
    }
    Ok(orient_outward(TriangleMesh { vertices, triangles }))
}

/// An axis-aligned box between the corners `lo` and `hi`.
pub fn cuboid(lo: Point3<f64>, hi: Point3<f64>) -> Result<TriangleMesh> {
    if !(hi.x > lo.x && hi.y > lo.y && hi.z > lo.z) {
        return Err(Error::invalid("box", format!("corners {lo:?} and {hi:?} do not span a solid")));
    }
    prism_xz(&[(lo.x, lo.z), (hi.x, lo.z), (hi.x, hi.z), (lo.x, hi.z)], lo.y, hi.y)
}

/// A UV sphere of `radius` about `center` (`segments` around, `segments / 2` rings).
pub fn uv_sphere(center: Point3<f64>, radius: f64, segments: usize) -> Result<TriangleMesh> {
    let rings = (segments / 2).max(2);
    let profile: Vec<(f64, f64)> = (0..=rings)
        .map(|i| {
            let a = std::f64::consts::PI * i as f64 / rings as f64;
            if i == 0 || i == rings {
                (0.0, -radius * a.cos())
            } else {
                (radius * a.sin(), -radius * a.cos())
            }
        })
        .collect();
    let mesh = revolve(&profile, segments, |r, _, _| r)?;
    Ok(mesh.transformed(&nalgebra::Isometry3::translation(center.x, center.y, center.z)))
}

/// Rotation taking the z axis onto `axis` (for revolved parts on other axes).
pub fn z_onto(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::z(), axis)
        .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Unit::new_normalize(Vector3::x()), std::f64::consts::PI))
}
