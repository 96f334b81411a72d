//! `avplug selftest`: a smoke run of every native bridge.

use anyhow::{bail, ensure, Result};
use avplug::geometry::{BinaryGrid, ContourTracer, Kernel, OpenCvContours};
use nalgebra::Point2;

/// A known-answer check of one bridge: a one-line summary, or what went wrong.
type Check = fn() -> Result<String>;

/// Arguments of `avplug selftest`.
#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<()> {
    for (lib, version) in avplug::native_versions() {
        println!("{lib:8} {version}");
    }
    let checks: &[(&str, Check)] = &[("opencv", check_opencv)];
    let mut failed = Vec::new();
    for (name, check) in checks {
        match check() {
            Ok(summary) => println!("{name:8} ok: {summary}"),
            Err(e) => {
                println!("{name:8} FAIL: {e:#}");
                failed.push(*name);
            }
        }
    }
    if !failed.is_empty() {
        bail!("selftest failed: {}", failed.join(", "));
    }
    Ok(())
}

/// OpenCV: a drawn ring traces to one outer boundary and one hole inside it,
/// a 5x5 square erodes to 3x3 under a 3x3 kernel, and the hull of a square's
/// corners and centre is the square.
fn check_opencv() -> Result<String> {
    let tracer = OpenCvContours::new();
    let mut ring = BinaryGrid::new(12, 12);
    for y in 2..9 {
        for x in 2..9 {
            let inner = (4..7).contains(&x) && (4..7).contains(&y);
            ring.set(x, y, !inner);
        }
    }
    let contours = tracer.contours(&ring)?;
    let outers: Vec<usize> = (0..contours.len()).filter(|&i| !contours[i].is_hole).collect();
    let holes: Vec<usize> = (0..contours.len()).filter(|&i| contours[i].is_hole).collect();
    ensure!(outers.len() == 1 && holes.len() == 1, "ring: {} outer(s), {} hole(s)", outers.len(), holes.len());
    ensure!(contours[holes[0]].parent == Some(outers[0]), "ring: the hole's parent is not the outer boundary");

    let mut square = BinaryGrid::new(9, 9);
    for y in 2..7 {
        for x in 2..7 {
            square.set(x, y, true);
        }
    }
    let eroded = tracer.erode(&square, Kernel::Square(3), 1)?;
    ensure!(eroded.count() == 9 && eroded.get(3, 3) && eroded.get(5, 5), "erosion: {} cells, not 3x3", eroded.count());

    let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)].map(|(x, y)| Point2::new(x, y));
    let hull = tracer.convex_hull(&corners)?;
    ensure!(hull.vertices.len() == 4 && (hull.signed_area() - 1.0).abs() < 1e-12, "hull: {hull:?}");
    Ok("ring -> 1 outer + 1 hole, 5x5 eroded -> 3x3, hull of a square".into())
}
