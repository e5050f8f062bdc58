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
        # 5 s at the default 1 ms; the env also truncates at its own horizon
        max_episode_steps=5000,
    )
