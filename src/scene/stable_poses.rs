//! Stable resting poses with quasi-static probabilities (Goldberg et al.
//! 1999; as in trimesh and meshpy), docs/conventions.md §5.
//!
//! On the convex hull, coplanar triangles are merged into faces. Dropped in a
//! uniformly random orientation, the object first touches the table with the
//! face whose cone from the centre of mass contains the downward direction,
//! so each face's chance is the solid angle it subtends from the centre of
//! mass over 4 pi. A face whose centre-of-mass projection falls outside it
//! is unstable: the object topples across the face edge nearest that
//! projection onto the hull face beyond that edge, and the chance moves
//! along until a stable face is reached. Toppling only ever lowers the
//! centre of mass, so the chains end.
//!
//! Faceted round shapes: a faceted cylinder's sides are separate hull faces
//! (they are not coplanar), so each side facet is its own stable pose and
//! the sides together carry the solid angle of the lateral surface. Nothing
//! merges them into a continuum; [`prune_poses`] drops improbable ones.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::convex_hull as convex_hull_2d;
use crate::geometry::{Polygon, TriangleMesh};
use crate::scene::hull::{convex_hull_3d, footprint};
use crate::scene::mesh_io::check_closed;
use crate::{Error, Result};

/// Hull triangles whose normals differ by less than this angle (radians)
/// are one face.
pub const COPLANAR_ANGLE: f64 = 1e-5;

/// One way an object can rest on a horizontal plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StablePose {
    /// Chance of coming to rest this way when dropped in a random orientation.
    pub probability: f64,
    /// Sets the mesh as given (object frame) resting on z = 0, this face
    /// down, its centre of mass above the origin in x and y. Compose a yaw
    /// about world z and an x/y translation on the left to place it.
    pub transform: Isometry3<f64>,
    /// Outward normal of the resting face, object frame (maps to -z).
    pub normal: Vector3<f64>,
    /// The resting face's polygon, object frame, counter-clockwise seen from
    /// outside the object.
    pub face: Vec<Point3<f64>>,
    /// Height of the centre of mass above the table in this pose, m.
    pub com_height: f64,
}

impl StablePose {
    /// The transform as a 4x4 row-major matrix.
    pub fn matrix_rows(&self) -> [[f64; 4]; 4] {
        let m = self.transform.to_homogeneous();
        std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
    }

    /// The object's pose in the world when it rests this way with its centre
    /// of mass above `(x, y)` on the worksurface, turned by `yaw` radians.
    pub fn placement(&self, x: f64, y: f64, yaw: f64) -> Isometry3<f64> {
        let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
        Isometry3::from_parts(Translation3::new(x, y, 0.0), turn) * self.transform
    }

    /// Footprint of `points` (e.g. the object's mesh vertices) in this pose
    /// turned by `yaw` radians about the vertical through the centre of
    /// mass, on z = 0, counter-clockwise.
    pub fn footprint(&self, points: &[Point3<f64>], yaw: f64) -> Result<Polygon> {
        footprint(points, &self.transform, yaw)
    }
}

/// Stable poses of the closed mesh `mesh` with centre of mass
/// `center_of_mass` (object frame), most likely first, probabilities summing
/// to 1. Errors if the mesh is not closed (see
/// [`crate::scene::check_closed`]) or the centre of mass is not strictly
/// inside its convex hull. `name` names the mesh in errors.
pub fn stable_poses(name: &str, mesh: &TriangleMesh, center_of_mass: &Point3<f64>) -> Result<Vec<StablePose>> {
    check_closed(name, mesh)?;
    stable_poses_of_points(name, &mesh.vertices, center_of_mass)
}

