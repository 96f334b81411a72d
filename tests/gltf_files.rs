//! glTF 2.0 meshes (`.gltf` with data: URI or file buffers, binary `.glb`):
//! node transforms, strips and fans, skipped point and line primitives,
//! which scene is read, the CLI, and the errors.

use std::path::Path;

use avplug::geometry::mesh::TriangleMesh;
use avplug::scene::{check_closed, load_mesh_with, LoadedMesh, MeshLoadOptions};
use base64::Engine;
use nalgebra::Point3;
use serde_json::{json, Value};

#[cfg(feature = "cli")]
use crate::support::{avplug, fails, ok};

const FLOAT: u32 = 5126;
const U8: u32 = 5121;
const U16: u32 = 5123;
const POINTS: u32 = 0;
const LINES: u32 = 1;
const TRIANGLES: u32 = 4;
const STRIP: u32 = 5;
const FAN: u32 = 6;

/// A glTF file's binary buffer and the views and accessors into it.
#[derive(Default)]
struct Buffer {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Buffer {
    fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        self.views.push(json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()}));
        self.bin.extend_from_slice(bytes);
        self.views.len() - 1
    }

    /// A float VEC3 accessor (with the min and max glTF requires of positions).
    fn vec3(&mut self, points: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = points.iter().flatten().flat_map(|c| c.to_le_bytes()).collect();
        let view = self.view(&bytes);
        let finite = points.iter().filter(|p| p.iter().all(|c| c.is_finite()));
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for p in finite {
            for i in 0..3 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        self.accessors.push(json!({
            "bufferView": view, "componentType": FLOAT, "count": points.len(), "type": "VEC3", "min": lo, "max": hi
        }));
        self.accessors.len() - 1
    }

    fn indices_u16(&mut self, indices: &[u16]) -> usize {
        let bytes: Vec<u8> = indices.iter().flat_map(|k| k.to_le_bytes()).collect();
        let view = self.view(&bytes);
        self.accessors
            .push(json!({"bufferView": view, "componentType": U16, "count": indices.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }

    fn indices_u8(&mut self, indices: &[u8]) -> usize {
        let view = self.view(indices);
        self.accessors.push(json!({"bufferView": view, "componentType": U8, "count": indices.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }

    /// The document: `rest` (meshes, nodes, scenes, scene) with this buffer
    /// at `uri` (`None`: a GLB's binary chunk).
    fn document(&self, uri: Option<&str>, rest: Value) -> Value {
        let mut buffer = json!({"byteLength": self.bin.len()});
        if let Some(uri) = uri {
            buffer["uri"] = json!(uri);
        }
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "avplug tests"},
            "buffers": [buffer],
            "bufferViews": self.views,
            "accessors": self.accessors,
        });
        for (key, value) in rest.as_object().unwrap() {
            doc[key] = value.clone();
        }
        doc
    }

    /// The document as a `.gltf` whose buffer is a base64 `data:` URI.
    fn gltf_text(&self, rest: Value) -> String {
        let encoded = base64::engine::general_purpose::STANDARD.encode(&self.bin);
        let uri = format!("data:application/octet-stream;base64,{encoded}");
        serde_json::to_string_pretty(&self.document(Some(&uri), rest)).unwrap()
    }

    /// The document as a binary `.glb` (JSON and BIN chunks).
    fn glb(&self, rest: Value) -> Vec<u8> {
        let mut json = serde_json::to_vec(&self.document(None, rest)).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = self.bin.clone();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = Vec::with_capacity(total);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&(total as u32).to_le_bytes());
        out.extend_from_slice(&(json.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        out
    }
}

/// A point of the object frame (Z up) in glTF's (Y up): loading turns it back.
fn gl([x, y, z]: [f32; 3]) -> [f32; 3] {
    [x, z, -y]
}

fn load(path: &Path, strict: bool) -> avplug::Result<LoadedMesh> {
    load_mesh_with(path, &MeshLoadOptions { scale: 1.0, strict })
}

/// Whether every triangle of a convex mesh faces away from its centre.
fn faces_outward(mesh: &TriangleMesh) -> bool {
    let (lo, hi) = mesh.bounds();
    let centre = Point3::from((lo.coords + hi.coords) / 2.0);
    mesh.triangles.iter().all(|t| {
        let [a, b, c] = t.map(|k| mesh.vertices[k as usize]);
        let normal = (b - a).cross(&(c - a));
        normal.dot(&(Point3::from((a.coords + b.coords + c.coords) / 3.0) - centre)) > 0.0
    })
}

fn assert_close(a: Point3<f64>, b: [f64; 3], tol: f64) {
    assert!((a - Point3::from(b)).norm() < tol, "{a} != {b:?}");
}

/// Half a box, open at the top: the square [-A, A]^2 at z = 0 and four walls
/// up to z = C, wound outward (indexed triangle list).
const A: f32 = 0.031_25;
const C: f32 = 0.0625;

fn open_half_box(buffer: &mut Buffer) -> Value {
    let corners = [[-A, -A], [A, -A], [A, A], [-A, A]];
    let bottom = corners.map(|[x, y]| gl([x, y, 0.0]));
    let top = corners.map(|[x, y]| gl([x, y, C]));
    let p = buffer.vec3(&[bottom, top].concat());
    #[rustfmt::skip]
    let i = buffer.indices_u16(&[
        0, 2, 1, 0, 3, 2, // bottom, facing -z
        0, 1, 5, 0, 5, 4, // y = -A
        1, 2, 6, 1, 6, 5, // x = +A
        2, 3, 7, 2, 7, 6, // y = +A
        3, 0, 4, 3, 4, 7, // x = -A
    ]);
    json!({"name": "half box", "primitives": [{"attributes": {"POSITION": p}, "indices": i, "mode": TRIANGLES}]})
}

/// A closed 2A x 2A x 2C box, standing on z = 0 once loaded, as two
/// instances of the open half under one root: the upper half mirrored
/// (scale -1 along glTF's up, so its winding must turn over), the root
/// turned 90 degrees about glTF's up by its matrix and moved to (0.5, 0.25)
/// on the ground. Dyadic sizes keep every vertex exact.
fn two_node_box(buffer: &mut Buffer) -> Value {
    let mesh = open_half_box(buffer);
    let [tx, ty, tz] = gl([0.5, 0.25, 0.0]);
    json!({
        "meshes": [mesh],
        "nodes": [
            {"name": "root", "children": [1, 2],
             "matrix": [0.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, tx, ty, tz, 1.0]},
            {"name": "lower", "mesh": 0},
            {"name": "upper", "mesh": 0, "translation": gl([0.0, 0.0, 2.0 * C]), "scale": [1.0, -1.0, 1.0]}
        ],
        "scenes": [{"nodes": [0]}],
        "scene": 0
    })
}

fn assert_two_node_box(loaded: &LoadedMesh) {
    let mesh = &loaded.mesh;
    assert!(loaded.repairs.is_empty(), "exact seams need no repair: {}", loaded.repairs);
    assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (12, 20));
    let (lo, hi) = mesh.bounds();
    let (a, c) = (A as f64, C as f64);
    assert_close(lo, [0.5 - a, 0.25 - a, 0.0], 1e-12);
    assert_close(hi, [0.5 + a, 0.25 + a, 2.0 * c], 1e-12);
    check_closed("two-node box", mesh).unwrap();
    assert!((mesh.signed_volume() - 4.0 * a * a * 2.0 * c).abs() < 1e-15, "{}", mesh.signed_volume());
    assert!(faces_outward(mesh));
}

#[test]
fn a_box_of_two_transformed_nodes_loads_closed_from_a_data_uri_and_from_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let mut buffer = Buffer::default();
    let scene = two_node_box(&mut buffer);
    let embedded = dir.path().join("box.gltf");
    std::fs::write(&embedded, buffer.gltf_text(scene.clone())).unwrap();
    assert_two_node_box(&load(&embedded, true).unwrap());

    // The same document with its buffer in a file whose name needs percent-encoding.
    std::fs::write(dir.path().join("box data.bin"), &buffer.bin).unwrap();
    let external = dir.path().join("box-external.gltf");
    let doc = buffer.document(Some("box%20data.bin"), scene);
    std::fs::write(&external, serde_json::to_string(&doc).unwrap()).unwrap();
    let loaded = load(&external, true).unwrap();
    assert_two_node_box(&loaded);

    // Scaled as any other format.
    let half = load_mesh_with(&external, &MeshLoadOptions { scale: 0.5, strict: true }).unwrap();
    let ratio = half.mesh.signed_volume() / loaded.mesh.signed_volume();
    assert!((ratio - 0.125).abs() < 1e-12, "{ratio}");
}

/// A 60 x 40 x 100 mm box (x, y, z) drawn as a strip around its walls
/// (indexed u16), a fan on top (indexed u8) and a non-indexed triangle list
/// at the bottom, with a point and a line primitive besides; a second,
/// non-default scene holds a far-away triangle that must not be read.
fn strip_fan_box(buffer: &mut Buffer) -> Value {
    let (x, y, z) = (0.03f32, 0.02f32, 0.1f32);
    let corners = [[-x, -y], [x, -y], [x, y], [-x, y]];
    let mut ring = Vec::new();
    for [cx, cy] in corners {
        ring.push(gl([cx, cy, z]));
        ring.push(gl([cx, cy, 0.0]));
    }
    let walls = buffer.vec3(&ring);
    // Top then bottom vertex of each corner, around and back to the first:
    // each wall is two triangles, wound outward by the strip's alternation.
    let strip = buffer.indices_u16(&[0, 1, 2, 3, 4, 5, 6, 7, 0, 1]);
    let fan = buffer.indices_u8(&[0, 2, 4, 6]);
    let [b0, b1, b2, b3] = corners.map(|[cx, cy]| gl([cx, cy, 0.0]));
    let bottom = buffer.vec3(&[b0, b2, b1, b0, b3, b2]);
    let lines = buffer.indices_u8(&[0, 1, 2, 3]);
    let far = buffer.vec3(&[[5.0, 5.0, 5.0], [6.0, 5.0, 5.0], [5.0, 6.0, 5.0]]);
    json!({
        "meshes": [
            {"name": "box", "primitives": [
                {"attributes": {"POSITION": walls}, "indices": strip, "mode": STRIP},
                {"attributes": {"POSITION": walls}, "indices": fan, "mode": FAN},
                {"attributes": {"POSITION": bottom}},
                {"attributes": {"POSITION": walls}, "mode": POINTS},
                {"attributes": {"POSITION": walls}, "indices": lines, "mode": LINES}
            ]},
            {"name": "elsewhere", "primitives": [{"attributes": {"POSITION": far}}]}
        ],
        "nodes": [{"mesh": 0}, {"mesh": 1}],
        "scenes": [{"nodes": [1]}, {"nodes": [0]}],
        "scene": 1
    })
}

#[test]
fn strips_fans_and_lists_of_a_glb_make_one_closed_box_and_lines_are_told() {
    let dir = tempfile::tempdir().unwrap();
    let mut buffer = Buffer::default();
    let path = dir.path().join("box.glb");
    let scene = strip_fan_box(&mut buffer);
    std::fs::write(&path, buffer.glb(scene)).unwrap();
    let loaded = load(&path, true).expect("strict mode accepts skipped lines and points");
    let mesh = &loaded.mesh;
    assert_eq!(loaded.repairs.skipped_primitives, 2);
    assert!(!loaded.repairs.repaired(), "{}", loaded.repairs);
    assert!(loaded.repairs.to_string().contains("2 point/line primitives skipped"), "{}", loaded.repairs);
    assert_eq!((mesh.vertices.len(), mesh.triangles.len()), (8, 12), "strip 8 + fan 2 + list 2");
    check_closed("strip box", mesh).unwrap();
    let (lo, hi) = mesh.bounds();
    assert_close(lo, [-0.03, -0.02, 0.0], 1e-7);
    assert_close(hi, [0.03, 0.02, 0.1], 1e-7);
    assert!((mesh.signed_volume() / (0.06 * 0.04 * 0.1) - 1.0).abs() < 1e-5);
    assert!(faces_outward(mesh), "strip and fan winding as glTF specifies");
}

#[test]
fn scenes_without_a_default_are_read_once_each_and_files_without_scenes_read_every_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let mut buffer = Buffer::default();
    let mut doc = two_node_box(&mut buffer);
    // Two scenes sharing the root and no default: the root is read once.
    doc["scenes"] = json!([{"nodes": [0]}, {"nodes": [0]}]);
    doc.as_object_mut().unwrap().remove("scene");
    let path = dir.path().join("two-scenes.gltf");
    std::fs::write(&path, buffer.gltf_text(doc.clone())).unwrap();
    assert_two_node_box(&load(&path, true).unwrap());

    // No scenes: the open half, only turned Z-up.
    let obj = doc.as_object_mut().unwrap();
    obj.remove("scenes");
    obj.remove("nodes");
    let path = dir.path().join("library.gltf");
    std::fs::write(&path, buffer.gltf_text(doc)).unwrap();
    let loaded = load(&path, false).unwrap();
    assert_eq!(loaded.mesh.triangles.len(), 10);
    let (lo, hi) = loaded.mesh.bounds();
    assert_close(lo, [-A as f64, -A as f64, 0.0], 1e-12);
    assert_close(hi, [A as f64, A as f64, C as f64], 1e-12);
    assert!(check_closed("open half", &loaded.mesh).is_err());
}

#[cfg(feature = "cli")]
#[test]
fn objects_check_and_stable_poses_take_gltf_and_glb() {
    let dir = tempfile::tempdir().unwrap();
    let mut buffer = Buffer::default();
    let scene = two_node_box(&mut buffer);
    std::fs::write(dir.path().join("box.gltf"), buffer.gltf_text(scene)).unwrap();
    let mut buffer = Buffer::default();
    let glb = dir.path().join("strips.glb");
    let scene = strip_fan_box(&mut buffer);
    std::fs::write(&glb, buffer.glb(scene)).unwrap();
    std::fs::write(dir.path().join("broken.glb"), b"glTF not really").unwrap();
    let d = dir.path().to_str().unwrap();

    let out = avplug(&["objects", "check", d, "--count", "40", "--density", "packaged", "--strict-meshes", "--json"]);
    let rows: Value = serde_json::from_str(&ok(&out)).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 3, "{rows:?}");
    let row = |name: &str| rows.iter().find(|r| r["file"].as_str().unwrap().ends_with(name)).unwrap();
    for name in ["box.gltf", "strips.glb"] {
        let r = row(name);
        assert_eq!((r["loads"].as_bool(), r["watertight"].as_bool()), (Some(true), Some(true)), "{r}");
        assert_eq!(r["mass_solid"], "closed_mesh");
        assert_eq!(r["grasps"], 40);
    }
    assert_eq!(row("strips.glb")["repairs"]["skipped_primitives"], 2);
    let size = row("strips.glb")["size_m"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>();
    assert!((nalgebra::Vector3::from_vec(size) - nalgebra::Vector3::new(0.06, 0.04, 0.1)).norm() < 1e-6);
    let broken = row("broken.glb");
    assert_eq!(broken["loads"], false);
    assert!(broken["error"].as_str().unwrap().contains("not a glTF 2.0 file"), "{broken}");

    let out = avplug(&["stable-poses", glb.to_str().unwrap(), "--strict-meshes"]);
    let poses: Value = serde_json::from_str(&ok(&out)).unwrap();
    let poses = poses.as_array().unwrap();
    assert_eq!(poses.len(), 6, "a box rests on each face");
    let total: f64 = poses.iter().map(|p| p["probability"].as_f64().unwrap()).sum();
    assert!((total - 1.0).abs() < 1e-9);
    // Most likely on a 60 x 100 face: the centre of mass 20 mm up.
    assert!((poses[0]["com_height"].as_f64().unwrap() - 0.02).abs() < 1e-6, "{:?}", poses[0]);
}

#[cfg(feature = "cli")]
#[test]
fn broken_gltf_files_get_clear_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let error = |name: &str, bytes: &[u8]| -> String {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let e = load(&path, false).unwrap_err().to_string();
        assert!(e.contains(name), "{e}");
        e
    };
    let e = error("text.gltf", b"solid box\nendsolid box\n");
    assert!(e.contains("not a glTF 2.0 file"), "{e}");
    let e = error("garbage.glb", &[0u8; 64]);
    assert!(e.contains("not a glTF 2.0 file"), "{e}");

    let mut buffer = Buffer::default();
    let scene = two_node_box(&mut buffer);
    let doc = buffer.document(Some("gone.bin"), scene);
    let e = error("missing-buffer.gltf", serde_json::to_string(&doc).unwrap().as_bytes());
    assert!(e.contains("gone.bin") && e.contains("cannot be read"), "{e}");

    let mut buffer = Buffer::default();
    let normals = buffer.vec3(&[[0.0, 0.0, 1.0]; 3]);
    let doc = json!({"meshes": [{"primitives": [{"attributes": {"NORMAL": normals}}]}],
                     "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0});
    let e = error("no-positions.gltf", buffer.gltf_text(doc).as_bytes());
    assert!(e.contains("meshes[0].primitives[0] has no POSITION attribute"), "{e}");

    let mut buffer = Buffer::default();
    let p = buffer.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, f32::NAN, 0.0]]);
    let doc = json!({"meshes": [{"name": "bad", "primitives": [{"attributes": {"POSITION": p}}]}],
                     "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0});
    let e = error("nan.glb", &buffer.glb(doc));
    assert!(e.contains("mesh 0 'bad' (node 0) primitive 0: position 2 is not finite"), "{e}");

    let mut buffer = Buffer::default();
    let p = buffer.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let doc = json!({"meshes": [{"primitives": [{"attributes": {"POSITION": p}, "mode": POINTS}]}],
                     "nodes": [{"mesh": 0}], "scenes": [{"nodes": [0]}], "scene": 0});
    let e = error("points.gltf", buffer.gltf_text(doc).as_bytes());
    assert!(e.contains("no triangles") && e.contains("1 point or line primitives"), "{e}");

    let mut buffer = Buffer::default();
    let p = buffer.vec3(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    let i = buffer.indices_u8(&[0, 1, 7]);
    let doc = json!({"meshes": [{"primitives": [{"attributes": {"POSITION": p}, "indices": i}]}]});
    let e = error("index.gltf", buffer.gltf_text(doc).as_bytes());
    assert!(e.contains("index 7 is past its 3 vertices"), "{e}");

    // Through the CLI, the file is named too.
    let path = dir.path().join("missing-buffer.gltf");
    let err = fails(&avplug(&["stable-poses", path.to_str().unwrap()]));
    assert!(err.contains("missing-buffer.gltf") && err.contains("gone.bin"), "{err}");
}
