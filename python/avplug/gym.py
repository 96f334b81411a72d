"""The approach-vector search as a Gymnasium environment.

``avplug/ApproachSearch-v0``: each episode is a scene of an experiment cell
(``avplug experiment``'s environment, tier and seed), started from the same
occluded initial view. An action chooses the camera's next view; after every
observation the grasp controller (a built-in policy, AVPLUG by default)
plans on it and attempts the grasps it decides on. A step costs
``step_cost`` per camera move (an alignment with a grasp beyond psi is a
move too), a successful grasp earns ``success_reward`` and ends the episode,
and the horizon H truncates it, as in the paper's protocol.

``env.unwrapped.expert_action(name)`` is the view the built-in policy
``name`` would move to, as an action; stepping with it moves to that exact
view, so an episode driven by the controller's own expert actions is the
rollout ``avplug experiment`` records for that scene.
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import gymnasium
import numpy as np
from gymnasium import spaces

from ._avplug import EpisodeMaker

ENV_ID = "avplug/ApproachSearch-v0"


class ApproachSearchEnv(gymnasium.Env):
    """Find a collision-free approach vector to an occluded target.

    Args:
        env: the environment (``tabletop``, ``counter``, ``robot``, ``shelf``).
        tier: the paper's object tier (1-3).
        objects: an object set file to sample scenes from instead of a tier.
        action: ``grid`` (Discrete: the grid views, looking at the
            worksurface centre), ``sphere`` (Box: polar and azimuth
            degrees, looking at the centre) or ``view`` (Box: polar,
            azimuth, and the focal point's x and y on the worksurface).
        downscale: keep every n-th pixel of the depth and mask.
        controller: the policy that plans on each observation and attempts
            grasps (``avplug``, ``gridsearch``, ``visibility``).
        experts: further built-in policies fed every observation, for
            ``expert_action``.
        experiment_seed: ``avplug experiment --seed``: scene ``k`` of an
            episode is scene ``k`` of that experiment's cell.
        all_scenes: keep scenes the experiment's feasibility check would
            replace.
        step_cost, success_reward: the reward: ``-step_cost`` per camera
            move, ``success_reward`` for the successful grasp (default: the
            horizon H, so any success beats none).
        config: the planner configuration (a dict or a TOML file's path).
        backends: ``native`` or ``pure`` (default: native when built with it).
        cache_dir: where grasp sets are cached (False: none).

    ``reset(seed=k)`` starts scene ``k`` of the cell (``options={"scene_index": k}``
    does the same); ``reset()`` without a seed draws the scene from the
    environment's random generator.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        env: str = "tabletop",
        tier: int = 1,
        *,
        objects: Optional[str] = None,
        action: str = "grid",
        downscale: int = 1,
        controller: str = "avplug",
        experts: Sequence[str] = (),
        experiment_seed: int = 0,
        all_scenes: bool = False,
        occluders: str = "upright",
        step_cost: float = 1.0,
        success_reward: Optional[float] = None,
        config: Any = None,
        backends: Optional[str] = None,
        cache_dir: Any = None,
        render_mode: Optional[str] = None,
    ):
        if action not in ("grid", "sphere", "view"):
            raise ValueError(f"invalid action space: {action!r} is not grid, sphere or view")
        if int(downscale) < 1:
            raise ValueError(f"invalid downscale: {downscale} must be at least 1")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"invalid render_mode: {render_mode!r} (only 'rgb_array')")
        self._maker = EpisodeMaker(
            env,
            tier,
            objects=None if objects is None else str(objects),
            seed=int(experiment_seed),
            all_scenes=all_scenes,
            occluders=occluders,
            controller=controller,
            experts=list(experts),
            config=config,
            backends=backends,
            cache_dir=cache_dir,
        )
        self.controller = controller
        self.action_kind = action
        self.downscale = int(downscale)
        self.horizon = self._maker.horizon
        self.step_cost = float(step_cost)
        self.success_reward = float(self.horizon if success_reward is None else success_reward)
        self.render_mode = render_mode
        width, height, polar, azimuth, radius, grid = self._maker.layout()
        self.grid_angles = np.asarray(grid, dtype=np.float64)
        self._polar = np.asarray(polar, dtype=np.float64)
        self._azimuth = np.asarray(azimuth, dtype=np.float64)
        h = -(-height // self.downscale)
        w = -(-width // self.downscale)
        self.observation_space = spaces.Dict(
            {
                "depth": spaces.Box(0.0, np.inf, (h, w), np.float32),
                "mask": spaces.Box(0, 1, (h, w), np.uint8),
                "pose": spaces.Box(-np.inf, np.inf, (4, 4), np.float64),
                "angles": spaces.Box(
                    np.array([polar[0], azimuth[0]]), np.array([polar[1], azimuth[1]]), dtype=np.float64
                ),
            }
        )
        if action == "grid":
            self.action_space = spaces.Discrete(len(grid))
        elif action == "sphere":
            self.action_space = spaces.Box(
                np.array([polar[0], azimuth[0]]), np.array([polar[1], azimuth[1]]), dtype=np.float64
            )
        else:
            self.action_space = spaces.Box(
                np.array([polar[0], azimuth[0], -radius, -radius]),
                np.array([polar[1], azimuth[1], radius, radius]),
                dtype=np.float64,
            )
        self._episode = None

    def _observation(self) -> dict:
        depth, mask, pose = self._episode.observation(self.downscale)
        angles = np.clip(np.asarray(self._episode.angles()), [self._polar[0], self._azimuth[0]], [self._polar[1], self._azimuth[1]])
        return {"depth": depth, "mask": mask, "pose": pose, "angles": angles}

    def _info(self) -> dict:
        r = self._episode.result()
        return {
            "scene_index": self._episode.index,
            "scene_seed": np.uint64(self._episode.seed),
            "target": self._episode.target(),
            "occluded_start": self._episode.occluded,
            "steps": r["steps"],
            "align_steps": r["align_steps"],
            "attempts": r["attempts"],
            "distance_m": r["distance_m"],
            "success": r["success"],
            "status": self._episode.status,
            "ended": r["ended"],
        }

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        if "scene_index" in options:
            index = int(options["scene_index"])
        elif seed is not None:
            index = int(seed)
        else:
            index = int(self.np_random.integers(0, 2**31 - 1))
        self._episode = None
        self._episode = self._maker.start(index)
        return self._observation(), self._info()

    def step(self, action):
        if self._episode is None:
            raise RuntimeError("call reset() before step()")
        if self._episode.status != "running":
            # The episode ended in reset (the controller grasped from the
            # initial view): this step ends it without a move.
            status = self._episode.status
            reward = self.success_reward if status == "succeeded" else 0.0
            return self._observation(), reward, status != "truncated", status == "truncated", self._info()
        if self.action_kind == "grid":
            value = int(action)
        else:
            value = np.asarray(action, dtype=np.float64)
        steps, _attempts, status = self._episode.step(self.action_kind, value)
        reward = -self.step_cost * steps + (self.success_reward if status == "succeeded" else 0.0)
        terminated = status in ("succeeded", "failed")
        truncated = status == "truncated"
        return self._observation(), float(reward), terminated, truncated, self._info()

    def expert_action(self, name: Optional[str] = None):
        """The action that moves to the view the built-in policy ``name``
        (default: the controller) would take next, or None when it has no
        candidate or the episode has ended."""
        if self._episode is None:
            raise RuntimeError("call reset() before expert_action()")
        a = self._episode.expert_action(name or self.controller, self.action_kind)
        if a is None or self.action_kind == "grid":
            return a
        return np.asarray(a, dtype=np.float64)

    def result(self) -> dict:
        """The rollout so far, as ``avplug rollout --json`` reports it (without its records)."""
        return self._episode.result()

    def render(self):
        if self.render_mode != "rgb_array" or self._episode is None:
            return None
        depth, mask, _ = self._episode.observation(self.downscale)
        valid = depth > 0
        far = float(depth[valid].max()) if valid.any() else 1.0
        grey = np.where(valid, 255.0 * (1.0 - depth / (far * 1.05)), 0.0).astype(np.uint8)
        rgb = np.stack([grey, grey, grey], axis=-1)
        rgb[mask.astype(bool)] = [220, 40, 40]
        return rgb

    def close(self):
        self._episode = None


def register_envs() -> None:
    """Registers ``avplug/ApproachSearch-v0`` with Gymnasium (idempotent)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="avplug.gym:ApproachSearchEnv")
