# rl-baselines3-zoo format: python -m rl_zoo3.train --algo td3 --env ScaraRRP-v0 --gym-packages sarf_gym -conf sarf_gym/rl/hyperparams/td3.yml
ScaraRRP-v0:
  n_timesteps: 100000
  policy: MlpPolicy
  n_envs: 1
  env_kwargs:
    scenario: paper-disturbed
    start: random
  env_wrapper:
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 10
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  noise_type: normal
  noise_std: 0.1
  learning_rate: 0.001
  buffer_size: 100000
  batch_size: 256
  learning_starts: 1000
  gamma: 0.98
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
