# rl-baselines3-zoo format: python -m rl_zoo3.train --algo ppo_lstm --env ScaraRRP-v0 --gym-packages sarf_gym -conf sarf_gym/rl/hyperparams/ppo_lstm.yml
# ppo.yml with sb3-contrib's RecurrentPPO: an LSTM of 64 cells before each of the [64, 64] nets, its state carried
# from decision to decision within an episode (a memory of what the observation does not show).
ScaraRRP-v0:
  n_timesteps: 600000
  policy: MlpLstmPolicy
  n_envs: 4
  env_kwargs:
    scenario: paper-disturbed
    start: random
  env_wrapper:
    - sarf_gym.rl.wrappers.ActionRepeat:
        repeat: 10
  normalize: "{'norm_obs': True, 'norm_reward': True}"
  n_steps: 512
  batch_size: 128
  n_epochs: 10
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: 0.0003
  ent_coef: 0.0
  clip_range: 0.2
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0, lstm_hidden_size=64)"
