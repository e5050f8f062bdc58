# rl-baselines3-zoo format. TD3 with the tracking formulation and budget of sac-tracking.yml, and its learning
# rate 3e-4 (at the zoo default 1e-3 two seeds ended at 0.66 and 0.25 on paper-disturbed: notes/rl.md).
# Exploration noise 0.3 of the action range (was 0.1): TD3's rollouts run away from the reference at low
# noise (its training data spread 5-11 rad against SAC's 0.3-1); after 100 k agent steps, seed 0, the search's
# objective was 5.0 at noise 0.02, 1.14 at 0.1, 0.19 at 0.3 (notes/tuning.md).
# sarf-train --algo td3 --hyperparams td3-tracking --batched --seed N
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
    - sarf_gym.wrappers.ActionRepeat:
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
