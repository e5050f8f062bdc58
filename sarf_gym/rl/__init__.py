"""Reinforcement learning with Stable-Baselines3: the only subpackage that imports SB3 or torch.

- :mod:`~sarf_gym.rl.sb3_agent`: :class:`~sarf_gym.rl.sb3_agent.SB3Agent`, a trained model as an agent of
  the benchmark (``SB3Agent.load(path, env=env)``); :mod:`~sarf_gym.rl.agent_files`: the saved agent's
  files (JSON, safetensors and a manifest of their sha256), read without unpickling anything, and the
  conversion of SB3's pickled ones (``python -m sarf_gym.rl.agent_files convert DIR``).
- :mod:`~sarf_gym.rl.training`: ``sarf-train`` (:func:`~sarf_gym.rl.training.train`), rl-baselines3-zoo
  YAML files in :file:`sarf_gym/rl/hyperparams/`.
- :mod:`~sarf_gym.rl.sweep`: ``sarf-sweep``, hyperparameter searches as Ray Tune trials;
  :mod:`~sarf_gym.rl.cluster`: the Ray glue.
- Training helpers: :mod:`~sarf_gym.rl.wrappers` (action repeat, residual RL), :mod:`~sarf_gym.rl.vec_env`
  (the batched env as an SB3 ``VecEnv``), :mod:`~sarf_gym.rl.action_maps`, :mod:`~sarf_gym.rl.exploration`,
  :mod:`~sarf_gym.rl.smoothness`.

Importing this package imports none of them (nor SB3 or torch).
"""
