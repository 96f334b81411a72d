"""avplug's Python module (`avplug._avplug`): the library's planner, recordings, scenes, simulated episodes, grasp models and experiments, translated to Python and numpy."""

from __future__ import annotations

import os
import pathlib
from typing import Any, Iterator, Literal, Optional, Sequence, Union, final

import numpy as np
import numpy.typing as npt

_StrPath = Union[str, os.PathLike[str]]
_CacheDir = Union[str, os.PathLike[str], Literal[False], None]
_Config = Union[dict[str, Any], str, os.PathLike[str], None]
_Vec3 = npt.NDArray[np.float64]

__all__ = [
    "Error",
    "__version__",
    "NATIVE",
    "Planner",
    "Decision",
    "Frame",
    "Recording",
    "open_recording",
    "Scene",
    "Rendered",
    "EpisodeMaker",
    "Episode",
    "grasps",
    "stable_poses",
    "experiment",
]

__version__: str
NATIVE: bool

class Error(ValueError):
    """An input avplug refused or an operation that failed, with the library's message."""

# planner.rs

@final
class Decision:
    """What AVPLUG decided after a frame: move the camera, attempt a grasp, or nothing (no candidate remains); with the reasons and stage timings."""

    @property
    def kind(self) -> Literal["move", "grasp", "none"]:
        """"move", "grasp" or "none"."""
    @property
    def position(self) -> Optional[_Vec3]:
        """The camera position to move to (move), or the view aligned with the grasp (grasp); world frame, metres."""
    @property
    def focal_point(self) -> Optional[_Vec3]:
        """The point that view looks at, on the worksurface plane."""
    @property
    def contact(self) -> Optional[_Vec3]:
        """The grasp's contact point (grasp)."""
    @property
    def approach(self) -> Optional[_Vec3]:
        """The grasp's unit approach direction, into the object (grasp)."""
    @property
    def quality(self) -> Optional[float]:
        """The grasp's quality (grasp)."""
    @property
    def reasons(self) -> dict[str, Any]:
        """The policy's reasons (branch, target pixels, grasps, candidates, note)."""
    @property
    def stages(self) -> dict[str, float]:
        """Milliseconds per planning stage, in the order the stages ran."""
    @property
    def planning_ms(self) -> float:
        """Time in the policy, milliseconds."""
    @property
    def grasp_planner_ms(self) -> float:
        """Time in the depth grasp planner, milliseconds."""
    @property
    def warnings(self) -> list[dict[str, str]]:
        """Signs of a misconfiguration: dicts of code, message and the fix."""
    @property
    def diagnostics(self) -> dict[str, Any]:
        """What the frame holds against the workspace: returns, beyond range, in the worksurface box, the camera's distance from the sphere's centre."""
    @property
    def adjustments(self) -> list[str]:
        """What reading the frame adjusted (a re-orthonormalised rotation)."""
    @property
    def record(self) -> dict[str, Any]:
        """The frame's whole record, as one element of `avplug plan --json`'s `records`."""

@final
class Planner:
    """The AVPLUG planner for one target in one workspace, fed frames one at a time; its occupancy map persists between calls."""

    def __new__(
        cls,
        target: str = "lightbulb",
        *,
        env: str = "tabletop",
        radius: Optional[float] = None,
        polar: Optional[Sequence[float]] = None,
        azimuth: Optional[Sequence[float]] = None,
        config: _Config = None,
        backends: Optional[str] = None,
        seed: int = 0,
        scale: float = 1.0,
        max_range: Optional[float] = None,
        target_hsv: Optional[Sequence[int]] = None,
        grasp_check: Optional[str] = None,
        cache_dir: _CacheDir = None,
        worksurface: Literal["given", "fit"] = "given",
    ) -> Planner: ...
    def observe(
        self,
        depth: npt.NDArray[Union[np.float32, np.float64, np.uint16]],
        intrinsics: npt.ArrayLike,
        T_world_camera: npt.ArrayLike,
        mask: Optional[npt.ArrayLike] = None,
        color: Optional[npt.NDArray[np.uint8]] = None,
        depth_scale: Optional[float] = None,
    ) -> Decision:
        """Takes one RGBD frame and returns what to do next."""
    def grasp_failed(self) -> None:
        """The grasp the last decision proposed failed: it is not proposed again."""
    def export_map(self, path: _StrPath) -> None:
        """Writes the occupancy map as an OctoMap .bt file (for octovis)."""
    @property
    def frames(self) -> int:
        """Frames taken in so far."""
    @property
    def backends(self) -> dict[str, str]:
        """Which implementation runs each component."""
    @property
    def max_range(self) -> float:
        """The map's max range, metres: farther returns carve free space only."""
    @property
    def worksurface(self) -> dict[str, Any]:
        """Where the worksurface lies: placement, sphere radius, and with worksurface="fit" the fit of the first frame's support plane."""
    @property
    def T_recording_world(self) -> Optional[npt.NDArray[np.float64]]:
        """With worksurface="fit", once a frame was observed: the planner's world in the frames' world, 4x4 (decisions are in the planner's world; this maps them back). None otherwise."""

