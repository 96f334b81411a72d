//! Renders of simulated scenes (`SimScene`) with the default ray caster:
//! depth, geometry ids, target masks and the documented test scenes.

use avplug::backends::Backends;
use avplug::render::NO_HIT;
use avplug::scene::{object_id, SimFrame, SimScene, ENVIRONMENT_ID};
use avplug::sensor::DepthImage;
use nalgebra::{Isometry3, Point3, Vector3};

use crate::support::{repo, view};

/// The geometry ids of the pixels with a depth return, in raster order (the
/// order of the deprojected points).
fn returned_ids(obs: &SimFrame) -> Vec<u32> {
    obs.ids.iter().zip(&obs.depth.depth).filter(|(_, d)| **d != 0.0).map(|(id, _)| *id).collect()
}

#[test]
fn renders_have_depth_ids_and_a_target_mask_consistent_with_the_geometry() {
    let sim = SimScene::load(repo("scenes/tabletop_tier1.toml"), Backends::default().ray_casters).unwrap();
    let v = view(40.0, 20.0);
    let obs = sim.render(&v).unwrap();
    let i = obs.intrinsics;
    assert_eq!((i.width, i.height), (640, 480));
    assert_eq!(obs.depth.depth.len(), 640 * 480);
    // The mask is exactly the target's id.
    for (m, id) in obs.target_mask.iter().zip(&obs.ids) {
        assert_eq!(*m, *id == sim.target_id());
    }
    assert!(obs.target_pixels() > 200, "target shows {} pixels", obs.target_pixels());
    // Table pixels deproject onto z = 0, object pixels onto their object's box.
    let points = obs.points().unwrap();
    let ids = returned_ids(&obs);
    assert_eq!(points.len(), ids.len());
    let boxes: Vec<_> = sim.scene().objects.iter().map(|o| o.world_mesh().bounds()).collect();
    for (p, id) in points.iter().zip(&ids) {
        if *id == ENVIRONMENT_ID {
            assert!(p.z.abs() < 1e-4, "table point at z = {}", p.z);
        } else {
            let (lo, hi) = boxes[*id as usize - 1];
            assert!(
                p.iter().zip(lo.iter().zip(hi.iter())).all(|(c, (l, h))| *c > l - 1e-4 && *c < h + 1e-4),
                "{p:?} outside object {id}"
            );
        }
    }
    let target = obs.target_points().unwrap();
    assert_eq!(target.len(), obs.target_pixels());
    // Depth is the camera z: the principal ray, on the table, meets the focal point.
    let centre = obs.depth.depth[240 * 640 + 320] as f64;
    let pose = v.pose().unwrap();
    let p = pose * Point3::from(i.pixel_ray(320.0, 240.0) * centre);
    assert!(p.z.abs() < 1e-3 || obs.ids[240 * 640 + 320] != ENVIRONMENT_ID);
    // Views from a pose and from a View agree; renders are exact without noise.
    assert_eq!(sim.render_from(&pose).unwrap(), obs);
    assert_eq!(sim.render(&v).unwrap(), obs);
}

#[test]
fn top_down_view_of_the_bare_table_has_depth_equal_to_the_radius() {
    let sim = SimScene::load(repo("scenes/test/hidden.toml"), Backends::default().ray_casters).unwrap();
    // Looking straight down from the pole: nothing stands at the origin.
    let v = view(0.0, 0.0);
    let obs = sim.render(&v).unwrap();
    let c = 240 * 640 + 320;
    assert_eq!(obs.ids[c], ENVIRONMENT_ID);
    assert!((obs.depth.depth[c] - 0.6).abs() < 1e-5, "{}", obs.depth.depth[c]);
    // Looking up sees nothing: no return and no id.
    let up = Isometry3::face_towards(&Point3::new(0.0, 0.0, 0.5), &Point3::new(0.0, 0.0, 2.0), &Vector3::x());
    let obs = sim.render_from(&up).unwrap();
    assert!(obs.depth.depth.iter().all(|d| *d == DepthImage::NO_RETURN));
    assert!(obs.ids.iter().all(|id| *id == NO_HIT));
}

