//! Loading OBJ, STL and PLY meshes, and the checks that make a mesh usable.
//!
//! [`load_mesh`] reads a file in metres (times a scale), welds vertices that
//! the format splits, and checks the surface ([`check_surface`]: finite
//! vertices, no zero-area triangles). Mass properties and stable poses need
//! more, [`check_closed`]: every edge shared by exactly two triangles, used
//! once in each direction, and a positive enclosed volume.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Write};
use std::path::Path;

use nalgebra::Point3;

use crate::geometry::TriangleMesh;
use crate::{Error, Result};

/// Mesh file formats [`load_mesh`] reads, chosen by file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ (polygons are triangulated; every object in the file is kept).
    Obj,
    /// STL, ASCII or binary (vertices are welded).
    Stl,
    /// Stanford PLY, ASCII or binary (`vertex` x/y/z and `face` index lists).
    Ply,
}

impl MeshFormat {
    /// The format of `path` from its extension (case-insensitive).
    pub fn from_path(path: &Path) -> Result<Self> {
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("obj") => Ok(MeshFormat::Obj),
            Some("stl") => Ok(MeshFormat::Stl),
            Some("ply") => Ok(MeshFormat::Ply),
            _ => Err(Error::bad_file(path, "unknown mesh format: expected a .obj, .stl or .ply file")),
        }
    }
}

/// Loads a triangle mesh from an OBJ, STL or PLY file whose coordinates are in
/// metres times `1 / scale` (each vertex is multiplied by `scale`).
///
/// Vertices at bit-identical positions are welded into one, so formats that
/// repeat a vertex per triangle (STL) come out indexed. The surface is then
/// checked with [`check_surface`]; errors name the file and the defect.
pub fn load_mesh(path: impl AsRef<Path>, scale: f64) -> Result<TriangleMesh> {
    let path = path.as_ref();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::invalid("mesh scale", format!("{scale} (must be finite and positive)")));
    }
    let (vertices, triangles) = match MeshFormat::from_path(path)? {
        MeshFormat::Obj => read_obj(path)?,
        MeshFormat::Stl => read_stl(path)?,
        MeshFormat::Ply => read_ply(path)?,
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
    let mesh = weld(&scaled, &triangles);
    check_surface(&name, &mesh)?;
    Ok(mesh)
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
    if !(size > 0.0) {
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
    if !(volume > 0.0) {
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
