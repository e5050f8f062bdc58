# Probe (docs/tried.md#tried-rate): ppo-rate5-estimate-s3e3.yml (ppo-tracking-estimate-5ms's config) with a decision every 2 ms, gamma 0.996 and gae_lambda 0.98 (the same horizons in seconds).
# Seed 0. sarf-train --algo ppo --hyperparams experiments/rate/ppo-rate2-estimate.yml --batched --seed 0 --eval-freq 2000000 --no-progress-bar --out DIR
ScaraRRP-v0:
  n_timesteps: 10000000
  policy: MlpPolicy
  n_envs: 64
  env_kwargs:
    scenario: randomised
    reference: random-sines-wide  # offsets over -1 to 2 instead of 0.3 to 1.3
    horizon: 3.0  # 3 s episodes instead of 5: 1.7x the starts, and so the reaches, per agent step
    reference_start_share: 0.25  # instead of 0.5: more reaches per agent step
    reward: log
    reward_sigma: 0.003
    reward_weights: {position: 1.0, velocity: 0.0, torque: 0.0, increment: 5.0, variation: 2.0, acceleration_variation: 1.0}
    tracking_features: true
    observe_previous_action: true
    observe_velocity_change: true
    observe_disturbance_estimate: true
    feature_scales: [0.005, 0.05]
  env_wrapper:
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 2
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256  # x 64 envs = 16384 samples a rollout
  batch_size: 2048
  n_epochs: 10
  gamma: 0.996
  gae_lambda: 0.98
  learning_rate: lin_3e-4  # the zoo's linear schedule: 3e-4 decaying to 0 at the end of training
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