#[test]
fn test_scenes_hide_and_reveal_the_target_as_documented() {
    let open = SimScene::load(repo("scenes/test/open.toml"), Backends::default().ray_casters).unwrap();
    for (p, a) in [(0.0, 0.0), (45.0, -90.0), (60.0, 0.0), (85.0, 90.0)] {
        assert!(open.render(&view(p, a)).unwrap().target_pixels() > 1000, "open scene from ({p}, {a})");
    }
    let hidden = SimScene::load(repo("scenes/test/hidden.toml"), Backends::default().ray_casters).unwrap();
    for p in [30.0, 45.0, 60.0, 85.0] {
        assert_eq!(hidden.render(&view(p, 0.0)).unwrap().target_pixels(), 0, "hidden scene from polar {p}");
    }
    for (p, a) in [(0.0, 0.0), (60.0, 90.0), (60.0, -90.0)] {
        assert!(hidden.render(&view(p, a)).unwrap().target_pixels() > 1000, "hidden scene from ({p}, {a})");
    }
    let gap = SimScene::load(repo("scenes/test/gap.toml"), Backends::default().ray_casters).unwrap();
    // Counter views (polar 55..85): only those through the gap see the bulb.
    for (p, a) in [(70.0, 60.0), (60.0, -45.0), (85.0, 90.0), (55.0, -90.0)] {
        assert_eq!(gap.render(&view(p, a)).unwrap().target_pixels(), 0, "gap scene from ({p}, {a})");
    }
    for (p, a) in [(70.0, 0.0), (60.0, 5.0), (80.0, -5.0)] {
        assert!(gap.render(&view(p, a)).unwrap().target_pixels() > 500, "gap scene from ({p}, {a})");
    }
    // Visibility by surface: a lying bulb in the open shows close to half its surface.
    let vis = open.target_visibility(&view(0.0, 0.0), 4000, 1).unwrap();
    assert!(vis.surface_fraction > 0.3 && vis.surface_fraction < 0.55, "{vis:?}");
    assert_eq!(vis.pixels, vis.parts.iter().map(|p| p.1).sum::<usize>());
    assert_eq!(hidden.target_visibility(&view(60.0, 0.0), 4000, 1).unwrap().surface_fraction, 0.0);
}

#[test]
fn geometry_ids_are_stable_per_object() {
    let sim = SimScene::load(repo("scenes/tabletop_tier2.toml"), Backends::default().ray_casters).unwrap();
    assert_eq!(sim.target_id(), object_id(sim.scene().target));
    let obs = sim.render(&view(0.0, 0.0)).unwrap();
    let mut seen: Vec<u32> = obs.ids.iter().copied().filter(|&i| i != NO_HIT).collect();
    seen.sort_unstable();
    seen.dedup();
    assert!(seen.iter().all(|&id| id as usize <= sim.scene().objects.len()));
    assert!(seen.len() >= 8, "top view sees ids {seen:?}");
    // Each object's id hits only inside its own bounding box.
    let points = obs.depth.deproject(&obs.intrinsics, &obs.world_from_camera, None).unwrap();
    let ids = returned_ids(&obs);
    for (k, o) in sim.scene().objects.iter().enumerate() {
        let (lo, hi) = o.world_mesh().bounds();
        for (p, _) in points.iter().zip(&ids).filter(|(_, id)| **id == object_id(k)) {
            assert!(p.x > lo.x - 1e-4 && p.x < hi.x + 1e-4 && p.y > lo.y - 1e-4 && p.y < hi.y + 1e-4);
        }
    }
}

/// A partial render traces, for each pixel it renders, the whole frame's ray:
/// the same depth and id there, and no return elsewhere. Checked for both ray
/// casters, with a stride of 2 and 4, windows off the principal point, and
/// a window alone.
#[test]
fn partial_renders_match_the_whole_frame_where_they_render() {
    let mut sets = vec![Backends::pure()];
    if let Ok(native) = Backends::native() {
        sets.push(native);
    }
    for backends in sets {
        let sim = SimScene::load(repo("scenes/tabletop_tier2.toml"), backends.ray_casters.clone()).unwrap();
        for (polar, azimuth) in [(40.0, 20.0), (70.0, -110.0)] {
            let v = view(polar, azimuth);
            let whole = sim.render(&v).unwrap();
            let w = whole.intrinsics.width;
            let cases = [
                (Some(2), Some(([301, 377], [199, 260]))),
                (Some(4), None),
                (Some(2), Some(([0, 9], [470, 480]))),
                (None, Some(([100, 140], [50, 90]))),
            ];
            for (stride, window) in cases {
                let part = sim.render_partial(&v, stride, window).unwrap();
                assert_eq!(part.intrinsics, whole.intrinsics);
                let mut rendered = 0;
                for i in 0..whole.ids.len() {
                    let (x, y) = (i % w, i / w);
                    let in_window = window.is_some_and(|(u, r)| (u[0]..u[1]).contains(&x) && (r[0]..r[1]).contains(&y));
                    let on_lattice = stride.is_some_and(|s| x % s == 0 && y % s == 0);
                    if on_lattice || in_window {
                        rendered += 1;
                        assert_eq!(part.depth.depth[i].to_bits(), whole.depth.depth[i].to_bits(), "depth at {x},{y}");
                        assert_eq!(part.ids[i], whole.ids[i], "id at {x},{y} ({})", backends.ray_casters.name());
                        assert_eq!(part.target_mask[i], whole.target_mask[i]);
                    } else {
                        assert_eq!(part.depth.depth[i], DepthImage::NO_RETURN);
                        assert_eq!(part.ids[i], NO_HIT);
                    }
                }
                let least = stride.map_or(40 * 40, |s| whole.ids.len() / (s * s));
                assert!(rendered >= least, "{rendered} pixels rendered");
            }
        }
    }
}
