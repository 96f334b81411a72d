//! A pure-Rust ray caster: one bounding-volume hierarchy over the triangles
//! of a set of [`TriangleMesh`]es.
//!
//! Written here rather than taken from a crate: parry3d's ray casts report a
//! normal flipped toward the ray and may reorder triangles, the `bvh` crate is
//! generic over its own shape trait and `f32`-first, and what we need — exact
//! `f64` hits, the winding's normal, stable ids and an early-out occlusion
//! query — is a few hundred lines. The tree is built with a binned surface
//! area heuristic (16 bins per axis, leaves of at most 4 triangles) and rays
//! are tested with Möller–Trumbore in `f64`.
//!
//! Ids follow the [`RayCaster`] contract: the geometry id is the mesh's index in
//! the list given to [`MeshRayCaster::new`], the primitive id the triangle's
//! index within its mesh. The normal is the unit geometric normal of the
//! triangle's winding (`(b - a) x (c - a)`), whichever side the ray came from.
//!
//! Hits on shared edges and vertices are counted for both triangles (the
//! barycentric test is inclusive up to a small tolerance), so a closed mesh
//! has no cracks a ray can slip through.

use nalgebra::{Isometry3, Vector3};
use rayon::prelude::*;

use super::{Ray, RayCaster, RayHit, RenderedFrame};
use crate::sensor::Intrinsics;
use crate::geometry::mesh::TriangleMesh;
use crate::{Error, Result};

/// Barycentric slack that closes cracks between adjacent triangles.
const EDGE_TOLERANCE: f64 = 1e-10;
/// Maximum triangles in a leaf.
const LEAF_SIZE: usize = 4;
/// Deepest node level; deeper subtrees become (larger) leaves, which bounds
/// the traversal stacks (64 entries) for any input.
const MAX_DEPTH: usize = 56;
/// SAH bins per axis.
const BINS: usize = 16;
/// Batches at least this long are traced in parallel.
const PARALLEL_BATCH: usize = 512;

#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Aabb {
    const EMPTY: Aabb = Aabb { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3] };

    fn grow_point(&mut self, p: &[f64; 3]) {
        for k in 0..3 {
            self.lo[k] = self.lo[k].min(p[k]);
            self.hi[k] = self.hi[k].max(p[k]);
        }
    }

    fn grow(&mut self, b: &Aabb) {
        for k in 0..3 {
            self.lo[k] = self.lo[k].min(b.lo[k]);
            self.hi[k] = self.hi[k].max(b.hi[k]);
        }
    }

    fn half_area(&self) -> f64 {
        let d = [self.hi[0] - self.lo[0], self.hi[1] - self.lo[1], self.hi[2] - self.lo[2]];
        if d.iter().any(|&x| x < 0.0) {
            return 0.0;
        }
        d[0] * d[1] + d[1] * d[2] + d[2] * d[0]
    }
}

/// A triangle prepared for Möller–Trumbore.
#[derive(Debug, Clone, Copy)]
struct Tri {
    a: Vector3<f64>,
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    normal: Vector3<f64>,
    geometry_id: u32,
    primitive_id: u32,
}

/// Interior nodes store their right child's index in `index` (the left child
/// follows the node); leaves store their first triangle and `count > 0`.
#[derive(Debug, Clone, Copy)]
struct Node {
    bounds: Aabb,
    index: u32,
    count: u32,
}

/// Ray queries against triangle meshes without native code. Implements
/// [`RayCaster`]; [`MeshRayCaster::intersect_one`] and
/// [`MeshRayCaster::occluded_one`] trace a single ray without allocating.
#[derive(Debug, Clone)]
pub struct MeshRayCaster {
    tris: Vec<Tri>,
    nodes: Vec<Node>,
    mesh_count: usize,
}

/// A ray with precomputed reciprocal direction.
struct Prepared {
    o: [f64; 3],
    inv: [f64; 3],
    origin: Vector3<f64>,
    dir: Vector3<f64>,
}

impl MeshRayCaster {
    /// Its name in reports.
    pub const NAME: &'static str = "bvh";