/// Stable poses of the convex hull of `points` with the given centre of
/// mass, as [`stable_poses`] without the closedness check (for point sets
/// and hulls).
pub fn stable_poses_of_points(
    name: &str, points: &[Point3<f64>], center_of_mass: &Point3<f64>,
) -> Result<Vec<StablePose>> {
    let err = |problem: String| Error::Mesh { name: name.into(), problem };
    if !center_of_mass.iter().all(|c| c.is_finite()) {
        return Err(Error::invalid("centre of mass", format!("{center_of_mass:?} is not finite")));
    }
    let hull = convex_hull_3d(name, points)?;
    let com = *center_of_mass;
    let (lo, hi) = bounds(&hull.vertices);
    let size = (hi - lo).norm();
    let tolerance = 1e-9 * size;

    // Hull triangles: unit normals, and the check that the COM is inside.
    let normals: Vec<Vector3<f64>> = hull
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| hull.vertices[k as usize]);
            (b - a).cross(&(c - a)).normalize()
        })
        .collect();
    for (t, n) in hull.triangles.iter().zip(&normals) {
        let depth = n.dot(&(hull.vertices[t[0] as usize] - com));
        if !(depth > tolerance) {
            return Err(err(format!(
                "centre of mass ({:.6}, {:.6}, {:.6}) is not inside the convex hull ({:.3e} m beyond a hull face)",
                com.x, com.y, com.z, -depth
            )));
        }
    }

    let faces = merge_coplanar(&hull.vertices, &hull.triangles, &normals, &com);
    let mut faces_of_vertex: HashMap<u32, Vec<usize>> = HashMap::new();
    for (f, face) in faces.iter().enumerate() {
        for &v in &face.vertex_ids {
            faces_of_vertex.entry(v).or_default().push(f);
        }
    }

    // Where each face sends the object: None when it rests there.
    let mut next: Vec<Option<usize>> = Vec::with_capacity(faces.len());
    for (f, face) in faces.iter().enumerate() {
        let p = face.to_plane(&(com - face.normal * face.normal.dot(&(com - face.origin))));
        let ring = &face.polygon;
        let m = ring.len();
        let mut inside = true;
        let mut pivot = (f64::INFINITY, f64::NEG_INFINITY, 0usize);
        for i in 0..m {
            let (a, b) = (ring[i], ring[(i + 1) % m]);
            let edge = b - a;
            // Signed distance of p to the left of a->b (inside is positive).
            let left = (edge.x * (p.y - a.y) - edge.y * (p.x - a.x)) / edge.norm();
            if left <= tolerance {
                inside = false;
            }
            let t = ((p - a).dot(&edge) / edge.norm_squared()).clamp(0.0, 1.0);
            let distance = (p - (a + edge * t)).norm();
            // Nearest edge; at a corner, the edge the projection is farthest beyond.
            let better = distance < pivot.0 - tolerance || (distance <= pivot.0 + tolerance && -left > pivot.1);
            if left < 0.0 && better {
                pivot = (distance, -left, i);
            }
        }
        if inside {
            next.push(None);
            continue;
        }
        let (a, b) = (face.ring_ids[pivot.2], face.ring_ids[(pivot.2 + 1) % m]);
        let landing = faces_of_vertex[&a]
            .iter()
            .copied()
            .find(|&g| g != f && faces[g].vertex_ids.binary_search(&b).is_ok())
            .ok_or_else(|| err(format!("hull face {f} has no neighbour across its edge {a}-{b}")))?;
        next.push(Some(landing));
    }

    // Follow each face to where it comes to rest.
    let height = |f: usize| faces[f].normal.dot(&(faces[f].origin - com));
    let mut rest: Vec<Option<usize>> = vec![None; faces.len()];
    let mut probability = vec![0.0; faces.len()];
    for start in 0..faces.len() {
        let mut chain = vec![start];
        let mut at = start;
        let end = loop {
            if let Some(done) = rest[at] {
                break done;
            }
            match next[at] {
                None => break at,
                Some(g) if chain.contains(&g) => {
                    // A cycle can only come from rounding: rest on its lowest face.
                    let from = chain.iter().position(|&c| c == g).unwrap_or(0);
                    break chain[from..].iter().copied().min_by(|&x, &y| height(x).total_cmp(&height(y))).unwrap_or(g);
                }
                Some(g) => {
                    chain.push(g);
                    at = g;
                }
            }
        };
        for &c in &chain {
            rest[c] = Some(end);
        }
        probability[end] += faces[start].solid_angle;
    }
    let total: f64 = probability.iter().sum();
    if !(total > 0.0) {
        return Err(err("convex hull subtends no solid angle from the centre of mass".into()));
    }

    let mut poses: Vec<StablePose> = probability
        .iter()
        .enumerate()
        .filter(|(_, &p)| p > 0.0)
        .map(|(f, &p)| {
            let face = &faces[f];
            let rotation = UnitQuaternion::rotation_between(&face.normal, &-Vector3::z())
                .unwrap_or_else(|| UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI));
            let turned = rotation * com;
            let lift = face.normal.dot(&face.origin.coords);
            let transform = Isometry3::from_parts(Translation3::new(-turned.x, -turned.y, lift), rotation);
            StablePose {
                probability: p / total,
                transform,
                normal: face.normal,
                face: face.ring_ids.iter().map(|&k| hull.vertices[k as usize]).collect(),
                com_height: height(f),
            }
        })
        .collect();
    poses.sort_by(|a, b| b.probability.total_cmp(&a.probability));
    Ok(poses)
}

