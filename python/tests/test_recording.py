"""Recordings as numpy frames, scenes and their renders, grasps, poses and experiments."""

import numpy as np
import pytest

import avplug


def test_a_frame_folder_reads_as_the_cli_writes_it(run_cli, scenes, tmp_path):
    root = tmp_path / "rec"
    for k, view in enumerate(["60,0", "50,20"]):
        run_cli("render", scenes / "tabletop_tier1.toml", "--view", view, "--out", root / f"{k:03d}")
    rec = avplug.open_recording(root)
    assert rec.kind == "frames" and len(rec) == 2 and rec.topics is None
    scene = avplug.Scene.from_file(scenes / "tabletop_tier1.toml")
    for frame, view in zip(rec, [(60.0, 0.0), (50.0, 20.0)]):
        rendered = scene.render(view)
        assert frame.depth.dtype == np.float32 and frame.depth.shape == (480, 640)
        np.testing.assert_array_equal(frame.depth, rendered.depth)
        np.testing.assert_array_equal(frame.mask, rendered.mask)
        np.testing.assert_array_equal(frame.color, rendered.color)
        np.testing.assert_allclose(frame.T_world_camera, rendered.T_world_camera, atol=1e-12)
        np.testing.assert_array_equal(frame.K, rendered.K)
    assert rec[-1].source == rec[1].source
    with pytest.raises(IndexError):
        rec[2]
    assert len(avplug.open_recording(root, frames="1..")) == 1


def test_bad_recordings_are_refused_by_name(tmp_path):
    with pytest.raises(avplug.Error, match="does not exist"):
        avplug.open_recording(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(avplug.Error, match="no frame folders"):
        avplug.open_recording(tmp_path / "empty")
    bag = tmp_path / "broken.mcap"
    bag.write_bytes(b"not a bag")
    with pytest.raises(avplug.Error, match="broken.mcap"):
        avplug.open_recording(bag)


def test_a_sampled_scene_is_its_seed():
    a = avplug.Scene.sample("tabletop", 2, seed=5)
    b = avplug.Scene.sample("tabletop", 2, seed=5)
    c = avplug.Scene.sample("tabletop", 2, seed=6)
    assert a.to_toml() == b.to_toml() != c.to_toml()
    assert a.target in a.objects and a.env == "tabletop"
    r = a.render((55.0, 10.0))
    assert r.depth.shape == (480, 640) and r.mask.dtype == bool and r.color.shape == (480, 640, 3)
    assert r.ids.dtype == np.uint32
    np.testing.assert_array_equal(r.depth, b.render((55.0, 10.0)).depth)


def test_a_scene_file_round_trips(tmp_path):
    scene = avplug.Scene.sample("counter", 1, seed=2)
    path = tmp_path / "scene.toml"
    path.write_text(scene.to_toml())
    again = avplug.Scene.from_file(path)
    np.testing.assert_array_equal(again.render((60.0, 0.0)).depth, scene.render((60.0, 0.0)).depth)


def test_views_render_as_angles_points_or_poses():
    scene = avplug.Scene.sample("tabletop", 1, seed=1)
    by_angles = scene.render((60.0, 0.0))
    position = by_angles.T_world_camera[:3, 3]
    by_points = scene.render((position, [0.0, 0.0, 0.0]))
    by_pose = scene.render(by_angles.T_world_camera)
    np.testing.assert_allclose(by_points.depth, by_angles.depth, atol=1e-5)
    np.testing.assert_allclose(by_pose.depth, by_angles.depth, atol=1e-5)
    with pytest.raises(avplug.Error, match="invalid view"):
        scene.render("top")
    with pytest.raises(avplug.Error):
        scene.render((np.nan, 0.0))


def test_bad_scene_arguments(tmp_path):
    with pytest.raises(avplug.Error, match="tier"):
        avplug.Scene.sample("tabletop", 9)
    with pytest.raises(avplug.Error, match="occluder|pose"):
        avplug.Scene.sample("tabletop", 1, occluders="sideways")
    broken = tmp_path / "broken.toml"
    broken.write_text("[[objects]]\nname = 3\n")
    with pytest.raises(avplug.Error, match="broken.toml"):
        avplug.Scene.from_file(broken)


def test_grasps_as_structured_arrays():
    dexnet = avplug.grasps("lightbulb", count=64, seed=1)
    assert dexnet.dtype.names == ("contact", "approach", "quality") and len(dexnet) == 64
    np.testing.assert_allclose(np.linalg.norm(dexnet["approach"], axis=1), 1.0)
    assert ((dexnet["quality"] >= 0) & (dexnet["quality"] <= 1)).all()
    again = avplug.grasps("lightbulb", count=64, seed=1)
    np.testing.assert_array_equal(dexnet, again)
    suction = avplug.grasps("lightbulb", model="suctionnet", count=64, seed=1)
    np.testing.assert_array_equal(suction["contact"], dexnet["contact"])
    assert not np.array_equal(suction["quality"], dexnet["quality"])
    with pytest.raises(avplug.Error, match="grasp model"):
        avplug.grasps("lightbulb", model="gqcnn")


def test_stable_poses_are_a_distribution(tmp_path):
    poses = avplug.stable_poses("spray_bottle")
    assert poses["probability"].sum() == pytest.approx(1.0)
    assert (np.diff(poses["probability"]) <= 1e-12).all()
    rot = poses["transform"][:, :3, :3]
    np.testing.assert_allclose(rot @ rot.transpose(0, 2, 1), np.broadcast_to(np.eye(3), rot.shape), atol=1e-9)
    open_mesh = tmp_path / "open.obj"
    open_mesh.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(avplug.Error, match="open.obj"):
        avplug.stable_poses(str(open_mesh))
