//! `avplug selftest`: a smoke run of every native bridge.

use anyhow::Result;
use avplug::geometry::{CgalMinkowski, MinkowskiSum, Polygon, PolygonWithHoles};

/// Arguments of `avplug selftest`.
#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<()> {
    for (lib, version) in avplug::native_versions() {
        println!("{lib:8} {version}");
    }
    let failed: Vec<&str> = [("cgal", check_cgal())].into_iter().filter(|(_, ok)| !ok).map(|(lib, _)| lib).collect();
    if !failed.is_empty() {
        anyhow::bail!("selftest failed: {}", failed.join(", "));
    }
    Ok(())
}

/// Prints `ok` or `FAIL` for a known answer: unit square ⊕ unit square is a
/// square of side 2 (area 4, four vertices, no holes).
fn check_cgal() -> bool {
    let unit = Polygon::from_xy(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
    let outcome = CgalMinkowski.minkowski_sum(&PolygonWithHoles::without_holes(unit.clone()), &unit);
    let (ok, detail) = match &outcome {
        Ok(sum) if sum.len() == 1 => {
            let area = sum[0].area();
            let ok = (area - 4.0).abs() < 1e-12 && sum[0].outer.vertices.len() == 4 && sum[0].holes.is_empty();
            (ok, format!("area {area}"))
        }
        Ok(sum) => (false, format!("{} polygons (expected 1)", sum.len())),
        Err(e) => (false, e.to_string()),
    };
    println!(
        "{:8} minkowski unit square ⊕ unit square: {detail} (expected 4) {}",
        "cgal",
        if ok { "ok" } else { "FAIL" }
    );
    ok
}