/// Keeps the poses with at least `min_probability` (always the most likely
/// one) and rescales their probabilities to sum to 1.
pub fn prune_poses(poses: &[StablePose], min_probability: f64) -> Vec<StablePose> {
    let mut kept: Vec<StablePose> = poses
        .iter()
        .enumerate()
        .filter(|(i, p)| *i == 0 || p.probability >= min_probability)
        .map(|(_, p)| p.clone())
        .collect();
    let total: f64 = kept.iter().map(|p| p.probability).sum();
    if total > 0.0 {
        for p in &mut kept {
            p.probability /= total;
        }
    }
    kept
}

/// Merges poses that are the same up to a yaw as far as the worksurface can
/// tell: equal centre-of-mass height and footprints of equal area and equal
/// principal second moments, each within `tolerance` (relative, e.g. 0.02).
/// The most likely pose of each group stands for it and carries the group's
/// summed probability. For a faceted solid of revolution this folds the
/// dozens of side-facet poses into one "lying" pose, and both caps of a
/// symmetric cylinder into one — what a planner that handles yaw separately
/// (footprints per yaw bin) wants. `points` are the object's mesh vertices.
pub fn merge_similar_poses(poses: &[StablePose], points: &[Point3<f64>], tolerance: f64) -> Result<Vec<StablePose>> {
    if !(tolerance.is_finite() && tolerance >= 0.0) {
        return Err(Error::invalid("pose tolerance", format!("{tolerance} (must be finite and non-negative)")));
    }
    let close = |a: f64, b: f64, floor: f64| (a - b).abs() <= tolerance * a.abs().max(b.abs()).max(floor);
    let mut groups: Vec<(StablePose, [f64; 4])> = Vec::new();
    let (lo, hi) = bounds(points);
    let size = (hi - lo).norm();
    for pose in poses {
        let signature = footprint_signature(&pose.footprint(points, 0.0)?, pose.com_height);
        let floors = [size, size * size, size.powi(4), size.powi(4)];
        match groups.iter_mut().find(|(_, g)| (0..4).all(|i| close(g[i], signature[i], 1e-3 * floors[i]))) {
            Some((kept, _)) => kept.probability += pose.probability,
            None => groups.push((pose.clone(), signature)),
        }
    }
    let mut merged: Vec<StablePose> = groups.into_iter().map(|(p, _)| p).collect();
    merged.sort_by(|a, b| b.probability.total_cmp(&a.probability));
    Ok(merged)
}

/// (COM height, area, larger and smaller principal second moment) of a footprint.
fn footprint_signature(polygon: &Polygon, com_height: f64) -> [f64; 4] {
    let v = &polygon.vertices;
    let n = v.len();
    let (mut area, mut cx, mut cy) = (0.0, 0.0, 0.0);
    let (mut ixx, mut iyy, mut ixy) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (a, b) = (v[i], v[(i + 1) % n]);
        let cross = a.x * b.y - b.x * a.y;
        area += cross;
        cx += (a.x + b.x) * cross;
        cy += (a.y + b.y) * cross;
        ixx += (a.y * a.y + a.y * b.y + b.y * b.y) * cross;
        iyy += (a.x * a.x + a.x * b.x + b.x * b.x) * cross;
        ixy += (a.x * b.y + 2.0 * a.x * a.y + 2.0 * b.x * b.y + b.x * a.y) * cross;
    }
    area /= 2.0;
    let (cx, cy) = (cx / (6.0 * area), cy / (6.0 * area));
    // Second moments about the centroid.
    let ixx = ixx / 12.0 - area * cy * cy;
    let iyy = iyy / 12.0 - area * cx * cx;
    let ixy = ixy / 24.0 - area * cx * cy;
    let mean = (ixx + iyy) / 2.0;
    let spread = (((ixx - iyy) / 2.0).powi(2) + ixy * ixy).sqrt();
    [com_height, area, mean + spread, mean - spread]
}

