//! Loading OBJ, STL, PLY and glTF meshes, and the checks that make a mesh usable.
//!
//! [`load_mesh`] reads a file in metres (times a scale), welds vertices that
//! the format splits and repairs what real models get wrong ([`repair_mesh`]:
//! near-duplicate vertices, zero-area and duplicate faces, inconsistent
//! winding), saying what it changed ([`MeshRepairs`]); a strict mode refuses
//! any repair. [`check_surface`] checks a surface (finite vertices, no
//! zero-area triangles); [`check_closed`] whether it bounds a solid: every
//! edge shared by exactly two triangles, used once in each direction, and a
//! positive enclosed volume. Open and non-manifold surfaces are valid
//! objects; [`crate::scene::ObjectModel`] picks the solid for their mass.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::geometry::TriangleMesh;
use crate::{Error, Result};

mod gltf_file;
pub use gltf_file::GLTF_Y_UP_TO_Z_UP;

/// Mesh file formats [`load_mesh`] reads, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ (polygons are triangulated; every object in the file is kept).
    Obj,
    /// STL, ASCII or binary (vertices are welded).
    Stl,
    /// Stanford PLY, ASCII or binary (`vertex` x/y/z and `face` index lists).
    Ply,
    /// glTF 2.0, `.gltf` (JSON with file or `data:` buffers) or binary `.glb`:
    /// the triangles of the scene's meshes in their nodes' world frames.
    Gltf,
}

impl MeshFormat {
    /// The format of `path` from its extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(MeshFormat::Obj),
            Some("stl") => Ok(MeshFormat::Stl),
            Some("ply") => Ok(MeshFormat::Ply),
            Some("gltf" | "glb") => Ok(MeshFormat::Gltf),
            _ => Err(Error::bad_file(path, "unknown mesh format: expected a .obj, .stl, .ply, .gltf or .glb file")),
        }
    }
}

/// Loads a triangle mesh from an OBJ, STL, PLY or glTF file whose coordinates are in
/// metres times `1 / scale` (each vertex is multiplied by `scale`), repaired as
/// [`repair_mesh`] does; repairs are logged as a `tracing` warning. See
/// [`load_mesh_with`] for the report and a strict mode.
pub fn load_mesh(path: impl AsRef<Path>, scale: f64) -> Result<TriangleMesh> {
    Ok(load_mesh_with(path, &MeshLoadOptions { scale, strict: false })?.mesh)
}

/// How [`load_mesh_with`] reads a mesh file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeshLoadOptions {
    /// Multiplies every vertex (e.g. 0.001 for a file in millimetres).
    pub scale: f64,
    /// Refuse the file if it needs any repair (near-duplicate vertices,
    /// degenerate or duplicate faces, inconsistent winding) instead of
    /// repairing it.
    pub strict: bool,
}

impl Default for MeshLoadOptions {
    fn default() -> Self {
        MeshLoadOptions { scale: 1.0, strict: false }
    }
}

/// A mesh as loaded, with what was repaired.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedMesh {
    /// The repaired mesh, metres.
    pub mesh: TriangleMesh,
    /// What [`repair_mesh`] changed.
    pub repairs: MeshRepairs,
}

/// What [`repair_mesh`] changed in a mesh. Merging vertices at bit-identical
/// positions is not a repair: formats such as STL store one copy per triangle.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MeshRepairs {
    /// Vertices merged into another one a rounding distance away (within
    /// [`WELD_TOLERANCE`] of the mesh's size) but not at the same position.
    pub welded_vertices: usize,
    /// Faces dropped for zero area (a repeated vertex after welding, or all
    /// three on a line).
    pub degenerate_faces: usize,
    /// Faces dropped because another face has the same three vertices.
    pub duplicate_faces: usize,
    /// Faces turned over so that neighbours use each shared edge in opposite
    /// directions (and closed shells face outward).
    pub flipped_faces: usize,
    /// Point and line primitives of a glTF file, left out: they are not
    /// surfaces. Not a repair (strict mode accepts them), but told with them.
    #[serde(default)]
    pub skipped_primitives: usize,
}