    /// Builds the hierarchy over `meshes` (each validated; zero-area triangles
    /// are skipped, as no ray can hit them).
    pub fn new(meshes: &[TriangleMesh]) -> Result<Self> {
        let mut tris = Vec::new();
        for (g, mesh) in meshes.iter().enumerate() {
            mesh.validate(&format!("ray caster mesh {g}"))?;
            for (p, t) in mesh.triangles.iter().enumerate() {
                let [a, b, c] = t.map(|i| mesh.vertices[i as usize].coords);
                let (e1, e2) = (b - a, c - a);
                let n = e1.cross(&e2);
                let len = n.norm();
                if !(len > 0.0 && len.is_finite()) {
                    continue;
                }
                tris.push(Tri { a, e1, e2, normal: n / len, geometry_id: g as u32, primitive_id: p as u32 });
            }
        }
        let mut caster = MeshRayCaster { tris, nodes: Vec::new(), mesh_count: meshes.len() };
        caster.build();
        Ok(caster)
    }

    /// Number of meshes (geometry ids are `0..mesh_count()`).
    pub fn mesh_count(&self) -> usize {
        self.mesh_count
    }

    /// Number of triangles in the hierarchy (zero-area ones excluded).
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    fn build(&mut self) {
        if self.tris.is_empty() {
            return;
        }
        let n = self.tris.len();
        let boxes: Vec<Aabb> = self.tris.iter().map(tri_bounds).collect();
        let centroids: Vec<[f64; 3]> = boxes
            .iter()
            .map(|b| [0.5 * (b.lo[0] + b.hi[0]), 0.5 * (b.lo[1] + b.hi[1]), 0.5 * (b.lo[2] + b.hi[2])])
            .collect();
        let mut order: Vec<usize> = (0..n).collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF_SIZE + 1);
        build_node(&mut nodes, &mut order, 0, 0, &boxes, &centroids);
        self.tris = order.iter().map(|&i| self.tris[i]).collect();
        self.nodes = nodes;
    }

    /// First hit of one ray; `None` for a miss or a ray with a zero or
    /// non-finite direction or bounds.
    pub fn intersect_one(&self, ray: &Ray) -> Option<RayHit> {
        let r = prepare(ray)?;
        let (t_near, mut t_far) = (ray.t_near, ray.t_far);
        if !(t_near <= t_far) || self.nodes.is_empty() {
            return None;
        }
        let mut best: Option<usize> = None;
        let mut stack = [0u32; 64];
        let mut top = 0usize;
        let mut node = 0usize;
        slab(&self.nodes[0].bounds, &r, t_near, t_far)?;
        loop {
            let nd = &self.nodes[node];
            if nd.count > 0 {
                let first = nd.index as usize;
                for i in first..first + nd.count as usize {
                    if let Some(t) = hit_triangle(&self.tris[i], &r, t_near, t_far) {
                        t_far = t;
                        best = Some(i);
                    }
                }
            } else {
                let (l, rr) = (node + 1, nd.index as usize);
                let hl = slab(&self.nodes[l].bounds, &r, t_near, t_far);
                let hr = slab(&self.nodes[rr].bounds, &r, t_near, t_far);
                match (hl, hr) {
                    (Some(a), Some(b)) => {
                        let (near, far) = if a <= b { (l, rr) } else { (rr, l) };
                        // Depth is capped at MAX_DEPTH < 64 at build, so this fits.
                        stack[top] = far as u32;
                        top += 1;
                        node = near;
                        continue;
                    }
                    (Some(_), None) => {
                        node = l;
                        continue;
                    }
                    (None, Some(_)) => {
                        node = rr;
                        continue;
                    }
                    (None, None) => {}
                }
            }
            // Pop, skipping nodes that now lie beyond the closest hit.
            loop {
                if top == 0 {
                    return best.map(|i| {
                        let tri = &self.tris[i];
                        RayHit {
                            distance: t_far,
                            geometry_id: tri.geometry_id,
                            primitive_id: tri.primitive_id,
                            normal: tri.normal,
                        }
                    });
                }
                top -= 1;
                let cand = stack[top] as usize;
                if slab(&self.nodes[cand].bounds, &r, t_near, t_far).is_some() {
                    node = cand;
                    break;
                }
            }
        }
    }

    /// Whether one ray's segment meets any triangle (stops at the first).
    /// A ray with a zero or non-finite direction meets nothing.
    pub fn occluded_one(&self, ray: &Ray) -> bool {
        let Some(r) = prepare(ray) else { return false };
        let (t_near, t_far) = (ray.t_near, ray.t_far);
        if !(t_near <= t_far) || self.nodes.is_empty() {
            return false;
        }
        let mut stack = [0u32; 64];
        let mut top = 1usize;
        stack[0] = 0;
        while top > 0 {
            top -= 1;
            let idx = stack[top] as usize;
            let nd = &self.nodes[idx];
            if slab(&nd.bounds, &r, t_near, t_far).is_none() {
                continue;
            }
            if nd.count > 0 {
                let first = nd.index as usize;
                if (first..first + nd.count as usize).any(|i| hit_triangle(&self.tris[i], &r, t_near, t_far).is_some())
                {
                    return true;
                }
            } else {
                stack[top] = nd.index;
                stack[top + 1] = idx as u32 + 1;
                top += 2;
            }
        }
        false
    }
}

