"""The Gymnasium environment follows the API and really drives the plant."""

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

import marine_ftc.gym_env  # noqa: F401  (registers the id)
from marine_ftc.gym_env import SalvageEnv


def test_passes_gymnasium_checker():
    env = SalvageEnv("calm")
    check_env(env, skip_render_check=True)


def test_registered_and_thrust_moves_vehicle():
    env = gym.make("marine_ftc/Salvage-v0", scenario="calm")
    obs, _ = env.reset(seed=3)
    x0 = obs[0]
    # pure surge: thrusters 1, 2 forward, 3, 4 backward (Eq. 12 columns)
    for _ in range(200):
        obs, reward, term, _trunc, info = env.step(np.array([0.5, 0.5, -0.5, -0.5]))
    assert obs[3] > 0.1  # surge speed built up
    assert obs[0] > x0
    assert reward < 0 and not term
    np.testing.assert_allclose(info["thrust_applied"], [500, 500, -500, -500])


def test_seed_reproducible():
    env = SalvageEnv("paper")
    a = np.array([0.1, -0.2, 0.3, 0.0])
    traj = []
    for _ in range(2):
        env.reset(seed=7)
        traj.append(np.array([env.step(a)[0] for _ in range(50)]))
    np.testing.assert_array_equal(traj[0], traj[1])