impl MeshRepairs {
    /// Whether there is nothing to tell: nothing repaired, nothing skipped.
    pub fn is_empty(&self) -> bool {
        *self == MeshRepairs::default()
    }

    /// Whether the surface was changed (what strict mode refuses).
    pub fn repaired(&self) -> bool {
        MeshRepairs { skipped_primitives: 0, ..*self } != MeshRepairs::default()
    }
}

impl std::fmt::Display for MeshRepairs {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut parts = Vec::new();
        let mut say = |n: usize, what: &str| {
            if n > 0 {
                parts.push(format!("{n} {what}"));
            }
        };
        say(self.welded_vertices, "near-duplicate vertices welded");
        say(self.degenerate_faces, "zero-area faces dropped");
        say(self.duplicate_faces, "duplicate faces dropped");
        say(self.flipped_faces, "faces flipped to a consistent winding");
        say(self.skipped_primitives, "point/line primitives skipped");
        if parts.is_empty() {
            f.write_str("none")
        } else {
            f.write_str(&parts.join(", "))
        }
    }
}

/// Vertices closer than this fraction of the mesh's bounding-box diagonal
/// are welded (rounding of coordinates written with 6–7 significant digits).
pub const WELD_TOLERANCE: f64 = 1e-7;

/// Largest bounding-box diagonal a loaded mesh may have, metres: larger is a
/// unit mistake (millimetres read as metres) for an object on a table.
pub const MAX_MESH_SIZE_M: f64 = 100.0;

/// The largest extent, metres, of a plausible tabletop object: the paper's worksurface side.
pub const PLAUSIBLE_OBJECT_MAX_M: f64 = 0.4;
/// The smallest largest extent, metres, of a plausible tabletop object.
pub const PLAUSIBLE_OBJECT_MIN_M: f64 = 0.003;

/// A warning when an object of bounding-box `size` (metres, as read with
/// `scale`) is implausible for a tabletop object — larger than the
/// worksurface or smaller than a few millimetres — naming the `--scale` that
/// would make it plausible (millimetres, centimetres or inches read as
/// metres, or the reverse).
pub fn implausible_size_warning(size: &nalgebra::Vector3<f64>, scale: f64) -> Option<String> {
    let largest = size.amax();
    if (PLAUSIBLE_OBJECT_MIN_M..=PLAUSIBLE_OBJECT_MAX_M).contains(&largest) {
        return None;
    }
    let plausible = |f: f64| (PLAUSIBLE_OBJECT_MIN_M..=PLAUSIBLE_OBJECT_MAX_M).contains(&(largest * f));
    let (what, factors): (&str, &[(f64, &str)]) = if largest > PLAUSIBLE_OBJECT_MAX_M {
        ("larger than the worksurface", &[(0.001, "millimetres"), (0.01, "centimetres"), (0.0254, "inches")])
    } else {
        ("smaller than a few millimetres", &[(1000.0, "kilometres"), (100.0, "hectometres"), (10.0, "decimetres")])
    };
    let fix = factors.iter().find(|(f, _)| plausible(*f)).map_or_else(String::new, |(f, unit)| {
        format!("; if the file is in {unit}, give --scale {} (scale = {} in an object set)", scale * f, scale * f)
    });
    let dims = size.iter().map(|v| format!("{:.1}", v * 1e3)).collect::<Vec<_>>().join(" x ");
    Some(format!("is {dims} mm at scale {scale}, {what} for a tabletop object{fix}"))
}

