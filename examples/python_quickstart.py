"""The rewardbias Python package in one page: a Gymnasium env bit-exact with minigrid 3.2.0,
the native vector env, and the certified analysis of a GAIL reward.

    pip install .            # from the repository, with a Rust toolchain
    python examples/python_quickstart.py
"""

import gymnasium as gym
import numpy as np

import rewardbias

# One env: the layout minigrid 3.2.0 draws for seed 0, stepped in Rust.
env = gym.make("rewardbias/MiniGrid-DoorKey-6x6-v0", render_mode="ansi")
obs, info = env.reset(seed=0)
print(env.render())
print("mission:", obs["mission"], "| image", obs["image"].shape, obs["image"].dtype)

# Its exact state, and a second env put into it: both continue identically.
state = env.unwrapped.get_state()
twin = gym.make("rewardbias/MiniGrid-DoorKey-6x6-v0").unwrapped
twin.set_state(**state)
for action in (1, 2, 2, 0):
    a = env.step(action)
    b = twin.step(action)
    assert np.array_equal(a[0]["image"], b[0]["image"]) and a[1:] == b[1:]

# 1024 envs stepped per call, the batch written straight into numpy arrays.
venv = gym.make_vec("rewardbias/MiniGrid-DoorKey-6x6-v0", num_envs=1024,
                    vectorization_mode="vector_entry_point")
obs, info = venv.reset(seed=0)
rng = np.random.default_rng(0)
for _ in range(100):
    obs, reward, terminated, truncated, info = venv.step(rng.integers(0, 7, 1024))
print("vector env:", obs["image"].shape, "episodes ended in the last step:",
      int(np.sum(terminated | truncated)))

# What an optimal agent does under GAIL's positive reward -log(1-D) with an oracle D, exactly.
report = rewardbias.verify(gamma="99/100", env="doorkey", reward="positive")
row = report["rows"][0]
print(f"{row['env']} / {row['label']}: success {row['success_min']}..{row['success_max']}, "
      f"guarantee {row['guarantee']}, witness ends in {row['witness']['end']!r}")
print("exact optimal value of the start:", row["initial_value_exact"])
