"""The course's environments, registered with gymnasium under the ``rlcourse/`` namespace.

>>> import gymnasium as gym, rlcourse
>>> env = gym.make("rlcourse/RandomWalk-v0")
"""
from gymnasium.envs.registration import register

from rlcourse.envs.baird import BairdEnv
from rlcourse.envs.bandits import BanditEnv, BernoulliBandits, GaussianBandits
from rlcourse.envs.gridworld import GridWorld4x4Env, GridWorld5x5Env
from rlcourse.envs.max_bias import MaxBiasEnv
from rlcourse.envs.random_walk import RandomWalkEnv
from rlcourse.envs.random_walk_1000 import RandomWalk1000Env
from rlcourse.envs.short_corridor import ShortCorridorEnv
from rlcourse.envs.windy_gridworld import WindyGridworldEnv

__all__ = ["BairdEnv", "BanditEnv", "BernoulliBandits", "GaussianBandits", "GridWorld4x4Env", "GridWorld5x5Env",
           "MaxBiasEnv", "RandomWalk1000Env", "RandomWalkEnv", "ShortCorridorEnv", "WindyGridworldEnv"]

register(id="rlcourse/Bandit-v0", entry_point="rlcourse.envs.bandits:BanditEnv",
         max_episode_steps=1000)
register(id="rlcourse/RandomWalk-v0", entry_point="rlcourse.envs.random_walk:RandomWalkEnv")
register(id="rlcourse/WindyGridworld-v0",
         entry_point="rlcourse.envs.windy_gridworld:WindyGridworldEnv")
register(id="rlcourse/MaxBias-v0", entry_point="rlcourse.envs.max_bias:MaxBiasEnv")
register(id="rlcourse/GridWorld4x4-v0", entry_point="rlcourse.envs.gridworld:GridWorld4x4Env",
         max_episode_steps=1000)
register(id="rlcourse/GridWorld5x5-v0", entry_point="rlcourse.envs.gridworld:GridWorld5x5Env",
         max_episode_steps=100)
register(id="rlcourse/ShortCorridor-v0", entry_point="rlcourse.envs.short_corridor:ShortCorridorEnv",
         max_episode_steps=10_000)
register(id="rlcourse/DynaMaze-v0", entry_point="rlcourse.envs.dyna_maze:DynaMazeEnv")
register(id="rlcourse/BlockingMaze-v0", entry_point="rlcourse.envs.dyna_maze:BlockingMazeEnv")
register(id="rlcourse/ShortcutMaze-v0", entry_point="rlcourse.envs.dyna_maze:ShortcutMazeEnv")
register(id="rlcourse/RandomWalk1000-v0", entry_point="rlcourse.envs.random_walk_1000:RandomWalk1000Env")
register(id="rlcourse/Baird-v0", entry_point="rlcourse.envs.baird:BairdEnv", max_episode_steps=1000)
