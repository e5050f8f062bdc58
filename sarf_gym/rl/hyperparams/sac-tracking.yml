# rl-baselines3-zoo format. SAC with the tracking formulation of ppo-tracking.yml (same env options), the
# reward scaled to about 1 per step (x0.2: SAC does not normalise rewards), 4 batched arms and one
# gradient step per env step of the 4 arms (1 per 4 transitions: the ratio measured in
# shared/design/rl-formulation.md's probe; see docs/tried.md#tried-rl).
# sarf-train --algo sac --hyperparams sac-tracking --batched --seed N
ScaraRRP-v0:
  n_timesteps: 150000
  policy: MlpPolicy
  n_envs: 4
  env_kwargs:
    scenario: randomised
    reward: log
    reward_sigma: 0.01
    reward_scale: 0.2
    reward_weights: {position: 1.0, velocity: 0.0, torque: 0.0, increment: 5.0}
    tracking_features: true
    observe_previous_action: true
  env_wrapper:
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 10
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.98
  tau: 0.01
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[64, 64])"
