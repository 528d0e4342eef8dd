"""The course's environments, registered with gymnasium under the ``rlcourse/`` namespace.

>>> import gymnasium as gym, rlcourse
>>> env = gym.make("rlcourse/RandomWalk-v0")
"""
from gymnasium.envs.registration import register

from rlcourse.envs.bandits import BanditEnv, BernoulliBandits, GaussianBandits
from rlcourse.envs.random_walk import RandomWalkEnv

__all__ = ["BanditEnv", "BernoulliBandits", "GaussianBandits", "RandomWalkEnv"]

register(id="rlcourse/Bandit-v0", entry_point="rlcourse.envs.bandits:BanditEnv",
         max_episode_steps=1000)
register(id="rlcourse/RandomWalk-v0", entry_point="rlcourse.envs.random_walk:RandomWalkEnv")