# recording.rs

@final
class Frame:
    """One recorded frame: depth in metres (0 where the sensor gave no return), the recorded mask and colour where there are, the camera."""

    @property
    def source(self) -> str:
        """Where it came from: its folder, its depth image, or a bag's topic and stamp."""
    @property
    def stamp(self) -> Optional[float]:
        """Capture time, seconds, where the recording has one."""
    @property
    def depth(self) -> npt.NDArray[np.float32]:
        """(H, W) float32 metres; 0 = no return."""
    @property
    def mask(self) -> Optional[npt.NDArray[np.bool_]]:
        """(H, W) bool target mask, or None."""
    @property
    def color(self) -> Optional[npt.NDArray[np.uint8]]:
        """(H, W, 3) uint8 RGB, or None."""
    @property
    def K(self) -> npt.NDArray[np.float64]:
        """3x3 camera matrix."""
    @property
    def T_world_camera(self) -> npt.NDArray[np.float64]:
        """4x4 camera pose (OpenCV axes) in the planner's world."""
    @property
    def invalid_depth_pixels(self) -> int:
        """Pixels without valid depth as recorded (NaN, inf, <= 0, 0 and the no-return values in 16-bit depth)."""
    @property
    def sentinel_depth_pixels(self) -> int:
        """Of them, 16-bit no-return sentinels (65535 by default)."""
    @property
    def adjustments(self) -> list[str]:
        """What reading the frame adjusted, one sentence each (a rotation re-orthonormalised, colour brought to the depth's grid, keys ignored)."""
    def observe_args(self) -> dict[str, Any]:
        """The keyword arguments of `Planner.observe` for this frame."""

@final
class Recording:
    """A recording opened for reading: `len(rec)`, `rec[k]`, `for frame in rec`."""

    def __len__(self) -> int: ...
    def __getitem__(self, index: int, /) -> Frame: ...
    # Not defined in Rust: iteration goes through __getitem__ (the sequence protocol).
    def __iter__(self) -> Iterator[Frame]: ...
    @property
    def kind(self) -> Literal["frames", "tum", "rosbag"]:
        """`frames` (a folder of frame folders), `tum` or `rosbag`."""
    @property
    def path(self) -> pathlib.Path:
        """The recording's path."""
    @property
    def topics(self) -> Optional[dict[str, Optional[str]]]:
        """A bag's topics and world frame (None for other recordings)."""
    @property
    def association(self) -> Optional[dict[str, int]]:
        """A TUM sequence's association counts (None for other recordings)."""

def open_recording(
    path: _StrPath,
    *,
    intrinsics: Optional[Sequence[float]] = None,
    frames: Optional[str] = None,
    every: int = 1,
    depth_topic: Optional[str] = None,
    info_topic: Optional[str] = None,
    color_topic: Optional[str] = None,
    world_frame: str = "world",
    trajectory: Optional[_StrPath] = None,
    depth_no_return: Sequence[int] = (65535,),
) -> Recording:
    """Opens a recording: a folder of frame folders, a TUM RGB-D sequence or a ROS 2 bag (a rosbag2 folder, or one .mcap or .db3 file), with `avplug plan`'s options."""