/// A merged hull face.
struct Face {
    normal: Vector3<f64>,
    /// A point of the face, origin of its plane coordinates.
    origin: Point3<f64>,
    /// In-plane axes: (u, v, normal) is right-handed.
    u: Vector3<f64>,
    v: Vector3<f64>,
    /// Hull vertex ids of the face's triangles.
    vertex_ids: Vec<u32>,
    /// Boundary corners (hull vertex ids), counter-clockwise from outside.
    ring_ids: Vec<u32>,
    /// The boundary in plane coordinates.
    polygon: Vec<Point2<f64>>,
    /// Solid angle subtended from the centre of mass, steradians.
    solid_angle: f64,
}

impl Face {
    fn to_plane(&self, p: &Point3<f64>) -> Point2<f64> {
        let d = p - self.origin;
        Point2::new(d.dot(&self.u), d.dot(&self.v))
    }
}

fn bounds(points: &[Point3<f64>]) -> (Point3<f64>, Point3<f64>) {
    let mesh = TriangleMesh { vertices: points.to_vec(), triangles: Vec::new() };
    mesh.bounds()
}

/// Solid angle of triangle (a, b, c) seen from the origin (Van Oosterom and
/// Strackee 1983).
fn solid_angle(a: Vector3<f64>, b: Vector3<f64>, c: Vector3<f64>) -> f64 {
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let numerator = a.dot(&b.cross(&c));
    let denominator = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
    (2.0 * numerator.atan2(denominator)).abs()
}

fn merge_coplanar(
    vertices: &[Point3<f64>], triangles: &[[u32; 3]], normals: &[Vector3<f64>], com: &Point3<f64>,
) -> Vec<Face> {
    // Union-find over triangles sharing an edge with (nearly) equal normals.
    let mut parent: Vec<usize> = (0..triangles.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut edge_owner: HashMap<(u32, u32), usize> = HashMap::with_capacity(triangles.len() * 3);
    let cos_limit = COPLANAR_ANGLE.cos();
    for (i, t) in triangles.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            if let Some(&j) = edge_owner.get(&(b, a)) {
                if normals[i].dot(&normals[j]) >= cos_limit {
                    let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
                    parent[ri] = rj;
                }
            } else {
                edge_owner.insert((a, b), i);
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for i in 0..triangles.len() {
        let r = root(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    let mut roots: Vec<usize> = groups.keys().copied().collect();
    roots.sort_unstable();
    roots
        .into_iter()
        .map(|r| {
            let members = &groups[&r];
            let mut normal = Vector3::zeros();
            let mut ids: Vec<u32> = Vec::new();
            for &i in members {
                let [a, b, c] = triangles[i].map(|k| vertices[k as usize]);
                normal += (b - a).cross(&(c - a));
                ids.extend_from_slice(&triangles[i]);
            }
            let normal = normal.normalize();
            ids.sort_unstable();
            ids.dedup();
            let origin = vertices[ids[0] as usize];
            let seed = if normal.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
            let u = (seed - normal * seed.dot(&normal)).normalize();
            let v = normal.cross(&u);
            let mut face = Face {
                normal,
                origin,
                u,
                v,
                vertex_ids: Vec::new(),
                ring_ids: Vec::new(),
                polygon: Vec::new(),
                solid_angle: 0.0,
            };
            let planar: Vec<Point2<f64>> = ids.iter().map(|&k| face.to_plane(&vertices[k as usize])).collect();
            // The face is convex: its boundary is the 2-D hull of its vertices.
            match convex_hull_2d(&planar) {
                Ok(ring) => {
                    face.ring_ids =
                        ring.vertices.iter().map(|q| ids[planar.iter().position(|p| p == q).unwrap_or(0)]).collect();
                    face.polygon = ring.vertices;
                }
                Err(_) => {
                    // A sliver too thin for a 2-D hull: keep its triangle as is.
                    let t = triangles[members[0]];
                    face.ring_ids = t.to_vec();
                    face.polygon = t.iter().map(|&k| face.to_plane(&vertices[k as usize])).collect();
                }
            }
            face.vertex_ids = ids;
            face.solid_angle = members
                .iter()
                .map(|&i| {
                    let [a, b, c] = triangles[i].map(|k| vertices[k as usize] - *com);
                    solid_angle(a, b, c)
                })
                .sum();
            face
        })
        .collect()
}