fn validate_ray(i: usize, ray: &Ray) -> Result<()> {
    let finite = ray.origin.iter().chain(ray.direction.iter()).all(|v| v.is_finite());
    if !finite || ray.t_near.is_nan() || ray.t_far.is_nan() {
        return Err(Error::invalid("ray", format!("ray {i} has a non-finite origin, direction or bound: {ray:?}")));
    }
    if ray.direction.norm_squared() == 0.0 {
        return Err(Error::invalid("ray direction", format!("ray {i} has a zero direction")));
    }
    Ok(())
}

impl RayCaster for MeshRayCaster {
    fn intersect(&self, rays: &[Ray]) -> Result<Vec<Option<RayHit>>> {
        rays.iter().enumerate().try_for_each(|(i, r)| validate_ray(i, r))?;
        Ok(if rays.len() >= PARALLEL_BATCH {
            rays.par_iter().map(|r| self.intersect_one(r)).collect()
        } else {
            rays.iter().map(|r| self.intersect_one(r)).collect()
        })
    }

    fn occluded(&self, rays: &[Ray]) -> Result<Vec<bool>> {
        rays.iter().enumerate().try_for_each(|(i, r)| validate_ray(i, r))?;
        Ok(if rays.len() >= PARALLEL_BATCH {
            rays.par_iter().map(|r| self.occluded_one(r)).collect()
        } else {
            rays.iter().map(|r| self.occluded_one(r)).collect()
        })
    }

    fn render(&self, intrinsics: &Intrinsics, world_from_camera: &Isometry3<f64>) -> Result<RenderedFrame> {
        super::render_by_rays(self, intrinsics, world_from_camera)
    }
}

fn tri_bounds(t: &Tri) -> Aabb {
    let mut b = Aabb::EMPTY;
    for p in [t.a, t.a + t.e1, t.a + t.e2] {
        b.grow_point(&[p.x, p.y, p.z]);
    }
    b
}

/// Builds the subtree over `order[..]` (triangles `offset..offset + len` of the
/// final order) and returns its node index.
fn build_node(
    nodes: &mut Vec<Node>,
    order: &mut [usize],
    offset: usize,
    depth: usize,
    boxes: &[Aabb],
    cents: &[[f64; 3]],
) -> usize {
    let mut bounds = Aabb::EMPTY;
    let mut cbounds = Aabb::EMPTY;
    for &i in order.iter() {
        bounds.grow(&boxes[i]);
        cbounds.grow_point(&cents[i]);
    }
    // Pad so rays grazing a face of the box are not lost to rounding.
    for k in 0..3 {
        let pad = 1e-9 * (bounds.hi[k] - bounds.lo[k]).abs().max(bounds.hi[k].abs()).max(1e-3);
        bounds.lo[k] -= pad;
        bounds.hi[k] += pad;
    }
    let me = nodes.len();
    nodes.push(Node { bounds, index: offset as u32, count: order.len() as u32 });
    if order.len() <= LEAF_SIZE || depth >= MAX_DEPTH {
        return me;
    }
    let Some(split) = sah_split(order, boxes, cents, &cbounds, &bounds) else {
        return me;
    };
    let (axis, pos) = split;
    let mut mid = partition(order, |&i| cents[i][axis] < pos);
    if mid == 0 || mid == order.len() {
        // All centroids binned to one side (coincident centroids): split by count.
        order.sort_by(|&a, &b| cents[a][axis].total_cmp(&cents[b][axis]));
        mid = order.len() / 2;
    }
    let (left, right) = order.split_at_mut(mid);
    build_node(nodes, left, offset, depth + 1, boxes, cents);
    let r = build_node(nodes, right, offset + mid, depth + 1, boxes, cents);
    nodes[me].index = r as u32;
    nodes[me].count = 0;
    me
}

