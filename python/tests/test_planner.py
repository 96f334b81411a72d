"""The robot loop: Planner.observe on rendered and recorded frames, against `avplug plan --json`."""

import json

import numpy as np
import pytest

import avplug

VIEWS = [(60.0, 0.0), (45.0, 40.0), (70.0, -30.0)]
TIMING_KEYS = {"grasp_planner_ms", "planning_ms", "stages"}


def without_timings(record):
    plan = {k: v for k, v in record["plan"].items() if k not in TIMING_KEYS}
    rest = {k: v for k, v in record.items() if k not in TIMING_KEYS | {"plan", "frame"}}
    return {**rest, "plan": plan}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, run_cli, scenes):
    """Frame folders rendered by `avplug render` from a tier-2 scene, and `avplug plan --json` on them."""
    root = tmp_path_factory.mktemp("frames")
    scene = scenes / "tabletop_tier2.toml"
    for k, (polar, azimuth) in enumerate(VIEWS):
        run_cli("render", scene, "--view", f"{polar},{azimuth}", "--out", root / f"{k:03d}")
    plan = json.loads(run_cli("plan", root, "--json", "--target", "lightbulb", "--env", "tabletop"))
    return root, scene, plan


def test_recorded_frames_plan_as_the_cli_does(recorded):
    root, _, plan = recorded
    planner = avplug.Planner(target="lightbulb", env="tabletop")
    frames = avplug.open_recording(root)
    assert len(frames) == len(VIEWS) == len(plan["records"])
    for frame, expected in zip(frames, plan["records"]):
        decision = planner.observe(**frame.observe_args())
        assert without_timings(decision.record) == without_timings(expected)
    assert decision.record["plan"]["decision"] == plan["decision"]
    assert planner.frames == len(VIEWS)
    assert planner.backends == plan["backends"]
    assert planner.max_range == pytest.approx(plan["max_range_m"])


def test_rendered_arrays_plan_as_the_cli_does_on_their_frames(recorded):
    _, scene_file, plan = recorded
    scene = avplug.Scene.from_file(scene_file)
    planner = avplug.Planner(target=scene.target, env="tabletop")
    for view, expected in zip(VIEWS, plan["records"]):
        frame = scene.render(view)
        decision = planner.observe(frame.depth, frame.K, frame.T_world_camera, mask=frame.mask)
        assert without_timings(decision.record) == without_timings(expected)
    last = plan["records"][-1]["plan"]
    assert decision.kind == {"move": "move", "grasp": "grasp", "fail": "none"}[last["decision"]["kind"]]
    assert decision.reasons == last["reasons"]


def test_a_decision_carries_the_view_or_the_grasp(recorded):
    root, _, _ = recorded
    planner = avplug.Planner(target="lightbulb", env="tabletop")
    for frame in avplug.open_recording(root):
        d = planner.observe(**frame.observe_args())
        assert d.kind in ("move", "grasp", "none")
        if d.kind == "none":
            assert d.position is None and d.contact is None
            continue
        assert d.position.shape == (3,) and d.focal_point.shape == (3,)
        assert d.focal_point[2] == pytest.approx(0.0, abs=1e-9)
        if d.kind == "grasp":
            assert np.linalg.norm(d.approach) == pytest.approx(1.0)
            assert 0.0 <= d.quality <= 1.0
        else:
            assert d.contact is None and d.quality is None
        assert set(d.stages) <= {s["stage"] for s in d.record["plan"]["stages"]}
        assert d.planning_ms >= 0.0


def test_depth_as_drivers_give_it(recorded):
    """float64 metres with NaN holes and uint16 millimetres plan like float32 metres."""
    _, scene_file, _ = recorded
    frame = avplug.Scene.from_file(scene_file).render(VIEWS[0])
    depth = frame.depth.astype(np.float64)
    depth[depth == 0] = np.nan
    depth[:5, :5] = np.nan
    a = avplug.Planner(target="lightbulb").observe(depth, frame.K, frame.T_world_camera, mask=frame.mask)
    holes = int(np.isnan(depth).sum())
    assert a.record["invalid_depth_pixels"] == holes
    mm = np.round(np.nan_to_num(depth) * 1000).astype(np.uint16)
    b = avplug.Planner(target="lightbulb").observe(mm, frame.K, frame.T_world_camera, mask=frame.mask, depth_scale=1000)
    assert b.record["invalid_depth_pixels"] == holes
    assert a.kind == b.kind
    k = (frame.K[0, 0], frame.K[1, 1], frame.K[0, 2], frame.K[1, 2])
    c = avplug.Planner(target="lightbulb").observe(
        np.asfortranarray(depth), k, frame.T_world_camera.tolist(), mask=frame.mask.astype(np.uint8)
    )
    assert without_timings(c.record) == without_timings(a.record)


def test_the_same_seed_gives_the_same_decisions(recorded):
    root, _, _ = recorded
    runs = []
    for _ in range(2):
        planner = avplug.Planner(target="lightbulb", seed=7)
        runs.append([without_timings(planner.observe(**f.observe_args()).record) for f in avplug.open_recording(root)])
    assert runs[0] == runs[1]


def test_grasp_failed_and_the_map_export(recorded, tmp_path):
    root, _, _ = recorded
    planner = avplug.Planner(target="lightbulb")
    with pytest.raises(avplug.Error, match="not a grasp"):
        planner.grasp_failed()
    decisions = [planner.observe(**f.observe_args()) for f in avplug.open_recording(root)]
    if decisions[-1].kind == "grasp":
        planner.grasp_failed()
    path = tmp_path / "map.bt"
    planner.export_map(path)
    assert path.read_bytes().startswith(b"# Octomap OcTree binary file")


