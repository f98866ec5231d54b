# SAC hyperparameters for heave_gym, keyed by env id (rl-baselines3-zoo layout: one file per
# algorithm; plain YAML values, no code). agents/train.py merges the `default:` block with the
# env id's block key by key (as the zoo's `<<:` merge), then --hyperparams over both.
# Keys besides SAC's constructor arguments: policy, n_envs (rows of the batched env),
# n_timesteps (default budget).

# Source: rl-baselines3-zoo hyperparams/sac.yml, `HalfCheetahBulletEnv-v0` ("# Tuned", the
# zoo's pybullet-defaults for continuous control), adapted:
# - gamma 0.99 instead of 0.98: a horizon of 100 steps (2 s at 50 Hz) spans more than one
#   payload swing (1.27 s), 50 steps would not.
# - n_envs 16 (the zoo: 1) with train_freq 1 and gradient_steps 4: every vector step (16
#   transitions, one compiled batch) 4 gradient steps, one per 4 env steps, the ratio of
#   issue 31's probe. Until issue 31 the config took n_envs 4, train_freq 2, gradient_steps 8
#   (one gradient step per transition, the zoo's): nearly all of a run's CPU went into
#   gradient steps and the 480-s budget bought few env steps (below).
# - learning_starts 2000 instead of 10 000: the warm-up is uniform random actions (gSDE is not
#   used in it), 125 vector steps of 16 rows.
# - net_arch [64, 64] instead of the zoo's [400, 300]: a gradient step of the small nets is
#   several times cheaper on one core (issue 15: 85 k vs 47 k steps in 8 min with [256, 256],
#   and it learned more).
# - n_timesteps 4e6, the same for every algorithm: the protocol's env-step cap
#   (docs/protocol.md §2); the binding budget is 480 s of one core's CPU (--cpu-budget 480).
# Measured (issue 31, the reward of docs/protocol.md §3; scenario A, seed 0, --cpu-budget 480
# --threads 1, torch/OMP/numba at one thread, the two runs one after the other on a 2-core
# machine that other jobs kept at a load of 5-12; evaluated deterministically every 10 000 /
# 20 000 env steps on seeds 500-504, where the analytic baseline returns 23 306 with a
# residual swing of 0.173°):
#   n_envs 4, train_freq 2, gradient_steps 8, learning_starts 10 000 (before): 137 140 env
#     steps in 480 CPU s (286 per CPU s); return / residual swing at the last evaluation
#     22 915 / 0.25°, best 22 915 / 0.176°; median over the evaluations of 240-480 CPU s
#     22 756 / 0.25°.
#   this config: 457 424 env steps in 480 CPU s (953 per CPU s, 3.3x); last 18 857 / 2.4°,
#     best 22 454 / 0.211°; median over 240-480 CPU s 21 029 / 0.96°. Ahead up to 160 CPU s
#     (median return 17 446 against 6 889), behind and less steady after (dips to 2 980 at
#     320 k steps): equal or better learning curves are NOT shown on this seed.
#   The final models on the 20 held-out seeds 1000-1019 (heave-gym evaluate): before
#     22 801 / 0.353°, this config 17 800 / 2.88° (caught in a dip), analytic 23 301 / 0.177°,
#     lqr-kf 23 390 / 0.081°.
#   benchmarks/sac_throughput.py (steady state past learning_starts, the two alternated in
#   one process, 2 rounds of 20 CPU s, load 2.6-5): 288 and 1073 env steps per CPU s, 3.7x.
#   Resumed to --cpu-budget 540, this config's run continued from 457 424 steps and 481 CPU s
#   to 523 776 and 541 (its best residual swing, 0.166° at 497 k steps, below analytic's).
# Three seeds each (issue 31, second round; the shipped sac_A_s0-2 against the former config
# with --hyperparams n_envs=4 train_freq=2 gradient_steps=8 learning_starts=10000 --eval-freq
# 10000, runs/ of `heave-gym curves ... --at 120 240 360 480`, the former runs on a machine
# with 4-6 processes on its 2 cores: 121 156-137 740 env steps in 481 CPU s, against
# 486 080-545 152 for this config, 3.5-4.5x):
#   evaluation return at 120 / 240 / 360 / 480 CPU s, mean [min, max] over the seeds: this
#     config 16 526 / 18 092 / 13 806 [0.8, 22 314] / 20 396 [17 758, 22 444]; before
#     16 424 / 15 927 / 22 279 / 20 670 [18 056, 22 120]; best so far at 480 s: 21 203
#     [19 102, 22 478] against 22 374 [22 194, 22 644] (before: evaluated 2.5x as often);
#   the best models on validation seeds 600-619 (neither training rows nor held out;
#     analytic 0.178 deg, return 23 302): this config 0.121 / 1.81 / 0.509 deg residual swing
#     (returns 22 474 / 19 020 / 22 030), before 0.248 / 0.455 / 0.129 deg (22 367 / 22 137 /
#     22 640).
# So at equal CPU this config is level at 480 s and ahead at 240 s, but less steady across
# seeds (one run caught in a collapse at 360 s, one best model at 1.8 deg): equal or better
# learning curves are NOT shown. A lower learning rate or a larger batch for the late curve
# are the next measurements.
default:
  policy: MlpPolicy
  n_envs: 16
  n_timesteps: 4000000
  learning_rate: 7.3e-4
  buffer_size: 300000
  batch_size: 256
  ent_coef: auto
  gamma: 0.99
  tau: 0.02
  train_freq: 1
  gradient_steps: 4
  learning_starts: 2000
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

