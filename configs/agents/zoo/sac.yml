# GENERATED from configs/agents/sac.yaml by `python agents/make_zoo_configs.py`;
# do not edit: edit that file and regenerate (tests/test_rl_zoo.py fails while this
# file is out of date). rl-baselines3-zoo hyperparameters for heave_gym: one block per
# env id, the default block merged in; plain YAML (no code strings). Train with
#   python -m rl_zoo3.train --algo sac --env HeaveCrane-ScenarioC-v0 \
#       --gym-packages heave_gym --conf-file configs/agents/zoo/sac.yml

HeaveCrane-ScenarioA-v0:
  batch_size: 256
  buffer_size: 300000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: 4
  learning_rate: 0.00073
  learning_starts: 2000
  n_envs: 16
  n_timesteps: 4000000
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.0
    net_arch: [64, 64]
  tau: 0.02
  train_freq: 1
  use_sde: true

HeaveCrane-ScenarioB-v0:
  batch_size: 256
  buffer_size: 300000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: 4
  learning_rate: 0.00073
  learning_starts: 2000
  n_envs: 16
  n_timesteps: 4000000
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.0
    net_arch: [64, 64]
  tau: 0.02
  train_freq: 1
  use_sde: true

HeaveCrane-ScenarioC-v0:
  batch_size: 256
  buffer_size: 300000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: 4
  learning_rate: 0.00073
  learning_starts: 2000
  n_envs: 16
  n_timesteps: 4000000
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.0
    net_arch: [64, 64]
  tau: 0.02
  train_freq: 1
  use_sde: true

HeaveCrane-SeaState-v0:
  batch_size: 256
  buffer_size: 300000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: 4
  learning_rate: 0.00073
  learning_starts: 2000
  n_envs: 16
  n_timesteps: 4000000
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.0
    net_arch: [64, 64]
  tau: 0.02
  train_freq: 1
  use_sde: true

HeaveCrane-Vessel-v0:
  batch_size: 256
  buffer_size: 300000
  ent_coef: auto
  gamma: 0.99
  gradient_steps: 4
  learning_rate: 0.00073
  learning_starts: 2000
  n_envs: 16
  n_timesteps: 4000000
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -3.0
    net_arch: [64, 64]
  tau: 0.02
  train_freq: 1
  use_sde: true
