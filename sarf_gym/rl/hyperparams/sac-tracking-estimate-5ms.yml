# rl-baselines3-zoo format. SAC on ppo-tracking-estimate-5ms.yml's formulation (a decision every 5 ms, the
# disturbance estimate, the wide family, 3 s episodes; the reward scaled to about 1 a step, as SAC does not
# normalise it), 32 batched arms, two gradient steps of 512 per step of the arms, the rate annealed, 2 M agent
# steps: the probe experiments/rate/sac-rate5-estimate.yml (docs/tried.md#tried-rate). About 13 minutes a seed here.
# sarf-train --algo sac --hyperparams sac-tracking-estimate-5ms --batched --seed N --eval-freq 500000
ScaraRRP-v0:
  n_timesteps: 2000000
  policy: MlpPolicy
  n_envs: 32
  env_kwargs:
    scenario: randomised
    reference: random-sines-wide  # offsets over -1 to 2 instead of 0.3 to 1.3
    horizon: 3.0  # 3 s episodes instead of 5: 1.7x the starts, and so the reaches, per agent step
    reference_start_share: 0.25  # instead of 0.5: more reaches per agent step
    reward: log
    reward_sigma: 0.003
    reward_scale: 0.2  # about 1 a step: SAC and TD3 do not normalise rewards
    reward_weights: {position: 1.0, velocity: 0.0, torque: 0.0, increment: 5.0, variation: 2.0, acceleration_variation: 1.0}
    tracking_features: true
    observe_previous_action: true
    observe_velocity_change: true  # one frame of memory: q' minus the previous decision's observed q'
    observe_disturbance_estimate: true  # that frame read with the nominal model: the disturbance's estimate
    feature_scales: [0.005, 0.05]  # the zoomed errors 4x finer
  env_wrapper:
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 5  # a decision every 5 ms (docs/tried.md#tried-rate)
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  buffer_size: 1000000
  batch_size: 512
  learning_starts: 10000
  gamma: 0.99
  tau: 0.01
  train_freq: 1
  gradient_steps: 2  # per step of the 32 arms: each transition sampled about 32 times
  learning_rate: lin_3e-4
  policy_kwargs: "dict(net_arch=[64, 64])"
