"""Times Planner.observe on 640x480 frames: the frames criterion's
`frame_planner` bench (benches/planner.rs) times in Rust, the same scene
file and views, the same planner settings.

Each frame is observed `--repeats` times by one planner after a warm-up call,
so the map is the same in every timed call; prints the median per frame.
"""

import argparse
import statistics
import time
from pathlib import Path

import avplug

REPO = Path(__file__).resolve().parents[2]
SCENE = REPO / "scenes" / "tabletop_tier2.toml"
VIEWS = [(60.0, 0.0), (45.0, 40.0), (70.0, -30.0)]


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--backends", default=None)
    args = parser.parse_args()
    scene = avplug.Scene.from_file(SCENE)
    frames = [scene.render(v) for v in VIEWS]
    print(f"Planner.observe, {SCENE.name}, 640x480, median of {args.repeats} calls per frame")
    for view, frame in zip(VIEWS, frames):
        planner = avplug.Planner(target=scene.target, env="tabletop", backends=args.backends)
        kwargs = dict(mask=frame.mask)
        planner.observe(frame.depth, frame.K, frame.T_world_camera, **kwargs)
        times, inner = [], []
        for _ in range(args.repeats):
            t = time.perf_counter()
            d = planner.observe(frame.depth, frame.K, frame.T_world_camera, **kwargs)
            times.append((time.perf_counter() - t) * 1e3)
            inner.append(d.record["grasp_planner_ms"] + d.planning_ms)
        overhead = [a - b for a, b in zip(times, inner)]
        print(
            f"view {view[0]:.0f},{view[1]:.0f}: {statistics.median(times):7.2f} ms per call, "
            f"{statistics.median(inner):7.2f} ms of it in the library's depth grasp planner and policy; "
            f"the rest (arrays in, the decision out) {statistics.median(overhead):5.2f} ms "
            f"({100 * statistics.median(overhead) / statistics.median(times):.1f} %); {d.kind}"
        )


if __name__ == "__main__":
    main()
