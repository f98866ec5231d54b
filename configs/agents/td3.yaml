# TD3 hyperparameters for heave_gym, keyed by env id (rl-baselines3-zoo layout: one file per
# algorithm; plain YAML values, no code). agents/train.py merges the `default:` block with the
# env id's block key by key (as the zoo's `<<:` merge), then --hyperparams over both.
# Keys besides TD3's constructor arguments: policy, n_envs (rows of the batched env),
# n_timesteps (default budget), noise_type and noise_std (the zoo's action noise).

# Source: rl-baselines3-zoo hyperparams/td3.yml, `HalfCheetahBulletEnv-v0` ("# Tuned"; the
# same values as its LunarLanderContinuous and Pendulum entries), adapted:
# - gamma 0.99 instead of 0.98: a horizon of 100 steps (2 s at 50 Hz) spans more than one
#   payload swing (1.27 s).
# - train_freq [1, episode] with gradient_steps -1 (the zoo) needs a single env; here n_envs 4,
#   train_freq 2, gradient_steps 8: as many gradient steps as transitions collected (8 every
#   2 vector steps), the zoo's ratio of one per transition, as the SAC config.
# - net_arch [64, 64] (the zoo: [400, 300]): cheaper gradient steps on one core, as for SAC.
# - no TimeFeatureWrapper (the zoo's env_wrapper): the observation holds the reference and
#   its rate already, and the reward does not depend on the time left.
# - n_timesteps 4e6, the same for every algorithm: the protocol's env-step cap
#   (docs/protocol.md §2); the binding budget is 480 s of one core (--time-limit 480).
# Measured (issue 15, before the reward change of tests/test_reward.py, so returns on the
# old scale): scenario A, 8 min of training on one core each (two trainings side by side,
# torch/OMP/numba at one thread), evaluated deterministically on seeds 1000-1004, where the
# analytic baseline returns 894 and the zero action 615:
#   TD3 not measured yet; this config follows the SAC one that was (64-64, n_envs 4,
#   train_freq 2, gradient_steps 8; SAC: 85 k steps, 963).
# Not tuned on this env.
default:
  policy: MlpPolicy
  n_envs: 4
  n_timesteps: 4000000
  gamma: 0.99
  buffer_size: 200000
  learning_starts: 10000
  noise_type: normal
  noise_std: 0.1
  train_freq: 2
  gradient_steps: 8
  learning_rate: 1.0e-3
  policy_kwargs:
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
