# Probe (docs/tried.md#tried-integral): td3-tracking.yml (the equal-budget search's best trial: [256, 256], noise 0.2, tau 0.01,
# gamma 0.99) at 150 k agent steps and a learning rate of 4.6e-4.
# Seed 0. sarf-train --algo td3 --hyperparams experiments/rl/td3-256.yml --batched --seed 0 --eval-freq 25000 --no-progress-bar --out DIR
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
  noise_type: normal
  noise_std: 0.2
  target_policy_noise: 0.2
  tau: 0.01
  learning_rate: 0.00046
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"
