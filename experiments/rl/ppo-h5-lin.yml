# Probe (docs/tried.md#tried-reach): ppo-tracking.yml with the learning rate lin_3e-4 (3e-4 decaying linearly to 0).
# Seed 0. sarf-train --algo ppo --hyperparams experiments/rl/ppo-h5-lin.yml --batched --seed 0 --eval-freq 100000 --timesteps 1000000 --no-progress-bar --out DIR
ScaraRRP-v0:
  n_timesteps: 450000
  policy: MlpPolicy
  n_envs: 4
  env_kwargs:
    scenario: randomised
    reward: log
    reward_sigma: 0.01
    reward_weights: {position: 1.0, velocity: 0.0, torque: 0.0, increment: 5.0}
    tracking_features: true
    observe_previous_action: true
  env_wrapper:
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 10
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: lin_3e-4  # zoo: 3e-4 decaying linearly to 0
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
