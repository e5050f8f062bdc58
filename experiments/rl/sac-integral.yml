# Probe (docs/tried.md#tried-integral): sac-tracking.yml with the error integral (observe_error_integral, 1 s).
# Seed 0. sarf-train --algo sac --hyperparams experiments/rl/sac-integral.yml --batched --seed 0 --eval-freq 25000 --no-progress-bar --out DIR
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
    observe_error_integral: true
    error_integral_time: 1.0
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
