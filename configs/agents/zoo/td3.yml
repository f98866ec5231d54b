# GENERATED from configs/agents/td3.yaml by `python agents/make_zoo_configs.py`;
# do not edit: edit that file and regenerate (tests/test_rl_zoo.py fails while this
# file is out of date). rl-baselines3-zoo hyperparameters for heave_gym: one block per
# env id, the default block merged in; plain YAML (no code strings). Train with
#   python -m rl_zoo3.train --algo td3 --env HeaveCrane-ScenarioC-v0 \
#       --gym-packages heave_gym --conf-file configs/agents/zoo/td3.yml

HeaveCrane-ScenarioA-v0:
  buffer_size: 200000
  gamma: 0.99
  gradient_steps: 8
  learning_rate: 0.001
  learning_starts: 10000
  n_envs: 4
  n_timesteps: 4000000
  noise_std: 0.1
  noise_type: normal
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
  train_freq: 2

HeaveCrane-ScenarioB-v0:
  buffer_size: 200000
  gamma: 0.99
  gradient_steps: 8
  learning_rate: 0.001
  learning_starts: 10000
  n_envs: 4
  n_timesteps: 4000000
  noise_std: 0.1
  noise_type: normal
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
  train_freq: 2

HeaveCrane-ScenarioC-v0:
  buffer_size: 200000
  gamma: 0.99
  gradient_steps: 8
  learning_rate: 0.001
  learning_starts: 10000
  n_envs: 4
  n_timesteps: 4000000
  noise_std: 0.1
  noise_type: normal
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
  train_freq: 2

HeaveCrane-SeaState-v0:
  buffer_size: 200000
  gamma: 0.99
  gradient_steps: 8
  learning_rate: 0.001
  learning_starts: 10000
  n_envs: 4
  n_timesteps: 4000000
  noise_std: 0.1
  noise_type: normal
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
  train_freq: 2

HeaveCrane-Vessel-v0:
  buffer_size: 200000
  gamma: 0.99
  gradient_steps: 8
  learning_rate: 0.001
  learning_starts: 10000
  n_envs: 4
  n_timesteps: 4000000
  noise_std: 0.1
  noise_type: normal
  policy: MlpPolicy
  policy_kwargs:
    net_arch: [64, 64]
  train_freq: 2
