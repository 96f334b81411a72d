"""The Gymnasium environment: the API checker, determinism, vector envs, and the experts
reproducing `avplug experiment`'s rollouts."""

import json

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import avplug  # noqa: F401  (registers the environment)
from avplug.gym import ENV_ID, ApproachSearchEnv

FIELDS_EXACT = ("success", "steps", "attempts", "align_steps")


@pytest.mark.parametrize("action", ["grid", "sphere", "view"])
def test_the_environment_passes_gymnasiums_checker(action):
    env = gym.make(ENV_ID, tier=2, action=action, downscale=8)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    assert obs["depth"].shape == (60, 80)
    env.close()


@pytest.fixture(scope="module")
def cli_rows(tmp_path_factory, run_cli):
    """`avplug experiment` rows of two tier-2 tabletop scenes, for both policies."""
    out = tmp_path_factory.mktemp("experiment")
    run_cli("experiment", "--envs", "tabletop", "--tiers", "2", "--rollouts", "2", "--quiet", "--bootstrap", "10",
            "--out", out)
    return [json.loads(line) for line in (out / "rollouts.jsonl").read_text().splitlines()]


def run_expert(env, seed):
    obs, info = env.reset(seed=seed)
    while info["status"] == "running":
        action = env.unwrapped.expert_action()
        assert action is not None and env.action_space.contains(action)
        obs, reward, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            break
    return info, env.unwrapped.result()


@pytest.mark.parametrize("policy,action", [("avplug", "view"), ("gridsearch", "grid"), ("gridsearch", "view")])
def test_the_controllers_expert_reproduces_the_cli_rollouts(cli_rows, policy, action):
    env = gym.make(ENV_ID, tier=2, controller=policy, action=action, downscale=8)
    for seed in (0, 1):
        info, result = run_expert(env, seed)
        row = next(r for r in cli_rows if r["scene_index"] == seed and r["policy"] == policy)
        assert info["scene_seed"] == row["seed"]
        assert info["occluded_start"] == row["occluded_start"]
        for field in FIELDS_EXACT:
            assert result[field] == row[field], (field, seed)
        assert result["distance_m"] == pytest.approx(row["distance_m"], rel=1e-9)
        assert result["ended"] == row["ended"]


def random_episode(seed, action="grid"):
    env = gym.make(ENV_ID, tier=1, action=action, downscale=8)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    trace = [(obs["depth"].copy(), info["steps"])]
    total = 0.0
    for _ in range(4):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        total += reward
        trace.append((obs["depth"].copy(), info["steps"]))
        if terminated or truncated:
            break
    return trace, total, info


def test_a_random_policy_is_deterministic_by_seed():
    a, ra, ia = random_episode(3, "sphere")
    b, rb, ib = random_episode(3, "sphere")
    assert len(a) == len(b) and ra == rb
    for (da, sa), (db, sb) in zip(a, b):
        np.testing.assert_array_equal(da, db)
        assert sa == sb
    assert ia["steps"] == ib["steps"] and ia["success"] == ib["success"]


def test_rewards_follow_the_protocol():
    env = ApproachSearchEnv(tier=2, controller="gridsearch", downscale=8, step_cost=0.5, success_reward=3.0)
    obs, info = env.reset(seed=0)
    total, steps = 0.0, 0
    while info["status"] == "running":
        obs, reward, terminated, truncated, info = env.step(env.expert_action())
        total += reward
        if terminated or truncated:
            break
    assert terminated and info["success"]
    assert total == pytest.approx(-0.5 * info["steps"] + 3.0)
    with pytest.raises(avplug.Error, match="ended"):
        env._episode.step("grid", 0)


def test_the_horizon_truncates():
    env = ApproachSearchEnv(tier=3, controller="gridsearch", downscale=8, config={"max_steps": 2}, all_scenes=True)
    truncations = 0
    for seed in range(4):
        obs, info = env.reset(seed=seed)
        terminated = truncated = info["status"] != "running"
        while not (terminated or truncated):
            obs, reward, terminated, truncated, info = env.step(env.expert_action())
        assert info["steps"] <= 2
        if truncated:
            truncations += 1
            assert info["steps"] == 2 and not info["success"] and "horizon" in info["ended"]
        else:
            assert info["success"] or info["status"] == "failed"
    # GridSearch needs more than two moves in most tier-3 scenes.
    assert truncations > 0


def test_experts_besides_the_controller():
    env = ApproachSearchEnv(tier=2, experts=["gridsearch"], action="view", downscale=8)
    next(s for s in range(20) if env.reset(seed=s)[1]["status"] == "running")
    assert env._episode.experts() == ["avplug", "gridsearch"]
    gridsearch = env.expert_action("gridsearch")
    assert gridsearch is not None and env.action_space.contains(gridsearch)
    # Stepping with the second expert's action moves to its view, not the controller's.
    position, focal = env._episode.expert_view("gridsearch")
    env.step(gridsearch)
    camera, looking_at = env._episode.view()
    np.testing.assert_array_equal(camera, position)
    np.testing.assert_array_equal(looking_at, focal)
    with pytest.raises(avplug.Error, match="not one of this episode's experts"):
        env.expert_action("visibility")


def test_bad_actions_are_refused():
    env = ApproachSearchEnv(tier=1, action="sphere", downscale=8)
    seed = next(s for s in range(20) if env.reset(seed=s)[1]["status"] == "running")
    with pytest.raises(avplug.Error, match="outside the scene's view bounds"):
        env.step(np.array([120.0, 0.0]))
    grid = ApproachSearchEnv(tier=1, action="grid", downscale=8)
    grid.reset(seed=seed)
    with pytest.raises(avplug.Error, match="not a grid view"):
        grid.step(10_000)
    with pytest.raises(ValueError, match="action space"):
        ApproachSearchEnv(action="joystick")


def test_a_vector_of_two_environments():
    envs = gym.vector.AsyncVectorEnv(
        [lambda: gym.make(f"avplug.gym:{ENV_ID}", tier=1, downscale=8)] * 2, context="spawn"
    )
    obs, infos = envs.reset(seed=[4, 5])
    assert obs["depth"].shape == (2, 60, 80)
    assert list(infos["scene_index"]) == [4, 5]
    envs.action_space.seed(0)
    for _ in range(3):
        obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
    assert rewards.shape == (2,)
    envs.close()