# The residual action mode (env_kwargs action_mode: residual, e.g. sac_residual_SeaState):
# merged over the env id's block, key by key (heave_gym.rl.hyperparameters; docs/training.md,
# "Residual RL"). As the literature sets residual RL up (issue 31; Silver et al. 2018,
# Residual Policy Learning; Johannink et al. 2019, Residual Reinforcement Learning for Robot
# Control), so that the untrained agent is its base controller and learns from there:
# - zero_init: the actor's mean layer starts at zero weights and bias: the deterministic action
#   is exactly 0, the agent reproduces its base (tests/test_residual.py).
# - use_sde_at_warmup: the warm-up acts with the (zero-mean) policy and its gSDE noise, not
#   uniformly in [-1, 1] (which was ±0.1 m/s of random correction for 10 000 steps).
# - log_std_init -3: measured, the gSDE noise of the zero-initialised 64-64 actor is 0.026 of
#   the action's range (median over A's and SeaState's base rollouts; -4: 0.0096), 1.3 mm/s
#   at analytic.yaml's residual_speed_limit, against the 2-8 mm/s RMS corrections lqr-kf makes
#   to the paper's law after 2 s (benchmarks/residual_scale.py).
# - ent_coef 0.01, fixed: SAC's "auto" adapts it to the target entropy -2, far above the
#   entropy of this small noise (about -4), so it grew at once: with auto_0.01 it rose from
#   0.01 to 1.16 within 8 000 steps of the burn-in's end, and the agent trained 8 min on
#   randomised A left 1.35° residual q4 on nominal A (held-out seeds 1000-1004; base 0.18°);
#   fixed at 0.01, 0.61°. Still worse than its base (docs/training.md, "Residual RL").
# - actor_burn_in 20000: env steps (warm-up included) in which only the critic learns
#   (heave_gym.rl.residual.ResidualSAC): 10 000 critic gradient steps on the base's own
#   transitions before the actor moves.
# - normalize {norm_obs: false, norm_reward: true}, batch_size 1024, gamma 0.98: SB3's
#   VecNormalize scales the training reward by the running std of the discounted return (the
#   observations and the saved agent are untouched); a 4x larger batch averages the critic's
#   gradient over more transitions; gamma 0.98 (a horizon of 50 steps, 1 s, against 100)
#   leaves the critic smaller values to resolve. A residual changes a SeaState episode's
#   return by a few per mille (analytic: 2975 per episode on seeds 500-504), and without these
#   the critic did not resolve it. Measured on SeaState, seed 0, 480 CPU s each, evaluated
#   every 10 000 steps on seeds 500-504 (docs/training.md, "Residual RL"):
#     before (shipped until then, 3 seeds, every 25 000 steps): all 64 evaluations after the
#       burn-in below the base, by 1-213 per episode;
#     norm_reward alone: 333 744 steps; of the 25 evaluations from 100 000 steps on 13 above
#       the base (by up to 2.45), the rest up to 12.3 below; its best model on the
#       validation seeds 600-619 (neither training rows nor held out): RMS payload error
#       8.1 +- 1.8 mm against analytic's 8.6 +- 1.9 mm;
#     this block: 210 896 steps; 7 of 13 above (up to 4.2, its last), up to 12.1 below; best
#       model on seeds 600-619: 7.6 +- 1.7 mm. One seed each: the choice between the two is
#       not settled by it.
residual:
  zero_init: true
  use_sde: true
  use_sde_at_warmup: true
  learning_starts: 10000
  actor_burn_in: 20000
  ent_coef: 0.01
  normalize: {norm_obs: false, norm_reward: true}
  batch_size: 1024
  gamma: 0.98
  policy_kwargs:
    log_std_init: -3.0
    net_arch: [64, 64]
