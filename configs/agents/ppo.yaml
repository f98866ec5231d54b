# PPO hyperparameters for heave_gym, keyed by env id (rl-baselines3-zoo layout: one file per
# algorithm; plain YAML values, no code). agents/train.py merges the `default:` block with the
# env id's block key by key (as the zoo's `<<:` merge), then --hyperparams over both.
# Keys besides PPO's constructor arguments: policy, n_envs (rows of the batched env),
# n_timesteps (default budget), normalize (VecNormalize, rewards only).

# Source: rl-baselines3-zoo hyperparams/ppo.yml, `HalfCheetahBulletEnv-v0` ("# Tuned", the
# zoo's pybullet-defaults for continuous control with smooth actuators), adapted:
# - gSDE exploration (use_sde, sde_sample_freq 4) kept: its noise is held for 4 steps
#   (80 ms at 50 Hz) instead of being white at the control rate, which a hydraulic crane with an
#   ≈ 7 Hz oil-spring mode (the boom's, 7.4 Hz measured) and an action-rate penalty in the
#   reward tolerate better.
# - normalize: the zoo normalises observations and rewards; here only rewards
#   (norm_obs false): the env scales every observation to about [-1, 1] already, and an agent
#   that needs observation statistics could not be evaluated or benchmarked from model.zip.
# - n_envs 64 (the zoo: 16): 64 rows of the batched env step in one compiled call, so one core
#   collects ≈ 6.7 k steps/s; n_steps 128 × 64 rows = 8192 steps per update (≈ 8 episodes of
#   scenario A, as before), batch_size 512 for 16 minibatches per epoch.
# - net_arch 64-64 for policy and value (the zoo: 256-256): cheaper updates on one core.
# - n_timesteps 4e6, the same for every algorithm: the protocol's env-step cap
#   (docs/protocol.md §2); the binding budget is 480 s of one core (--time-limit 480).
# Measured (issue 15, before the reward change of tests/test_reward.py, so returns on the
# old scale): scenario A, 8 min of training on one core each (two trainings side by side,
# torch/OMP/numba at one thread), evaluated deterministically on seeds 1000-1004, where the
# analytic baseline returns 894 and the zero action 615:
#   this config (n_envs 64, n_steps 128, batch 512, 64-64): 3.2 M steps, 957; the previous
#   one (n_envs 16, n_steps 512, batch 128, 256-256) at default threads: 82 k steps, -2619.
# Not tuned on this env.
default:
  policy: MlpPolicy
  n_envs: 64
  n_timesteps: 4000000
  normalize: {norm_obs: false, norm_reward: true}
  n_steps: 128
  batch_size: 512
  gamma: 0.99
  gae_lambda: 0.9
  n_epochs: 20
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  learning_rate: 3.0e-5
  clip_range: 0.4
  use_sde: true
  sde_sample_freq: 4
  policy_kwargs:
    log_std_init: -2.0
    ortho_init: false
    activation_fn: ReLU
    net_arch: {pi: [64, 64], vf: [64, 64]}

# Scenario A (hold [1, 1] m, payload released from 45°; 20 s = 1000 steps): the default.
HeaveCrane-ScenarioA-v0: {}

# Scenario B (straight line, 14 s = 700 steps): the default.
HeaveCrane-ScenarioB-v0: {}

# Scenario C (hold a global point on a 0.15 m, 0.2 Hz heave; 30 s = 1500 steps): the default.
HeaveCrane-ScenarioC-v0: {}

# SeaState (JONSWAP heave, random payload angle; 60 s = 3000 steps): the default, but
# n_steps 256 (× 64 rows = 16384 steps) so that an update still sees ≈ 5 episodes of these
# longer, more varied ones.
HeaveCrane-SeaState-v0:
  n_steps: 256

# Vessel (surge, heave and pitch of a vessel; 60 s = 3000 steps; the MRU pose in the
# observation): as SeaState, n_steps 256 for the same long, varied episodes.
HeaveCrane-Vessel-v0:
  n_steps: 256
