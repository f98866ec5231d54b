"""SAC's collection speed: env steps per CPU second of two hyperparameter sets, side by side.

Each configuration is the packaged ``configs/agents/sac.yaml`` for the env id with
``--hyperparams``-style overrides (``KEY=VALUE``, values read as YAML), built as ``heave-gym
train`` builds it (:func:`heave_gym.rl.hyperparameters.load_hyperparameters`, the batched SB3
env with lean infos). For each, SB3's ``learn`` runs first past ``learning_starts`` (not timed:
the uniform warm-up steps without gradient steps), then for ``--cpu-seconds`` of this process's
CPU time; the figure is the env steps of the timed part (all rows) per CPU second, which is
what a run's CPU budget (docs/protocol.md §2) buys once learning has started. The two configs
alternate ``--rounds`` times so that the machine's load affects them alike; medians.

Run it single-threaded (the protocol's setting), and on an idle core to quote a figure::

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/sac_throughput.py \\
        --old "n_envs=4 train_freq=2 gradient_steps=8 learning_starts=10000" \\
        --new ""

``--old`` defaults to the config shipped before issue 31 (n_envs 4, train_freq 2,
gradient_steps 8, learning_starts 10 000, gSDE) and ``--new`` to the packaged config as it is.
"""

from __future__ import annotations

import argparse
import os
import shlex
import statistics
import time
from collections.abc import Mapping
from typing import Any

OLD = "n_envs=4 train_freq=2 gradient_steps=8 learning_starts=10000 batch_size=256"
"""The SAC config shipped before issue 31 (item 4), as overrides of the packaged one."""


def _overrides(text: str) -> dict[str, Any]:
    from heave_gym.rl.common import parse_key_values

    return parse_key_values(shlex.split(text), "overrides")


def build(env_id: str, overrides: Mapping[str, Any], seed: int) -> Any:
    """A SAC model on the batched env with the packaged hyperparameters and ``overrides``."""
    from heave_gym.rl.hyperparameters import algorithm_kwargs, load_hyperparameters
    from heave_gym.sb3 import algorithm_class, make_vec_env

    hyper = load_hyperparameters("sac", env_id, overrides=overrides)
    venv = make_vec_env(env_id, int(hyper["n_envs"]), seed=seed, infos="lean")
    kwargs = algorithm_kwargs("sac", hyper, venv.action_space.shape[0])
    return algorithm_class("sac")(hyper["policy"], venv, seed=seed, device="cpu", **kwargs)


def steps_per_cpu_second(model: Any, cpu_seconds: float) -> tuple[float, int, float]:
    """Train ``model`` for ``cpu_seconds`` of this process's CPU time (past its warm-up);
    (env steps per CPU s, env steps, gradient steps per env step) of that part."""
    from stable_baselines3.common.callbacks import BaseCallback

    class Stop(BaseCallback):
        def _on_training_start(self) -> None:
            self.start = time.process_time()

        def _on_step(self) -> bool:
            return time.process_time() - self.start < cpu_seconds

    warm = int(model.learning_starts) + 2 * model.n_envs
    if model.num_timesteps < warm:
        model.learn(warm - model.num_timesteps, reset_num_timesteps=False)
    steps0, updates0 = model.num_timesteps, model._n_updates
    start = time.process_time()
    model.learn(10**9, callback=Stop(), reset_num_timesteps=False)
    spent = time.process_time() - start
    steps = model.num_timesteps - steps0
    return steps / spent, steps, (model._n_updates - updates0) / max(steps, 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="HeaveCrane-ScenarioA-v0", help="env id (default: A)")
    parser.add_argument("--old", default=OLD, help=f"overrides of config 1 (default: {OLD!r})")
    parser.add_argument("--new", default="", help="overrides of config 2 (default: none)")
    parser.add_argument("--cpu-seconds", type=float, default=20.0,
                        help="CPU s timed per config and round (default: %(default)s)")  # fmt: skip
    parser.add_argument("--rounds", type=int, default=2, help="alternations (default: 2)")
    args = parser.parse_args()
    import torch

    torch.set_num_threads(1)
    threads = {k: os.environ.get(k, "unset") for k in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS")}
    print(f"env {args.env}; torch threads {torch.get_num_threads()}; {threads}; load "
          f"{os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")  # fmt: skip
    configs = {"old": args.old, "new": args.new}
    models = {name: build(args.env, _overrides(text), seed=0) for name, text in configs.items()}
    rates: dict[str, list[float]] = {name: [] for name in configs}
    ratio: dict[str, float] = {}
    for round_ in range(args.rounds):
        for name, model in models.items():
            rate, steps, per_step = steps_per_cpu_second(model, args.cpu_seconds)
            rates[name].append(rate)
            ratio[name] = per_step
            print(f"round {round_ + 1} {name}: {steps} env steps, {rate:.0f} env steps/CPU s, "
                  f"{per_step:.3f} gradient steps per env step")  # fmt: skip
    for name, text in configs.items():
        model = models[name]
        print(f"{name} ({text or 'packaged config'}): n_envs {model.n_envs}, train_freq "
              f"{model.train_freq.frequency}, gradient_steps {model.gradient_steps}, batch "
              f"{model.batch_size}: median {statistics.median(rates[name]):.0f} env steps per "
              f"CPU s")  # fmt: skip
    speedup = statistics.median(rates["new"]) / statistics.median(rates["old"])
    print(f"new / old: {speedup:.2f}x env steps per CPU second; load {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