/// The binned-SAH split `(axis, position)`, or `None` when a leaf is cheaper.
fn sah_split(order: &[usize], boxes: &[Aabb], cents: &[[f64; 3]], cb: &Aabb, nb: &Aabb) -> Option<(usize, f64)> {
    let mut best: Option<(f64, usize, f64)> = None;
    for axis in 0..3 {
        let (lo, hi) = (cb.lo[axis], cb.hi[axis]);
        let extent = hi - lo;
        if !(extent > 0.0) {
            continue;
        }
        let mut bin_box = [Aabb::EMPTY; BINS];
        let mut bin_n = [0usize; BINS];
        let scale = BINS as f64 / extent;
        for &i in order {
            let b = (((cents[i][axis] - lo) * scale) as usize).min(BINS - 1);
            bin_box[b].grow(&boxes[i]);
            bin_n[b] += 1;
        }
        // Sweep from the right to get suffix areas and counts.
        let mut right_area = [0.0; BINS];
        let mut right_n = [0usize; BINS];
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
        for b in (1..BINS).rev() {
            acc.grow(&bin_box[b]);
            cnt += bin_n[b];
            right_area[b] = acc.half_area();
            right_n[b] = cnt;
        }
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
        for b in 0..BINS - 1 {
            acc.grow(&bin_box[b]);
            cnt += bin_n[b];
            if cnt == 0 || right_n[b + 1] == 0 {
                continue;
            }
            let cost = acc.half_area() * cnt as f64 + right_area[b + 1] * right_n[b + 1] as f64;
            if best.map_or(true, |(c, _, _)| cost < c) {
                best = Some((cost, axis, lo + (b + 1) as f64 / scale));
            }
        }
    }
    let (cost, axis, pos) = best?;
    // Leaf cost vs traversal (1) + intersections of the children.
    let leaf_cost = order.len() as f64 * nb.half_area();
    if order.len() <= 2 * LEAF_SIZE && cost >= leaf_cost {
        return None;
    }
    Some((axis, pos))
}

fn partition<F: Fn(&usize) -> bool>(v: &mut [usize], pred: F) -> usize {
    let mut i = 0;
    for j in 0..v.len() {
        if pred(&v[j]) {
            v.swap(i, j);
            i += 1;
        }
    }
    i
}

fn prepare(ray: &Ray) -> Option<Prepared> {
    let d = ray.direction;
    if !(d.norm_squared() > 0.0) || !d.iter().chain(ray.origin.iter()).all(|v| v.is_finite()) {
        return None;
    }
    if ray.t_near.is_nan() || ray.t_far.is_nan() {
        return None;
    }
    Some(Prepared {
        o: [ray.origin.x, ray.origin.y, ray.origin.z],
        inv: [1.0 / d.x, 1.0 / d.y, 1.0 / d.z],
        origin: ray.origin.coords,
        dir: d,
    })
}

/// Entry parameter of the ray into the box within `[t0, t1]`, if any.
///
/// Branch-free. For an axis-parallel ray `inv` is infinite: an origin inside
/// the slab gives `(-inf, inf)`, one outside gives two infinities of one sign
/// and a rejection. An origin exactly on a slab plane gives `0 * inf = NaN`,
/// which `min`/`max` turn into a rejection; that is exact, because every box
/// is padded beyond its triangles, so such a ray cannot touch them.
#[inline(always)]
fn slab(b: &Aabb, r: &Prepared, t0: f64, t1: f64) -> Option<f64> {
    let (mut lo, mut hi) = (t0, t1);
    for k in 0..3 {
        let a = (b.lo[k] - r.o[k]) * r.inv[k];
        let c = (b.hi[k] - r.o[k]) * r.inv[k];
        lo = lo.max(a.min(c));
        hi = hi.min(a.max(c));
    }
    (lo <= hi).then_some(lo)
}

/// Möller–Trumbore: the ray parameter of the hit within `[t0, t1]`.
#[inline]
fn hit_triangle(t: &Tri, r: &Prepared, t0: f64, t1: f64) -> Option<f64> {
    let p = r.dir.cross(&t.e2);
    let det = t.e1.dot(&p);
    if det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    let s = r.origin - t.a;
    let u = s.dot(&p) * inv;
    if !(-EDGE_TOLERANCE..=1.0 + EDGE_TOLERANCE).contains(&u) {
        return None;
    }
    let q = s.cross(&t.e1);
    let v = r.dir.dot(&q) * inv;
    if v < -EDGE_TOLERANCE || u + v > 1.0 + EDGE_TOLERANCE {
        return None;
    }
    let dist = t.e2.dot(&q) * inv;
    (dist >= t0 && dist <= t1).then_some(dist)
}
