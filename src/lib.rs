#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod error;
pub mod experiment;
pub mod geometry;
pub mod grasp;
pub mod map;
pub mod planner;
pub mod plot;
pub mod render;
pub mod scene;
pub mod sensor;

#[cfg(feature = "native")]
mod ffi;

pub use error::{Error, Result};

/// Versions of the linked native libraries, as `(library, version)`.
#[cfg(feature = "native")]
pub fn native_versions() -> Vec<(&'static str, String)> {
    vec![
        ("octomap", ffi::octomap::ffi::library_version()),
        ("cgal", ffi::cgal::ffi::library_version()),
        ("opencv", ffi::opencv::ffi::library_version()),
        ("embree", ffi::embree::ffi::library_version()),
    ]
}