/// [`load_mesh`] with options, returning the repairs. Refused: unreadable or
/// empty files, indices out of range, non-finite coordinates, a size above
/// [`MAX_MESH_SIZE_M`], no triangle left after the repairs, and in strict
/// mode any repair.
pub fn load_mesh_with(path: impl AsRef<Path>, options: &MeshLoadOptions) -> Result<LoadedMesh> {
    let path = path.as_ref();
    let scale = options.scale;
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::invalid("mesh scale", format!("{scale} (must be finite and positive)")));
    }
    let ((vertices, triangles), skipped_primitives) = match MeshFormat::from_path(path)? {
        MeshFormat::Obj => (read_obj(path)?, 0),
        MeshFormat::Stl => (read_stl(path)?, 0),
        MeshFormat::Ply => (read_ply(path)?, 0),
        MeshFormat::Gltf => gltf_file::read_gltf(path)?,
    };
    let name = path.display().to_string();
    if let Some(i) = vertices.iter().position(|v| !v.iter().all(|c| c.is_finite())) {
        return Err(Error::Mesh {
            name,
            problem: format!("vertex {i} is not finite: {:?}", vertices[i].coords.as_slice()),
        });
    }
    let n = vertices.len();
    if let Some(i) = triangles.iter().position(|t| t.iter().any(|&k| k >= n)) {
        return Err(Error::Mesh {
            name,
            problem: format!("face {i} indexes past the {n} vertices: {:?}", triangles[i]),
        });
    }
    let scaled: Vec<Point3<f64>> = vertices.iter().map(|v| Point3::from(v.coords * scale)).collect();
    let exact = weld(&scaled, &triangles);
    let (lo, hi) = exact.bounds();
    let size = (hi - lo).norm();
    if size > MAX_MESH_SIZE_M {
        return Err(Error::Mesh {
            name,
            problem: format!(
                "is {size:.1} m across (more than {MAX_MESH_SIZE_M} m): wrong units? (--scale 0.001 reads millimetres)"
            ),
        });
    }
    if let Some(warning) = implausible_size_warning(&(hi - lo), scale) {
        // Once per file and scale: scenes load their meshes again and again.
        static WARNED: std::sync::Mutex<Vec<(PathBuf, u64)>> = std::sync::Mutex::new(Vec::new());
        let key = (path.to_path_buf(), scale.to_bits());
        let mut warned = WARNED.lock().unwrap_or_else(|e| e.into_inner());
        if !warned.contains(&key) {
            warned.push(key);
            tracing::warn!("{name}: {warning}");
        }
    }
    let (mesh, mut repairs) = repair_mesh(&name, &exact)?;
    if repairs.repaired() && options.strict {
        return Err(Error::Mesh { name, problem: format!("needs repairs (strict mode): {repairs}") });
    }
    repairs.skipped_primitives = skipped_primitives;
    if !repairs.is_empty() {
        // Reported where it matters (`objects check`, `stable-poses`, the row of an object set).
        tracing::info!("{name}: {}: {repairs}", if repairs.repaired() { "repaired" } else { "loaded" });
    }
    Ok(LoadedMesh { mesh, repairs })
}

/// Repairs a surface as robotics mesh tools do (trimesh's `process` and
/// `fix_normals`): welds vertices within [`WELD_TOLERANCE`] of the size,
/// drops zero-area and duplicate faces, then orients every connected patch
/// consistently (breadth first across edges shared by exactly two faces) and
/// turns closed shells enclosing a negative volume outward. Non-manifold
/// edges and holes are left as they are: they are valid surfaces to render
/// and collide with. Errors when nothing usable is left.
pub fn repair_mesh(name: &str, mesh: &TriangleMesh) -> Result<(TriangleMesh, MeshRepairs)> {
    mesh.validate(name)?;
    let mut repairs = MeshRepairs::default();
    let (lo, hi) = mesh.bounds();
    let size = (hi - lo).norm();
    if size.is_nan() || size <= 0.0 {
        return Err(Error::Mesh { name: name.into(), problem: "all vertices are at one point".into() });
    }
    // Weld on a grid of the tolerance (as trimesh rounds to its merge digits).
    let cell = WELD_TOLERANCE * size;
    let mut index_of: HashMap<[i64; 3], u32> = HashMap::with_capacity(mesh.vertices.len());
    let mut remap = Vec::with_capacity(mesh.vertices.len());
    let mut vertices: Vec<Point3<f64>> = Vec::new();
    for v in &mesh.vertices {
        let key = [v.x, v.y, v.z].map(|c| (c / cell).round() as i64);
        let k = *index_of.entry(key).or_insert_with(|| {
            vertices.push(*v);
            (vertices.len() - 1) as u32
        });
        if vertices[k as usize] != *v {
            repairs.welded_vertices += 1;
        }
        remap.push(k);
    }
    let min_double_area = 1e-12 * size * size;
    let mut seen: HashMap<[u32; 3], ()> = HashMap::with_capacity(mesh.triangles.len());
    let mut triangles: Vec<[u32; 3]> = Vec::with_capacity(mesh.triangles.len());
    for t in &mesh.triangles {
        let t = t.map(|k| remap[k as usize]);
        let [a, b, c] = t.map(|k| vertices[k as usize]);
        let repeated = t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
        if repeated || (b - a).cross(&(c - a)).norm() <= min_double_area {
            repairs.degenerate_faces += 1;
            continue;
        }
        let mut sorted = t;
        sorted.sort_unstable();
        if seen.insert(sorted, ()).is_some() {
            repairs.duplicate_faces += 1;
            continue;
        }
        triangles.push(t);
    }
    if triangles.is_empty() {
        return Err(Error::Mesh {
            name: name.into(),
            problem: format!("no triangle is left after dropping {} zero-area faces", repairs.degenerate_faces),
        });
    }
    let mut repaired = weld(&vertices, &triangles.iter().map(|t| t.map(|k| k as usize)).collect::<Vec<_>>());
    repairs.flipped_faces = orient_consistently(&mut repaired);
    Ok((repaired, repairs))
}

