//! `avplug selftest`: a smoke run of every native bridge.

use anyhow::{bail, Result};
#[cfg(feature = "native")]
use avplug::map::{InsertOptions, OcTree, Occupancy, OccupancyMap, RayOutcome, UnknownPolicy};
#[cfg(feature = "native")]
use nalgebra::{Point3, Vector3};

/// Arguments of `avplug selftest`.
#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<()> {
    for (lib, version) in avplug::native_versions() {
        println!("{lib:8} {version}");
    }
    let mut failures: Vec<String> = Vec::new();
    #[cfg(feature = "native")]
    octomap_check(&mut failures)?;
    if !failures.is_empty() {
        bail!("selftest failed: {}", failures.join("; "));
    }
    Ok(())
}

#[cfg(feature = "native")]
fn verdict(ok: bool, failures: &mut Vec<String>, name: &str) -> &'static str {
    if ok {
        "ok"
    } else {
        failures.push(name.to_string());
        "FAIL"
    }
}

/// Known answer: in a map of 1 cm cells a sensor sees the near face of a box at x = 0.5025 m
/// (a synthetic cloud on a 2.5 mm grid); a ray along +x must hit the face
/// within one cell, the space before it must be free and behind it unknown.
#[cfg(feature = "native")]
fn octomap_check(failures: &mut Vec<String>) -> Result<()> {
    const RES: f64 = 0.01;
    const FACE_X: f64 = 0.5025;
    let sensor = Point3::new(0.005, 0.005, 0.005);
    let n = 60;
    let cloud: Vec<_> = (0..=n)
        .flat_map(|i| {
            (0..=n).map(move |j| Point3::new(FACE_X, -0.0725 + 0.0025 * i as f64, -0.0725 + 0.0025 * j as f64))
        })
        .collect();
    let mut map = OcTree::new(RES)?;
    map.insert_point_cloud(&cloud, sensor, &InsertOptions::default())?;

    let expected = FACE_X - sensor.x;
    let outcome = map.cast_ray(sensor, Vector3::x(), 1.0, UnknownPolicy::Block)?;
    let (text, ok) = match outcome {
        RayOutcome::Occupied { distance, .. } => {
            (format!("hit at {distance:.4} m"), (distance - expected).abs() <= RES)
        }
        other => (format!("{other:?}"), false),
    };
    println!(
        "{:8} ray into a box: {text}, expected {expected:.4} m ± {RES} m: {}",
        "octomap",
        verdict(ok, failures, "octomap ray")
    );

    let before = map.classify(Point3::new(0.25, sensor.y, sensor.z))?;
    let behind = map.classify(Point3::new(0.75, sensor.y, sensor.z))?;
    let ok = before == Occupancy::Free && behind == Occupancy::Unknown;
    println!(
        "{:8} labels: {before:?} before the face (want Free), {behind:?} behind it (want Unknown): {}",
        "octomap",
        verdict(ok, failures, "octomap labels")
    );
    Ok(())
}
