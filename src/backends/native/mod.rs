//! The native libraries behind the component traits: OctoMap ([`OcTree`]),
//! CGAL ([`CgalMinkowski`]), OpenCV ([`OpenCvContours`]) and Embree
//! ([`EmbreeScene`]). Each wraps one bridge of `src/ffi/` and turns its
//! exceptions into [`crate::Error`].

pub mod cgal;
pub mod embree;
pub mod octomap;
pub mod opencv;
pub mod selftest;

use std::sync::Arc;

pub use cgal::CgalMinkowski;
pub use embree::{
    supported_kernel_sets, BuildQuality, EmbreeDevice, EmbreeRayCasters, EmbreeScene, SceneBuilder, EMBREE_CONFIG_VAR,
};
pub use octomap::{OcTree, OcTrees};
pub use opencv::OpenCvContours;

use super::Backends;
use crate::ffi;
use crate::geometry::SumFill;

/// OctoMap, OpenCV, CGAL and Embree.
pub(super) fn backends() -> Backends {
    Backends {
        maps: Arc::new(OcTrees),
        contours: Arc::new(OpenCvContours::new()),
        minkowski: Arc::new(CgalMinkowski),
        ray_casters: Arc::new(EmbreeRayCasters::from_environment()),
        location_sums: SumFill::Polygon,
    }
}

/// OctoMap's version (from its pkg-config file at build time, when it had
/// one) and the shim's description of the tree.
fn octomap_version() -> String {
    let tree = ffi::octomap::ffi::library_version();
    match env!("AVPLUG_OCTOMAP_VERSION") {
        "" => format!("OctoMap, version unknown: found without pkg-config ({tree})"),
        version => format!("OctoMap {version} ({tree})"),
    }
}

/// Versions of the linked native libraries.
pub(super) fn versions() -> Vec<(&'static str, String)> {
    vec![
        ("octomap", octomap_version()),
        ("cgal", ffi::cgal::ffi::library_version()),
        ("opencv", ffi::opencv::ffi::library_version()),
        ("embree", ffi::embree::ffi::library_version()),
    ]
}
