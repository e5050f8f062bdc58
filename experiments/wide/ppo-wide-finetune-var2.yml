# Probe (docs/tried.md#tried-wide-smoothness): ppo-tracking-smooth.yml as a fine-tune: 300 k agent steps, learning rate lin_1e-4.
# Seed N. sarf-train --algo ppo --hyperparams experiments/wide/ppo-wide-finetune-var2.yml --batched --seed N --eval-freq 50000 --trained-agent agents/retired/ppo-tracking-wide/randomised/seedN --no-progress-bar --out DIR
ScaraRRP-v0:
  n_timesteps: 300000
  policy: MlpPolicy
  n_envs: 4
  env_kwargs:
    scenario: randomised
    reference: random-sines-wide  # offsets over -1 to 2 instead of 0.3 to 1.3
    horizon: 3.0  # 3 s episodes instead of 5: 1.7x the starts, and so the reaches, per agent step
    reward: log
    reward_sigma: 0.01
    reward_weights: {position: 1.0, velocity: 0.0, torque: 0.0, increment: 5.0, variation: 2.0}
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
  learning_rate: lin_1e-4  # the zoo's linear schedule: 1e-4 decaying to 0 at the end of the fine-tune
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0)"
