# rl-baselines3-zoo format. A PPO residual of 5 % of the torque limit on smc-sat (the base at 1 kHz, the
# residual ramped linearly to each new value over its 10 ms hold: ramp, docs/tried.md#tried-residual), with features
# zoomed on small errors (0.002 rad, 0.05 rad/s), the log reward at sigma 1e-3, 80 % of the starts near the
# reference, 16 batched arms.
# sarf-train --algo ppo --hyperparams ppo-residual-smc-sat --batched --seed N
ScaraRRP-v0:
  n_timesteps: 400000
  policy: MlpPolicy
  n_envs: 16
  env_kwargs:
    scenario: randomised
    reference_start_share: 0.8
    reward: log
    reward_sigma: 0.001
    reward_weights: {position: 1.0, velocity: 0.0, torque: 0.0, increment: 2000.0}  # 5 on the residual: (0.05 da)^2 x 2000 = 5 da^2
    tracking_features: true
    feature_scales: [0.002, 0.05]
  env_wrapper:
    - sarf_gym.rl.wrappers.ResidualAction:
        base: smc-sat
        scale: 0.05
        ramp: true  # not a step: 42 -> 1.1 reversals/s on smc-sat, paper-disturbed, 5 seeds (docs/tried.md#tried-residual)
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 10
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 128
  batch_size: 256
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0003
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
