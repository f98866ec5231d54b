"""Training and evaluation of Stable-Baselines3 agents on heave_gym (``agents/README.md``).

:mod:`agents.train` (``heave-gym train``) trains PPO, SAC, TD3 or TQC with the
hyperparameters of ``configs/agents/<algo>.yaml`` on :func:`heave_gym.sb3.make_vec_env`, and
:mod:`agents.evaluate` (``heave-gym evaluate``) compares a saved agent with the analytic
baseline on chosen scenarios and seeds.
"""
