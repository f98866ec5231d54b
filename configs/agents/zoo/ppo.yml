# GENERATED from configs/agents/ppo.yaml by `python agents/make_zoo_configs.py`;
# do not edit: edit that file and regenerate (tests/test_rl_zoo.py fails while this
# file is out of date). rl-baselines3-zoo hyperparameters for heave_gym: one block per
# env id, the default block merged in; plain YAML (no code strings). Train with
#   python -m rl_zoo3.train --algo ppo --env HeaveCrane-ScenarioC-v0 \
#       --gym-packages heave_gym --conf-file configs/agents/zoo/ppo.yml
# Dropped policy_kwargs.activation_fn: 'ReLU' (every env id): rl_zoo3 passes a policy_kwargs mapping
#   to SB3 as it is, and SB3 needs a torch.nn class, which only a Python code string could give; the
#   zoo trains with SB3's default activation instead (Tanh for PPO's MlpPolicy) unless it is given
#   on the command line (agents/README.md, rl-baselines3-zoo).

HeaveCrane-ScenarioA-v0:
  batch_size: 512
  clip_range: 0.4
  ent_coef: 0.0
  gae_lambda: 0.9
  gamma: 0.99
  learning_rate: 3.0e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 20
  n_steps: 128
  n_timesteps: 4000000
  normalize: {gamma: 0.99, norm_obs: false, norm_reward: true}
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.0
    ortho_init: false
    net_arch:
      pi: [64, 64]
      vf: [64, 64]
  sde_sample_freq: 4
  use_sde: true
  vf_coef: 0.5

HeaveCrane-ScenarioB-v0:
  batch_size: 512
  clip_range: 0.4
  ent_coef: 0.0
  gae_lambda: 0.9
  gamma: 0.99
  learning_rate: 3.0e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 20
  n_steps: 128
  n_timesteps: 4000000
  normalize: {gamma: 0.99, norm_obs: false, norm_reward: true}
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.0
    ortho_init: false
    net_arch:
      pi: [64, 64]
      vf: [64, 64]
  sde_sample_freq: 4
  use_sde: true
  vf_coef: 0.5

HeaveCrane-ScenarioC-v0:
  batch_size: 512
  clip_range: 0.4
  ent_coef: 0.0
  gae_lambda: 0.9
  gamma: 0.99
  learning_rate: 3.0e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 20
  n_steps: 128
  n_timesteps: 4000000
  normalize: {gamma: 0.99, norm_obs: false, norm_reward: true}
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.0
    ortho_init: false
    net_arch:
      pi: [64, 64]
      vf: [64, 64]
  sde_sample_freq: 4
  use_sde: true
  vf_coef: 0.5

HeaveCrane-SeaState-v0:
  batch_size: 512
  clip_range: 0.4
  ent_coef: 0.0
  gae_lambda: 0.9
  gamma: 0.99
  learning_rate: 3.0e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 20
  n_steps: 256
  n_timesteps: 4000000
  normalize: {gamma: 0.99, norm_obs: false, norm_reward: true}
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.0
    ortho_init: false
    net_arch:
      pi: [64, 64]
      vf: [64, 64]
  sde_sample_freq: 4
  use_sde: true
  vf_coef: 0.5

HeaveCrane-Vessel-v0:
  batch_size: 512
  clip_range: 0.4
  ent_coef: 0.0
  gae_lambda: 0.9
  gamma: 0.99
  learning_rate: 3.0e-05
  max_grad_norm: 0.5
  n_envs: 64
  n_epochs: 20
  n_steps: 256
  n_timesteps: 4000000
  normalize: {gamma: 0.99, norm_obs: false, norm_reward: true}
  policy: MlpPolicy
  policy_kwargs:
    log_std_init: -2.0
    ortho_init: false
    net_arch:
      pi: [64, 64]
      vf: [64, 64]
  sde_sample_freq: 4
  use_sde: true
  vf_coef: 0.5