/// Turns faces over so that each connected patch uses every manifold edge
/// once in each direction, then turns closed patches with negative volume
/// inside out; returns how many faces changed (a patch is turned the way
/// that changes fewer of its faces).
fn orient_consistently(mesh: &mut TriangleMesh) -> usize {
    let n = mesh.triangles.len();
    let mut faces_of_edge: HashMap<(u32, u32), Vec<usize>> = HashMap::with_capacity(3 * n);
    for (f, t) in mesh.triangles.iter().enumerate() {
        for i in 0..3 {
            let (a, b) = (t[i], t[(i + 1) % 3]);
            faces_of_edge.entry((a.min(b), a.max(b))).or_default().push(f);
        }
    }
    let uses = |t: &[u32; 3], a: u32, b: u32| (0..3).any(|i| t[i] == a && t[(i + 1) % 3] == b);
    let mut flip = vec![false; n];
    let mut patch = vec![usize::MAX; n];
    let mut patches: Vec<Vec<usize>> = Vec::new();
    for seed in 0..n {
        if patch[seed] != usize::MAX {
            continue;
        }
        let id = patches.len();
        let mut members = vec![seed];
        patch[seed] = id;
        let mut queue = std::collections::VecDeque::from([seed]);
        while let Some(f) = queue.pop_front() {
            let mut t = mesh.triangles[f];
            if flip[f] {
                t.swap(1, 2);
            }
            for i in 0..3 {
                let (a, b) = (t[i], t[(i + 1) % 3]);
                let shared = &faces_of_edge[&(a.min(b), a.max(b))];
                if shared.len() != 2 {
                    continue;
                }
                let g = if shared[0] == f { shared[1] } else { shared[0] };
                if patch[g] != usize::MAX {
                    continue;
                }
                patch[g] = id;
                // A consistent neighbour uses the edge as b -> a.
                flip[g] = uses(&mesh.triangles[g], a, b);
                members.push(g);
                queue.push_back(g);
            }
        }
        patches.push(members);
    }
    let mut changed = 0;
    for members in &patches {
        let mut oriented: Vec<[u32; 3]> = members
            .iter()
            .map(|&f| {
                let mut t = mesh.triangles[f];
                if flip[f] {
                    t.swap(1, 2);
                }
                t
            })
            .collect();
        let flipped = members.iter().filter(|&&f| flip[f]).count();
        // Closed patches face outward; open ones keep the majority's winding.
        let turn = if closed(&oriented) {
            let origin = mesh.vertices[oriented[0][0] as usize];
            let six_volume: f64 = oriented
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|k| mesh.vertices[k as usize] - origin);
                    a.dot(&b.cross(&c))
                })
                .sum();
            six_volume < 0.0
        } else {
            2 * flipped > members.len()
        };
        if turn {
            oriented.iter_mut().for_each(|t| t.swap(1, 2));
        }
        for (&f, t) in members.iter().zip(&oriented) {
            if *t != mesh.triangles[f] {
                changed += 1;
                mesh.triangles[f] = *t;
            }
        }
    }
    changed
}

