"""Training and evaluation of Stable-Baselines3 agents: ``heave-gym train``
(:mod:`heave_gym.rl.train`) and ``heave-gym evaluate`` (:mod:`heave_gym.rl.evaluate`); Minari
datasets of demonstrations, ``heave-gym dataset`` (:mod:`heave_gym.rl.datasets`, extra
``datasets``), and a behaviour-cloned start (:mod:`heave_gym.rl.bc`).

``heave-gym evolve`` (:mod:`heave_gym.rl.evolution`) trains structured policies by CMA-ES
instead (the ``es`` extra, no Stable-Baselines3).

The SB3 commands need the ``rl`` extra (``pip install "heave_gym[rl]"``). The thin scripts
``agents/train.py`` and ``agents/evaluate.py`` of a source checkout call these modules.
"""
