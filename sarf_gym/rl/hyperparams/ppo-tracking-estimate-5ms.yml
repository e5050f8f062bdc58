# rl-baselines3-zoo format. ppo-tracking-64envs.yml with a decision every 5 ms, the disturbance estimate (the
# last decision's torque minus what the nominal arm needed for the motion it made: observe_disturbance_estimate),
# finer zoomed errors, reward_sigma 0.003 and 10 M agent steps; chosen by six one-seed probes on the decision rate,
# the estimate and the reward's scale (experiments/rate/, docs/tried.md#tried-rate). About 8 minutes a seed here.
# sarf-train --algo ppo --hyperparams ppo-tracking-estimate-5ms --batched --seed N --eval-freq 2000000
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
    reward_sigma: 0.003  # instead of 0.01: precision below 1e-3 rad pays 3x more
    reward_weights: {position: 1.0, velocity: 0.0, torque: 0.0, increment: 5.0, variation: 2.0, acceleration_variation: 1.0}
    tracking_features: true
    observe_previous_action: true
    observe_velocity_change: true  # one frame of memory: q' minus the previous decision's observed q'
    observe_disturbance_estimate: true  # that frame read with the nominal model: the disturbance's estimate
    feature_scales: [0.005, 0.05]  # the zoomed errors 4x finer
  env_wrapper:
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 5  # a decision every 5 ms (docs/tried.md#tried-rate)
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 256  # x 64 envs = 16384 samples a rollout (1.28 s of each env)
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99  # the same 0.5 s horizon as 0.98 at 10 ms
  gae_lambda: 0.95
  learning_rate: lin_3e-4  # the zoo's linear schedule: 3e-4 decaying to 0 at the end of training
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
