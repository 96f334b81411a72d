//! AVPLUG (Approach Vector PLanning for Unicontact Grasping amid clutter;
//! Avigal, Satish et al., CASE 2021): a wrist camera aligned with a suction
//! cup moves on a view sphere until it finds a collision-free approach to a
//! known target that clutter hides. The crate holds the planner and the
//! paper's baselines ([`planner`]), the occupancy map ([`map`]), the geometry
//! of the location estimate ([`geometry`]), the suction grasp model
//! ([`grasp`]), the simulator and the paper's scenes ([`scene`], [`render`],
//! [`sensor`]) and the experiments ([`experiment`]). Each native library
//! (OctoMap, CGAL, OpenCV, Embree; the `native` feature) has a pure-Rust twin,
//! chosen in one place ([`backends`]).
//!
//! Features: `native` (default), `cli` (default: the `avplug` program, with
//! `figures` and `rosbag`), `figures` (plotters figures and step pictures),
//! `rosbag` (ROS 2 bags as recordings), `rerun` (rerun recordings). A library
//! user takes `default-features = false, features = ["native"]`.
//!
//! One AVPLUG rollout in a sampled tabletop scene:
//!
//! ```
//! use avplug::backends::BackendChoice;
//! use avplug::sim::{prepare_target, run_rollout, PolicyKind, RolloutSetup};
//! use avplug::scene::{sample_scene, Environment, EnvironmentKind, ObjectSet, SamplerOptions, Scene, SimScene};
//!
//! # fn main() -> avplug::Result<()> {
//! let env = Environment::new(EnvironmentKind::Tabletop);
//! let file = sample_scene(&env, &ObjectSet::tier(1)?, 7, &SamplerOptions::default())?;
//! let setup = RolloutSetup { backends: BackendChoice::Pure, cache_dir: None, ..RolloutSetup::default() };
//! let sim = SimScene::new(Scene::from_file(file, ".".as_ref(), "sampled".as_ref())?, setup.backends.backends()?.ray_casters)?;
//! let target = prepare_target(&sim, &setup)?;
//! let result = run_rollout(&sim, PolicyKind::Avplug, &setup, &target, 7, None, false, |_, _| {})?;
//! println!("success: {}, steps: {}", result.success, result.steps);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]

pub mod backends;
pub mod error;
pub mod experiment;
pub mod files;
pub mod geometry;
pub mod grasp;
pub mod map;
pub mod named;
pub mod planner;
pub mod plot;
pub mod render;
pub mod scene;
pub mod sensor;
pub mod sim;
pub mod stats;
pub mod viz;

#[cfg(feature = "native")]
mod ffi;

pub use error::{Error, Result};

/// The README's Rust examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeExamples;
