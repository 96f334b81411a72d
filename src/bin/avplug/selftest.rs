//! `avplug selftest`: a smoke run of every native bridge.

use anyhow::Result;

/// Arguments of `avplug selftest`.
#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<()> {
    for (lib, version) in avplug::native_versions() {
        println!("{lib:8} {version}");
    }
    let embree_ok = embree_check();
    anyhow::ensure!(embree_ok, "embree self-check failed");
    Ok(())
}

/// Renders a plane 0.75 m in front of the default camera and compares every
/// pixel's depth and id with the analytic answer; prints `ok` or `FAIL`.
fn embree_check() -> bool {
    use avplug::geometry::TriangleMesh;
    use avplug::render::{EmbreeDevice, RayCaster};
    use avplug::sensor::Intrinsics;
    use nalgebra::{Isometry3, Point3};

    let distance = 0.75;
    let outcome = (|| -> avplug::Result<(f64, bool, std::time::Duration)> {
        let h = 5.0;
        let plane = TriangleMesh::new(
            "plane",
            vec![
                Point3::new(-h, -h, distance),
                Point3::new(h, -h, distance),
                Point3::new(h, h, distance),
                Point3::new(-h, h, distance),
            ],
            vec![[0, 1, 2], [0, 2, 3]],
        )?;
        let device = EmbreeDevice::new()?;
        let mut builder = device.scene_builder()?;
        builder.add_mesh_with_id(7, &plane)?;
        let scene = builder.commit()?;
        let start = std::time::Instant::now();
        let frame = scene.render(&Intrinsics::default(), &Isometry3::identity())?;
        let elapsed = start.elapsed();
        let worst = frame.depth.depth.iter().map(|&d| (f64::from(d) - distance).abs()).fold(0.0, f64::max);
        Ok((worst, frame.ids.iter().all(|&id| id == 7), elapsed))
    })();
    match outcome {
        Ok((worst, ids_ok, elapsed)) => {
            let ok = worst <= 1e-6 * distance && ids_ok;
            println!(
                "embree   plane at {distance} m, 640x480: max depth error {worst:.1e} m, ids {}, {:.1} ms: {}",
                if ids_ok { "all 7" } else { "WRONG" },
                elapsed.as_secs_f64() * 1e3,
                if ok { "ok" } else { "FAIL" }
            );
            ok
        }
        Err(e) => {
            println!("embree   plane render: {e}: FAIL");
            false
        }
    }
}
