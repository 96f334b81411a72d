//! The one integration-test binary (every extra binary relinks the native libraries).

// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod cli;
mod crosscheck;
// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod docs;
mod environment;
// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod first_hour;
mod gltf_files;
mod grasp;
mod grasp_planners;
mod meshes;
mod physical;

// Known-answer cases run against the pure backends in every build and
// against the native ones with the `native` feature (see their modules).
mod contour;
#[cfg(feature = "native")]
mod location;
mod map;
mod minkowski;
// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod plan;
mod planner;
mod real_recordings;
mod recordings;
#[cfg(feature = "native")]
mod render;
// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod report;
// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod rosbag;
mod sampler;
mod scene;
mod scene_files;
mod sensor;
// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod show;
mod sim_render;
mod suctionnet;
mod support;
mod views;
// Runs the `avplug` binary.
#[cfg(feature = "cli")]
mod viz;