/// The mesh split into its connected pieces (triangles sharing a vertex are
/// connected), each with its own vertices, in order of first triangle.
pub fn connected_components(mesh: &TriangleMesh) -> Vec<TriangleMesh> {
    let mut parent: Vec<usize> = (0..mesh.vertices.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for t in &mesh.triangles {
        let r0 = root(&mut parent, t[0] as usize);
        for &k in &t[1..] {
            let r = root(&mut parent, k as usize);
            parent[r] = r0;
        }
    }
    let mut piece_of_root: HashMap<usize, usize> = HashMap::new();
    let mut pieces: Vec<Vec<[usize; 3]>> = Vec::new();
    for t in &mesh.triangles {
        let r = root(&mut parent, t[0] as usize);
        let k = *piece_of_root.entry(r).or_insert_with(|| {
            pieces.push(Vec::new());
            pieces.len() - 1
        });
        pieces[k].push(t.map(|i| i as usize));
    }
    pieces.iter().map(|triangles| weld(&mesh.vertices, triangles)).collect()
}

/// Whether every directed edge of `triangles` is matched by its reverse once.
fn closed(triangles: &[[u32; 3]]) -> bool {
    let mut directed: HashMap<(u32, u32), i32> = HashMap::with_capacity(3 * triangles.len());
    for t in triangles {
        for i in 0..3 {
            *directed.entry((t[i], t[(i + 1) % 3])).or_insert(0) += 1;
        }
    }
    directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
}

/// Merges vertices at bit-identical positions and drops the unused ones.
pub fn weld(vertices: &[Point3<f64>], triangles: &[[usize; 3]]) -> TriangleMesh {
    let mut index_of: HashMap<[u64; 3], u32> = HashMap::with_capacity(vertices.len());
    let mut remap = vec![u32::MAX; vertices.len()];
    let mut welded = Vec::new();
    let mut used = vec![false; vertices.len()];
    for t in triangles {
        for &k in t {
            used[k] = true;
        }
    }
    for (i, v) in vertices.iter().enumerate() {
        if !used[i] {
            continue;
        }
        // -0.0 and 0.0 are the same position.
        let key = [v.x, v.y, v.z].map(|c| if c == 0.0 { 0u64 } else { c.to_bits() });
        remap[i] = *index_of.entry(key).or_insert_with(|| {
            welded.push(*v);
            (welded.len() - 1) as u32
        });
    }
    let triangles = triangles.iter().map(|t| t.map(|k| remap[k])).collect();
    TriangleMesh { vertices: welded, triangles }
}

/// Checks a mesh as a surface: non-empty, finite vertices, indices in range,
/// and no degenerate triangle (repeated vertex or zero area). `name` names the
/// mesh (its file or built-in name) in the error.
pub fn check_surface(name: &str, mesh: &TriangleMesh) -> Result<()> {
    mesh.validate(name)?;
    let (lo, hi) = mesh.bounds();
    let size = (hi - lo).norm();
    // NaN fails too.
    if size.is_nan() || size <= 0.0 {
        return Err(Error::Mesh { name: name.into(), problem: "all vertices are at one point".into() });
    }
    // Zero area up to rounding: twice the area below 1e-12 of the squared size.
    let min_double_area = 1e-12 * size * size;
    for (i, t) in mesh.triangles.iter().enumerate() {
        let repeated = t[0] == t[1] || t[1] == t[2] || t[0] == t[2];
        if repeated || 2.0 * mesh.triangle_area(t) <= min_double_area {
            let corner = mesh.vertices[t[0] as usize];
            return Err(Error::Mesh {
                name: name.into(),
                problem: format!(
                    "face {i} {t:?} is degenerate (zero area) near ({:.6}, {:.6}, {:.6})",
                    corner.x, corner.y, corner.z
                ),
            });
        }
    }
    Ok(())
}

/// Checks that a mesh bounds a solid, as mass properties and stable poses
/// need: [`check_surface`], then every edge shared by exactly two triangles
/// (watertight), each using it in the opposite direction (consistent
/// orientation), and a positive enclosed volume (normals point outward).
pub fn check_closed(name: &str, mesh: &TriangleMesh) -> Result<()> {
    check_surface(name, mesh)?;
    let err = |problem: String| Err(Error::Mesh { name: name.into(), problem });
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        for i in 0..3 {
            *directed.entry((t[i], t[(i + 1) % 3])).or_insert(0) += 1;
        }
    }
    let at = |k: u32| {
        let v = mesh.vertices[k as usize];
        format!("({:.6}, {:.6}, {:.6})", v.x, v.y, v.z)
    };
    let mut open = Vec::new();
    let mut flipped = Vec::new();
    let mut crowded = Vec::new();
    for (&(a, b), &forward) in &directed {
        let backward = directed.get(&(b, a)).copied().unwrap_or(0);
        if a > b && backward > 0 {
            continue; // counted from the other direction
        }
        match (forward + backward, forward, backward) {
            (2, 1, 1) => {}
            (1, _, _) => open.push((a, b)),
            (2, _, _) => flipped.push((a, b)),
            _ => crowded.push((a, b, forward + backward)),
        }
    }
    open.sort_unstable();
    flipped.sort_unstable();
    crowded.sort_unstable();
    if let Some(&(a, b)) = open.first() {
        return err(format!(
            "not watertight: {} edges belong to only one face, e.g. the edge {a}-{b} from {} to {}",
            open.len(),
            at(a),
            at(b)
        ));
    }
    if let Some(&(a, b, n)) = crowded.first() {
        return err(format!(
            "not watertight: {} edges are shared by more than two faces, e.g. the edge {a}-{b} at {} by {n}",
            crowded.len(),
            at(a)
        ));
    }
    if let Some(&(a, b)) = flipped.first() {
        return err(format!(
            "inconsistent orientation: {} edges are used twice in the same direction, e.g. the edge {a}-{b} at {}",
            flipped.len(),
            at(a)
        ));
    }
    let volume = mesh.signed_volume();
    if volume.is_nan() || volume <= 0.0 {
        return err(format!(
            "encloses a non-positive volume ({volume:.3e} m^3): the faces are inside out (normals point inward)"
        ));
    }
    Ok(())
}

