# rl-baselines3-zoo format. TD3 with the tracking formulation of sac-tracking.yml and the best trial of the
# equal-budget search (agents/models/sweeps/tracking-td3.json: [256, 256], noise 0.2, tau 0.01, gamma 0.99,
# learning rate 4.6e-4; 0.045 on the search's objective at 100 k steps, the committed [64, 64] config 1.14),
# trained 300 k agent steps: twice SAC's, since its curve still fell at 150 k (7e-3 on paper-disturbed,
# one probe). TD3's rollouts run away from the reference at low noise (docs/tried.md#tried-tuning).
# sarf-train --algo td3 --hyperparams td3-tracking --batched --seed N
ScaraRRP-v0:
  n_timesteps: 300000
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
  learning_rate: 0.0004626362841475585
  buffer_size: 300000
  batch_size: 256
  learning_starts: 5000
  gamma: 0.99
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"