# scene.rs

@final
class Rendered:
    """A rendered RGBD frame with the simulator's ground truth."""

    @property
    def depth(self) -> npt.NDArray[np.float32]:
        """(H, W) float32 metres along the optical axis; 0 = no return."""
    @property
    def mask(self) -> npt.NDArray[np.bool_]:
        """(H, W) bool: the target's visible pixels."""
    @property
    def color(self) -> npt.NDArray[np.uint8]:
        """(H, W, 3) uint8 RGB (each object's colour, Lambert-shaded)."""
    @property
    def ids(self) -> npt.NDArray[np.uint32]:
        """(H, W) uint32 geometry id per pixel (4294967295 where nothing was hit)."""
    @property
    def K(self) -> npt.NDArray[np.float64]:
        """3x3 camera matrix."""
    @property
    def T_world_camera(self) -> npt.NDArray[np.float64]:
        """4x4 camera pose (OpenCV axes)."""
    def observe_args(self) -> dict[str, Any]:
        """The keyword arguments of `Planner.observe` for this frame."""

@final
class Scene:
    """A simulated scene: an environment, a target and clutter."""

    @staticmethod
    def sample(
        env: str = "tabletop",
        tier: int = 1,
        *,
        objects: Optional[_StrPath] = None,
        seed: int = 0,
        occluders: str = "upright",
        backends: Optional[str] = None,
    ) -> Scene:
        """A scene sampled as the experiments sample them: the environment, the paper's tier (1-3) or an object set file, the seed, the clutter's poses."""
    @staticmethod
    def from_experiment(
        env: str = "tabletop",
        tier: int = 1,
        index: int = 0,
        *,
        seed: int = 0,
        all_scenes: bool = False,
        occluders: str = "upright",
        config: _Config = None,
        backends: Optional[str] = None,
        cache_dir: _CacheDir = None,
    ) -> Scene:
        """Scene `index` of the (env, tier) cell of `avplug experiment --seed SEED`, exactly as that experiment samples it (infeasible scenes replaced unless all_scenes)."""
    @staticmethod
    def from_file(path: _StrPath, *, backends: Optional[str] = None) -> Scene:
        """A scene file (TOML)."""
    def render(
        self, view: Union[Sequence[float], Sequence[Sequence[float]], npt.NDArray[Any]]
    ) -> Rendered:
        """Renders the view: depth, target mask, colour, geometry ids, K, pose."""
    @property
    def env(self) -> str:
        """The environment's name."""
    @property
    def target(self) -> str:
        """The target object's name."""
    @property
    def objects(self) -> list[str]:
        """Every object's name, the target's among them."""
    @property
    def sphere_radius(self) -> float:
        """The view sphere's radius, metres."""
    @property
    def view_bounds(self) -> tuple[list[float], list[float]]:
        """The allowed views: ((polar min, max), (azimuth min, max)), degrees."""
    def to_toml(self) -> str:
        """The scene as a scene file (TOML), for `Scene.from_file` and `avplug rollout --scene`."""

# episode.rs (internal: behind avplug.gym.ApproachSearchEnv)

@final
class EpisodeMaker:
    """Starts episodes on the scenes of one experiment cell, keeping the targets' knowledge between them."""

    def __new__(
        cls,
        env: str = "tabletop",
        tier: int = 1,
        *,
        objects: Optional[_StrPath] = None,
        seed: int = 0,
        all_scenes: bool = False,
        occluders: str = "upright",
        controller: str = "avplug",
        experts: Sequence[str] = [],
        config: _Config = None,
        backends: Optional[str] = None,
        cache_dir: _CacheDir = None,
    ) -> EpisodeMaker: ...
    def start(self, index: int) -> Episode:
        """Starts scene `index` of the cell, as `avplug experiment` starts it: its seed, its (occluded) initial view."""
    def layout(self) -> tuple[int, int, list[float], list[float], float, list[list[float]]]:
        """What the spaces are built from: (image width, height, (polar min, max), (azimuth min, max), sphere radius, the grid views' angles in grid action order)."""
    @property
    def horizon(self) -> int:
        """The horizon H (the planner config's max_steps)."""
    @property
    def grid_step_deg(self) -> float:
        """The grid step of the grid actions, degrees."""

