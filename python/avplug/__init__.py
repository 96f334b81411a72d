"""avplug: AVPLUG (Approach Vector PLanning for Unicontact Grasping amid
clutter; Avigal, Satish et al., CASE 2021) in Python.

- ``Planner``: the planner in a robot's loop, fed one RGBD frame at a time.
- ``open_recording``: frame folders, TUM RGB-D sequences and ROS 2 bags as
  numpy frames.
- ``Scene``: the paper's sampled scenes and scene files, rendered.
- ``grasps``, ``stable_poses``, ``experiment``: grasp models, resting poses
  and the paper's Table I.
- ``avplug.gym``: the ``avplug/ApproachSearch-v0`` Gymnasium environment
  (registered on import when gymnasium is installed).

Every call runs avplug's Rust library; bad inputs raise ``avplug.Error``, a
``ValueError``, with the library's message.
"""

from ._avplug import (
    NATIVE,
    Decision,
    Error,
    Frame,
    Planner,
    Recording,
    Rendered,
    Scene,
    __version__,
    experiment,
    grasps,
    open_recording,
    stable_poses,
)

__all__ = [
    "NATIVE",
    "Decision",
    "Error",
    "Frame",
    "Planner",
    "Recording",
    "Rendered",
    "Scene",
    "__version__",
    "experiment",
    "grasps",
    "open_recording",
    "stable_poses",
]

try:
    from .gym import register_envs as _register_envs
except ImportError:  # gymnasium is optional
    pass
else:
    _register_envs()