def test_a_config_dict_sets_the_planner(recorded):
    root, _, _ = recorded
    frame = avplug.open_recording(root)[0]
    planner = avplug.Planner(target="lightbulb", config={"max_range": 0.5})
    assert planner.max_range == 0.5
    with pytest.raises(avplug.Error, match="unknown field"):
        avplug.Planner(target="lightbulb", config={"no_such_key": 1})
    with pytest.raises(avplug.Error):
        avplug.Planner(target="lightbulb", config={"resolution": -1.0})
    planner.observe(**frame.observe_args())


@pytest.fixture(scope="module")
def frame(recorded):
    root, _, _ = recorded
    return avplug.open_recording(root)[0]


def bad(planner, frame, message, **changes):
    args = {**frame.observe_args(), **changes}
    with pytest.raises(avplug.Error, match=message) as caught:
        planner.observe(**args)
    assert isinstance(caught.value, ValueError)


def test_bad_inputs_name_the_input_and_the_problem(frame):
    planner = avplug.Planner(target="lightbulb")
    d = frame.depth
    bad(planner, frame, "depth image.*int32", depth=d.astype(np.int32))
    bad(planner, frame, "depth image", depth=np.stack([d, d], axis=-1))
    bad(planner, frame, "needs depth_scale", depth=(d * 1000).astype(np.uint16))
    bad(planner, frame, "depth_scale", depth_scale=1000.0)
    bad(planner, frame, "depth scale", depth=(d * 1000).astype(np.uint16), depth_scale=0.0)
    bad(planner, frame, "intrinsics.*NaN", intrinsics=[np.nan, 525.0, 319.5, 239.5])
    bad(planner, frame, "intrinsics.*shape", intrinsics=np.eye(2))
    bad(planner, frame, "intrinsics.*skew", intrinsics=[[525.0, 3.0, 319.5], [0, 525.0, 239.5], [0, 0, 1]])
    bad(planner, frame, "intrinsics", intrinsics=[-525.0, 525.0, 319.5, 239.5])
    scaled = frame.T_world_camera.copy()
    scaled[:3, :3] *= 2.0
    bad(planner, frame, "T_world_camera.*rotation", T_world_camera=scaled)
    bad(planner, frame, "T_world_camera.*4x4", T_world_camera=np.eye(3))
    nan_pose = frame.T_world_camera.copy()
    nan_pose[0, 3] = np.nan
    bad(planner, frame, "T_world_camera", T_world_camera=nan_pose)
    bad(planner, frame, "mask.*shape", mask=frame.mask[:-1])
    bad(planner, frame, "mask, or a colour image", mask=None, color=None)
    bad(planner, frame, "color image", mask=None, color=np.zeros((4, 4, 3), np.uint8))
    bad(planner, frame, "color image", mask=None, color=np.zeros(d.shape, np.uint8))
    # The planner is still usable after refusing inputs.
    assert planner.observe(**frame.observe_args()).kind in ("move", "grasp", "none")
    assert planner.frames == 1


def test_bad_planner_arguments():
    with pytest.raises(avplug.Error, match="environment"):
        avplug.Planner(env="kitchen")
    with pytest.raises(avplug.Error, match="no_such_object"):
        avplug.Planner(target="no_such_object")
    with pytest.raises(avplug.Error, match="backend"):
        avplug.Planner(backends="gpu")
    with pytest.raises(avplug.Error, match="max_range"):
        avplug.Planner(max_range=-1.0)
    with pytest.raises(avplug.Error, match="config"):
        avplug.Planner(config=3)
    with pytest.raises(avplug.Error):
        avplug.Planner(polar=(80.0, 10.0))


def test_a_robot_base_world_is_warned_of_and_the_fitted_worksurface_fixes_it(recorded):
    root, _, _ = recorded
    frame = avplug.open_recording(root)[0]
    args = frame.observe_args()
    # Calibrated to a robot base 0.36 m from the table's centre, 0.5 m below it,
    # with the rotation printed to four digits.
    base_from_world = np.eye(4)
    base_from_world[:3, 3] = [0.36, 0.0, 0.5]
    pose = base_from_world @ np.asarray(args["T_world_camera"])
    pose[:3, :3] = np.round(pose[:3, :3], 4)
    args["T_world_camera"] = pose
    given = avplug.Planner(target="lightbulb", env="tabletop").observe(**args)
    codes = {w["code"] for w in given.warnings}
    assert {"worksurface_box_nearly_empty", "camera_off_sphere"} <= codes, given.warnings
    assert given.diagnostics["in_worksurface_box"] == 0
    assert any("re-orthonormalised" in a for a in given.adjustments), given.adjustments
    planner = avplug.Planner(target="lightbulb", env="tabletop", worksurface="fit")
    assert planner.T_recording_world is None
    fitted = planner.observe(**args)
    assert fitted.warnings == []
    assert planner.worksurface["placement"] == "fit"
    assert planner.worksurface["fit"]["centred_on"] in ("target", "optical_axis")
    recording_from_world = planner.T_recording_world
    assert recording_from_world.shape == (4, 4)
    # The table's plane is z = 0.5 in the base's frame.
    assert recording_from_world[2, 3] == pytest.approx(0.5, abs=0.01)
    assert recording_from_world[:3, 2] == pytest.approx([0.0, 0.0, 1.0], abs=0.01)
    with pytest.raises(avplug.Error, match="worksurface"):
        avplug.Planner(target="lightbulb", worksurface="floor")