/// Writes a mesh as a Wavefront OBJ file (vertices in metres).
pub fn write_obj(path: impl AsRef<Path>, mesh: &TriangleMesh) -> Result<()> {
    let path = path.as_ref();
    let io = |e| Error::io(path, e);
    let mut out = std::io::BufWriter::new(File::create(path).map_err(io)?);
    for v in &mesh.vertices {
        writeln!(out, "v {} {} {}", v.x, v.y, v.z).map_err(io)?;
    }
    for t in &mesh.triangles {
        writeln!(out, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).map_err(io)?;
    }
    out.flush().map_err(io)
}

type RawMesh = (Vec<Point3<f64>>, Vec<[usize; 3]>);

fn read_obj(path: &Path) -> Result<RawMesh> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = BufReader::new(file);
    let options = tobj::LoadOptions { triangulate: true, single_index: false, ..Default::default() };
    // Materials are irrelevant to geometry: a missing .mtl must not fail the load.
    let (models, _materials) = tobj::load_obj_buf(&mut reader, &options, |_| Err(tobj::LoadError::OpenFileFailed))
        .map_err(|e| Error::bad_file(path, format!("cannot parse OBJ: {e}")))?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for model in &models {
        let offset = vertices.len();
        let m = &model.mesh;
        vertices.extend(m.positions.chunks_exact(3).map(|p| Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)));
        let n = m.positions.len() / 3;
        for (f, t) in m.indices.chunks_exact(3).enumerate() {
            if let Some(&k) = t.iter().find(|&&k| k as usize >= n) {
                return Err(Error::bad_file(path, format!("object '{}' face {f} uses vertex {k} of {n}", model.name)));
            }
            triangles.push([t[0] as usize + offset, t[1] as usize + offset, t[2] as usize + offset]);
        }
    }
    with_faces(path, "OBJ file has no faces", vertices, triangles)
}

