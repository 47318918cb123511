# SAC hyperparameters in the RL Zoo format (keyed by env id).
Oculomotor/Saccade-v0:
  n_timesteps: !!float 3e5
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_starts: 5000
  buffer_size: 300000
  batch_size: 256
  learning_rate: !!float 3e-4
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs:
    action_mode: symmetric

Oculomotor/Fixation-v0:
  n_timesteps: !!float 2e5
  policy: MlpPolicy
  n_envs: 1
  normalize: "{'norm_obs': True, 'norm_reward': False}"
  learning_starts: 5000
  buffer_size: 300000
  batch_size: 256
  learning_rate: !!float 3e-4
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs:
    action_mode: symmetric
