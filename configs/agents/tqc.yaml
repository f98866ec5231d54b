# TQC (sb3-contrib) hyperparameters for heave_gym, keyed by env id (rl-baselines3-zoo layout:
# one file per algorithm; plain YAML values, no code). agents/train.py merges the `default:`
# block with the env id's block key by key (as the zoo's `<<:` merge), then --hyperparams.
# Keys besides TQC's constructor arguments: policy, n_envs (rows of the batched env),
# n_timesteps (default budget).

# Source: rl-baselines3-zoo hyperparams/tqc.yml, `HalfCheetahBulletEnv-v0` ("# Tuned"),
# adapted:
# - gamma 0.99 instead of 0.98: a horizon of 100 steps (2 s at 50 Hz) spans more than one
#   payload swing (1.27 s).
# - n_envs 4 (the zoo: 1) with train_freq 2 and gradient_steps 8, as the SAC config: one
#   gradient step per transition, updates interleaved with collection.
# - net_arch [64, 64] (the zoo: [400, 300]): cheaper gradient steps on one core, as for SAC.
# - no TimeFeatureWrapper (the zoo's env_wrapper): the observation holds the reference and
#   its rate already, and the reward does not depend on the time left.
# - TQC's own defaults for the critics (n_critics 2, n_quantiles 25,
#   top_quantiles_to_drop_per_net 2), as the zoo's entry.
# - n_timesteps 4e6, the same for every algorithm: the protocol's env-step cap
#   (docs/protocol.md §2); the binding budget is 480 s of one core (--time-limit 480).
# Measured (issue 15, before the reward change of tests/test_reward.py, so returns on the
# old scale): scenario A, 8 min of training on one core each (two trainings side by side,
# torch/OMP/numba at one thread), evaluated deterministically on seeds 1000-1004, where the
# analytic baseline returns 894 and the zero action 615:
#   TQC not measured yet; this config follows the SAC one that was (SAC: 85 k steps, 963).
# Not tuned on this env.
default:
  policy: MlpPolicy
  n_envs: 4
  n_timesteps: 4000000
  learning_rate: 7.3e-4
  buffer_size: 300000
  batch_size: 256
  ent_coef: auto
  gamma: 0.99
  tau: 0.02
  train_freq: 2
  gradient_steps: 8
  learning_starts: 10000
  use_sde: true
  policy_kwargs:
    log_std_init: -3.0
    net_arch: [64, 64]

# Scenario A (hold [1, 1] m, payload released from 45°; 20 s = 1000 steps): the default.
HeaveCrane-ScenarioA-v0: {}

# Scenario B (straight line, 14 s = 700 steps): the default.
HeaveCrane-ScenarioB-v0: {}

# Scenario C (hold a global point on a 0.15 m, 0.2 Hz heave; 30 s = 1500 steps): the default.
HeaveCrane-ScenarioC-v0: {}

# SeaState (JONSWAP heave, random payload angle; 60 s = 3000 steps): the default.
HeaveCrane-SeaState-v0: {}

# Vessel (surge, heave and pitch of a vessel; 60 s = 3000 steps; the MRU pose in the
# observation): the default, as SeaState.
HeaveCrane-Vessel-v0: {}
