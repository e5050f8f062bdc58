"""sarf-gym: the RRP SCARA arm of "Sequential Adaptive RBF-Fuzzy Variable Structure Control Applied to
Robotics Systems" as a Gymnasium benchmark for classical adaptive robust control and RL.

``import sarf_gym`` registers ``ScaraRRP-v0``::

    import gymnasium as gym
    import sarf_gym

    env = gym.make("ScaraRRP-v0", scenario="paper-disturbed")
"""

from gymnasium.envs.registration import register, registry

from sarf_gym.plant import PAPER_PLANT, ScaraPlant
from sarf_gym.scenarios import SCENARIOS, ScaraRRPConfig, make_config, scenario_names

__version__ = "0.1.0"

__all__ = ["ScaraPlant", "PAPER_PLANT", "ScaraRRPConfig", "SCENARIOS", "make_config", "scenario_names"]

if "ScaraRRP-v0" not in registry:
    register(
        id="ScaraRRP-v0",
        entry_point="sarf_gym.envs.scara_rrp:ScaraRRPEnv",
        vector_entry_point="sarf_gym.envs.scara_rrp_vector:ScaraRRPVectorEnv",
        # no max_episode_steps: the env truncates itself at its horizon (5 s, 5000 steps by default), the
        # one source of truth, so that horizon= lengthens or shortens the episode and the divergence
        # penalty counts the steps really left. A max_episode_steps given to gym.make adds Gymnasium's
        # TimeLimit on top (it can only cut the episode earlier; use horizon= instead).
        max_episode_steps=None,
    )