@final
class Episode:
    """One episode: the camera moved by an agent, the controller attempting grasps."""

    @property
    def seed(self) -> int: ...
    @property
    def redraws(self) -> int: ...
    @property
    def occluded(self) -> bool: ...
    @property
    def index(self) -> int: ...
    def step(
        self, space: str, value: npt.ArrayLike
    ) -> tuple[int, int, Literal["running", "succeeded", "failed", "truncated"]]:
        """Moves to the view `value` names in `space` ("grid", "sphere", "view") and observes; returns (steps taken, grasps attempted, status)."""
    def observation(
        self, downscale: int = 1
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint8], npt.NDArray[np.float64]]:
        """The last observation, every `downscale`-th pixel: (depth (h, w) float32 metres, target mask (h, w) uint8, T_world_camera 4x4)."""
    def expert_action(self, kind: str, space: str) -> Union[int, npt.NDArray[np.float64], None]:
        """The action of `space` for the expert `kind`'s next view, or None when it has no candidate."""
    def expert_view(self, kind: str) -> Optional[tuple[_Vec3, _Vec3]]:
        """The expert `kind`'s next view as (position, focal_point), or None."""
    def view(self) -> tuple[_Vec3, _Vec3]:
        """The camera's view: (position, focal_point)."""
    def angles(self) -> list[float]:
        """The view angles (polar, azimuth), degrees."""
    @property
    def status(self) -> Literal["running", "succeeded", "failed", "truncated"]:
        """"running", "succeeded", "failed" or "truncated"."""
    def result(self) -> dict[str, Any]:
        """The rollout so far, as a rollout's JSON without its per-step records (success, steps, distance_m, attempts, ended, times, ...)."""
    def grid_angles(self) -> list[list[float]]:
        """The grid views' angles, [(polar, azimuth), ...], in grid action order."""
    def bounds(self) -> tuple[list[float], list[float], float]:
        """((polar min, max), (azimuth min, max)) in degrees, and the sphere radius."""
    def image_size(self) -> tuple[int, int]:
        """The image size (width, height)."""
    def experts(self) -> list[str]:
        """The experts' names, the controller first."""
    def target(self) -> str:
        """The target object's name."""

# objects.rs

def grasps(
    mesh: str,
    *,
    model: str = "dexnet",
    count: Optional[int] = None,
    seed: int = 0,
    scale: float = 1.0,
    density: float = 1000.0,
    mass: Optional[float] = None,
    cache_dir: _CacheDir = None,
) -> npt.NDArray[np.void]:
    """The grasp set of an object as a structured array (contact (3,), approach (3,), quality), scored by "dexnet" (Dex-Net 3.0's robust quality) or "suctionnet" (SuctionNet-1Billion's seal score)."""

def stable_poses(
    mesh: str,
    *,
    scale: float = 1.0,
    density: float = 1000.0,
    mass: Optional[float] = None,
) -> npt.NDArray[np.void]:
    """An object's stable resting poses as a structured array, most likely first: probability, transform (4, 4: the object frame resting on z = 0), normal (3,: the resting face's outward normal, object frame), com_height."""

def experiment(
    *,
    envs: Sequence[str] = ["tabletop", "counter"],
    tiers: Sequence[int] = [1, 2, 3],
    objects: Optional[_StrPath] = None,
    policies: Sequence[str] = ["avplug", "gridsearch"],
    rollouts: int = 3,
    seed: int = 0,
    all_scenes: bool = False,
    occluders: str = "upright",
    config: _Config = None,
    backends: Optional[str] = None,
    cache_dir: _CacheDir = None,
    out: Optional[_StrPath] = None,
) -> list[dict[str, Any]]:
    """Runs Table I's protocol (`avplug experiment`) and returns its rows as dicts, in job order."""