/// The mesh read from `path`, or `empty` as its error when it has no triangle.
fn with_faces(path: &Path, empty: &str, vertices: Vec<Point3<f64>>, triangles: Vec<[usize; 3]>) -> Result<RawMesh> {
    if triangles.is_empty() {
        return Err(Error::bad_file(path, empty));
    }
    Ok((vertices, triangles))
}

fn read_stl(path: &Path) -> Result<RawMesh> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = BufReader::new(file);
    let stl = stl_io::read_stl(&mut reader).map_err(|e| Error::bad_file(path, format!("cannot parse STL: {e}")))?;
    let vertices = stl.vertices.iter().map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64)).collect();
    let triangles: Vec<[usize; 3]> = stl.faces.iter().map(|f| f.vertices).collect();
    with_faces(path, "STL file has no facets", vertices, triangles)
}

fn read_ply(path: &Path) -> Result<RawMesh> {
    use ply_rs::ply::Property;
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = BufReader::new(file);
    let parser = ply_rs::parser::Parser::<ply_rs::ply::DefaultElement>::new();
    let ply = parser.read_ply(&mut reader).map_err(|e| Error::bad_file(path, format!("cannot parse PLY: {e}")))?;
    let scalar = |p: Option<&Property>| -> Option<f64> {
        Some(match p? {
            Property::Float(v) => *v as f64,
            Property::Double(v) => *v,
            Property::Char(v) => *v as f64,
            Property::UChar(v) => *v as f64,
            Property::Short(v) => *v as f64,
            Property::UShort(v) => *v as f64,
            Property::Int(v) => *v as f64,
            Property::UInt(v) => *v as f64,
            _ => return None,
        })
    };
    let vertex_elements =
        ply.payload.get("vertex").ok_or_else(|| Error::bad_file(path, "PLY file has no 'vertex' element"))?;
    let mut vertices = Vec::with_capacity(vertex_elements.len());
    for (i, v) in vertex_elements.iter().enumerate() {
        match (scalar(v.get("x")), scalar(v.get("y")), scalar(v.get("z"))) {
            (Some(x), Some(y), Some(z)) => vertices.push(Point3::new(x, y, z)),
            _ => return Err(Error::bad_file(path, format!("PLY vertex {i} lacks numeric x, y, z properties"))),
        }
    }
    let faces = ply.payload.get("face").ok_or_else(|| Error::bad_file(path, "PLY file has no 'face' element"))?;
    let mut triangles = Vec::with_capacity(faces.len());
    for (f, face) in faces.iter().enumerate() {
        let list = face.get("vertex_indices").or_else(|| face.get("vertex_index"));
        let indices: Vec<i64> = match list {
            Some(Property::ListChar(l)) => l.iter().map(|&k| k as i64).collect(),
            Some(Property::ListUChar(l)) => l.iter().map(|&k| k as i64).collect(),
            Some(Property::ListShort(l)) => l.iter().map(|&k| k as i64).collect(),
            Some(Property::ListUShort(l)) => l.iter().map(|&k| k as i64).collect(),
            Some(Property::ListInt(l)) => l.iter().map(|&k| k as i64).collect(),
            Some(Property::ListUInt(l)) => l.iter().map(|&k| k as i64).collect(),
            _ => return Err(Error::bad_file(path, format!("PLY face {f} lacks an integer 'vertex_indices' list"))),
        };
        if indices.len() < 3 {
            return Err(Error::bad_file(
                path,
                format!("PLY face {f} has {} vertices (needs 3 or more)", indices.len()),
            ));
        }
        if let Some(&k) = indices.iter().find(|&&k| k < 0 || k as usize >= vertices.len()) {
            return Err(Error::bad_file(path, format!("PLY face {f} uses vertex {k} of {}", vertices.len())));
        }
        // Faces are convex polygons in PLY files in practice: fan-triangulate.
        for j in 1..indices.len() - 1 {
            triangles.push([indices[0] as usize, indices[j] as usize, indices[j + 1] as usize]);
        }
    }
    with_faces(path, "PLY file has no faces", vertices, triangles)
}
