"""Gymnasium environments of sarf-gym."""

from sarf_gym.envs.scara_rrp import ScaraRRPEnv

__all__ = ["ScaraRRPEnv"]
