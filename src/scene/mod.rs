//! The object world: meshes from files, the built-in objects of the paper's
//! scenes, mass properties, stable poses and footprints (paper §V-B, docs/conventions.md §5–6).
//!
//! ```no_run
//! use avplug::scene::BuiltinObject;
//! let bulb = BuiltinObject::Lightbulb.model()?;
//! let poses = bulb.stable_poses()?;
//! let footprint = poses[0].footprint(&bulb.mesh.vertices, 0.3)?;
//! println!("{} kg, {} poses, footprint {:.1} cm^2", bulb.mass.mass, poses.len(), footprint.area() * 1e4);
//! # Ok::<(), avplug::Error>(())
//! ```

pub mod check;
pub mod environment;
pub mod file;
pub mod hull;
pub mod mass;
pub mod mesh_io;
pub mod objects;
pub mod sampler;
pub mod shapes;
pub mod stable_poses;
pub mod world;

pub use crate::render::{object_id, ENVIRONMENT_ID};
pub use environment::{Environment, EnvironmentKind};
pub use file::{ObjectEntry, PoseEntry, SceneFile};
pub use hull::{convex_hull_3d, footprint, ConvexHull3};
pub use mass::{MassProperties, MassSolid};
pub use mesh_io::{
    check_closed, check_surface, connected_components, load_mesh, load_mesh_with, repair_mesh, weld, write_obj,
    LoadedMesh, MeshFormat, MeshLoadOptions, MeshRepairs, GLTF_Y_UP_TO_Z_UP,
};
pub use objects::{BuiltinObject, ObjectModel, ObjectPart, PreparedObject, DEFAULT_SEGMENTS};
pub use sampler::{sample_scene, ObjectSet, PoseDraw, SamplerOptions};
pub use stable_poses::{merge_similar_poses, prune_poses, stable_poses, stable_poses_of_points, StablePose};
pub use world::{PlaceableObject, Scene, SceneObject, SimFrame, SimScene, TargetVisibility};
