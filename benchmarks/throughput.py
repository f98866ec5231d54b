"""Throughput: the physics kernel, and the environments through ``gym.make``/``make_vec``.

Part 1, the kernel: for each model tier, one rig and batches of 64 and 1024 rigs are advanced
through :class:`heave_gym.sim.simulator.CraneBatch` (Python call overhead included) with
open-loop valve commands (``valve`` mode) and with the inner servo layers running
(``toolpoint_velocity`` mode), on the paper's scenario C heave (0.15 m at 0.2 Hz): µs per 20 ms
control step and the real-time factor.

Part 2, single environments side by side through ``gym.make`` (all of Gymnasium's default
wrappers), zero actions, in one run and alternated round by round so that the machine's load
affects them alike: ``HeaveCrane-ScenarioC-v0`` on both model tiers,
``HeaveCrane-SeaState-v0`` (a heave of 64 wave components) on the full model, ``CartPole-v1`` (the
pure-Python floor) and MuJoCo's ``InvertedDoublePendulum-v5`` (from the optional ``bench``
extra, ``pip install -e ".[bench]"``; skipped with a note when MuJoCo is missing): µs per step
and simulated time per wall time (each env's own step length).

Part 3, batches: env-steps per second of scenario C through
``gym.make_vec(..., vectorization_mode="vector_entry_point")`` and through the SB3 ``VecEnv``
adapter (:func:`heave_gym.sb3.make_vec_env`, without its ``VecMonitor``), N = 256 by default,
random actions; numba's threads on every core unless ``NUMBA_NUM_THREADS`` says otherwise.

Part 4, a profile of one single-env step of each tier: the physics kernel alone, the fused
compiled call around it, the step's return (observation, scalars, info dict), the rest of the
env's step and Gymnasium's wrappers (µs and share); and of one step of the hydraulic
``make_vec`` batch: its threaded kernel alone against the whole step (wall time, ms), with the
step time that 150 000 env-steps/s would need.

Part 5, a shared machine: ``make_vec`` of N = 256 hydraulic rows of scenario C, zero actions,
beside 0, 1 and 2 busy processes (each a Python loop spinning on one core, started for its case
and stopped after it), with three drivers alternated round by round: the serial one
(``numba.set_num_threads(1)``), the threaded one always (``DriverChoice(adaptive=False)``, the
behaviour before issue 26) and the default adaptive choice (``heave_gym.envs.drivers``), each
env keeping its choice from round to round and given one round to settle at each load, not
counted; then issue 26's targets: the default never more
than 10 % below the serial driver beside one or two busy processes, and at least 150 000
env-steps/s with none (read it only when the load printed beside it says the machine is
otherwise idle). Not in ``all``: it loads the machine on purpose.

Last, issue 13's speed targets against this run's figures of parts 2 and 3 (met or not).

The machine's load (1-minute average, before and after), its core count and the thread
settings are printed with the tables. Figures are medians over repeats.

    python benchmarks/throughput.py                  # every part
    python benchmarks/throughput.py --part envs      # one part: kernel, envs, vector, profile
    python benchmarks/throughput.py --part loaded    # part 5 alone (never in "all")
    python benchmarks/throughput.py --quick          # fewer repeats

Real-time factor = simulated time / wall time, per rig for the single rig and summed over rows
for batches (rig-seconds per second). The machine is shared and noisy: read medians and ratios,
and pin one core (``taskset -c 0``) to quote a single-core figure.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np

import heave_gym  # noqa: F401  (registers the environments)
from heave_gym.params import load_rig
from heave_gym.sim.simulator import PHYSICS_RATE, CraneBatch

CONTROL_PERIOD = 0.02  # s
POSE = (1.1, 1.0, 0.15, 0.2)  # rad, rad, m, rad: near scenario A's hold pose, payload swinging


def _batch(tier: str, n: int, physics_rate: float | None) -> CraneBatch:
    batch = CraneBatch(
        load_rig(), n=n, tier=tier, control_period=CONTROL_PERIOD, physics_rate=physics_rate
    )
    heave = SimpleNamespace(
        amplitude=np.array([0.15]), omega=np.array([2 * np.pi * 0.2]), phase=np.array([0.0])
    )
    for row in range(n):
        batch.reset_row(row, POSE)
        batch.set_heave(row, heave)
    return batch


def time_steps(
    tier: str, n: int, mode: str, steps: int, repeats: int, physics_rate: float | None
) -> float:
    """Median wall time of one control step of ``n`` rigs (s)."""
    batch = _batch(tier, n, physics_rate)
    rng = np.random.default_rng(0)
    if mode == "valve":
        commands = 0.05 * rng.standard_normal((steps, n, 3))
    else:
        commands = np.zeros((steps, n, 3))
        commands[:, :, 0] = 0.02 * rng.standard_normal((steps, n))
    batch.step(commands[0], mode)  # compile / warm caches
    samples = []
    for _ in range(repeats):
        for row in range(n):
            batch.reset_row(row, POSE)
        start = time.perf_counter()
        for k in range(steps):
            batch.step(commands[k], mode)
        samples.append((time.perf_counter() - start) / steps)
    return statistics.median(samples)


SINGLE_ENVS = (
    ("HeaveCrane-ScenarioC-v0", {"model": "hydraulic"}, "heave_gym C, hydraulic"),
    ("HeaveCrane-ScenarioC-v0", {"model": "kinematic"}, "heave_gym C, kinematic"),
    # 64 wave components: the base motion's share of a step
    ("HeaveCrane-SeaState-v0", {"model": "hydraulic"}, "heave_gym SeaState, hydraulic"),
    ("CartPole-v1", {}, "CartPole-v1"),
    ("InvertedDoublePendulum-v5", {}, "MuJoCo InvertedDoublePendulum-v5"),
)


def _step_length(env: gym.Env) -> float:
    """Simulated seconds per step of a Gymnasium env (s)."""
    base = env.unwrapped
    for name in ("control_period", "dt", "tau"):
        value = getattr(base, name, None)
        if value is not None:
            return float(value)
    task = getattr(base, "task", None)
    if task is not None:
        return 1.0 / float(task.control_hz)
    raise AttributeError(f"{base!r} has no step length (dt, tau or control_period)")


def _timer(env: gym.Env, steps: int) -> Callable[[], float]:
    """A function that times ``steps`` zero-action steps of ``env`` (s per step), resetting
    at episode ends as a training loop would."""
    action = np.zeros(env.action_space.shape, env.action_space.dtype)
    if isinstance(env.action_space, gym.spaces.Discrete):
        action = 0
    env.reset(seed=0)
    for _ in range(50):  # compile, warm caches
        if any(env.step(action)[2:4]):
            env.reset()

    def run() -> float:
        env.reset(seed=0)
        start = time.perf_counter()
        for _ in range(steps):
            result = env.step(action)
            if result[2] or result[3]:
                env.reset()
        return (time.perf_counter() - start) / steps

    return run


def single_envs(steps: int, rounds: int) -> dict[str, tuple[float, float]]:
    """Part 2: the single envs side by side, alternated round by round; returns each env's
    median (s per step, simulated s per wall s) by label."""
    timers: dict[str, Callable[[], float]] = {}
    lengths: dict[str, float] = {}
    for env_id, kwargs, label in SINGLE_ENVS:
        try:
            env = gym.make(env_id, **kwargs)
        except (gym.error.DependencyNotInstalled, ImportError) as error:
            print(f"{label}: skipped ({error}); pip install -e '.[bench]'")
            continue
        timers[label] = _timer(env, steps)
        lengths[label] = _step_length(env)
    samples: dict[str, list[float]] = {label: [] for label in timers}
    for _ in range(rounds):
        for label, run in timers.items():
            samples[label].append(run())
    header = f"{'env (gym.make, zero actions)':<34} {'step (s)':>9} {'µs/step':>9} {'sim/wall':>9}"
    print(header)
    print("-" * len(header))
    medians = {}
    for label, values in samples.items():
        per_step = statistics.median(values)
        medians[label] = (per_step, lengths[label] / per_step)
        print(
            f"{label:<34} {lengths[label]:>9.3f} {per_step * 1e6:>9.1f} "
            f"{lengths[label] / per_step:>8.0f}x"
        )
    return medians


def _vector_rates(
    makers: dict[str, Callable[[], Any]], n: int, steps: int, repeats: int
) -> dict[str, float]:
    """Median env-steps/s of each vector env ``makers`` builds over ``steps`` random steps (a
    Gymnasium vector env or an SB3 VecEnv: both reset without arguments and step an array),
    the envs alternated round by round so that the machine's load affects them alike."""
    envs = {label: make() for label, make in makers.items()}
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (steps, n, 2)).astype(np.float32)
    samples: dict[str, list[float]] = {label: [] for label in envs}
    for env in envs.values():
        env.reset()
        env.step(actions[0])  # compile / warm caches
    for _ in range(repeats):
        for label, env in envs.items():
            env.reset()
            start = time.perf_counter()
            for k in range(steps):
                env.step(actions[k])
            samples[label].append(steps * n / (time.perf_counter() - start))
    for env in envs.values():
        env.close()
    return {label: statistics.median(values) for label, values in samples.items()}


def vector_envs(n: int, steps: int, repeats: int) -> dict[tuple[str, str], float]:
    """Part 3: make_vec and the SB3 adapter on scenario C, both tiers; returns the median
    env-steps/s by (model, interface label)."""
    header = f"{'model':<10} {'interface':<40} {'env-steps/s':>12} {'vs make_vec':>12}"
    print(header)
    print("-" * len(header))
    env_id = "HeaveCrane-ScenarioC-v0"
    found = {}
    for model in ("hydraulic", "kinematic"):
        rates = {
            f"make_vec (N = {n})": lambda model=model: gym.make_vec(
                env_id, num_envs=n, vectorization_mode="vector_entry_point", model=model
            ),
        }
        try:
            from heave_gym.sb3 import make_vec_env
        except ImportError as error:  # the rl extra is missing
            print(f"SB3 adapter skipped ({error}); pip install -e '.[rl]'")
        else:
            rates[f"SB3 VecEnv adapter (N = {n})"] = lambda model=model: make_vec_env(
                env_id, n, seed=0, monitor=False, model=model
            )
            rates[f"SB3 adapter, lean infos (N = {n})"] = lambda model=model: make_vec_env(
                env_id, n, seed=0, monitor=False, model=model, infos="lean"
            )
        measured = _vector_rates(rates, n, steps, repeats)
        reference = measured[f"make_vec (N = {n})"]
        for label, rate in measured.items():
            found[model, label] = rate
            print(f"{model:<10} {label:<40} {rate:>12.0f} {rate / reference:>11.2f}x")
    return found


BUSY_LOOP = "while True: pass"
"""A competing busy process: one core's worth of pure-Python spinning."""


def loaded_vector(n: int, steps: int, rounds: int) -> dict[int, dict[str, float]]:
    """Part 5: env-steps/s of ``make_vec`` (``n`` hydraulic rows of scenario C, zero actions)
    beside 0, 1 and 2 busy processes, by driver (serial, threaded always, the default
    adaptive choice), medians of ``rounds`` alternated rounds of ``steps`` steps; returns
    them by number of busy processes."""
    import numba

    from heave_gym.envs.drivers import DriverChoice

    threads = numba.get_num_threads()
    if threads < 2:
        print(f"part 5 skipped: numba has {threads} thread (NUMBA_NUM_THREADS); it compares the "
              "threaded driver with the serial one")  # fmt: skip
        return {}
    labels = ("serial", "threaded always", "default (adaptive)")
    envs = {}
    for label in labels:
        env = gym.make_vec(
            "HeaveCrane-ScenarioC-v0", num_envs=n, vectorization_mode="vector_entry_point"
        )
        if label == "threaded always":
            env.unwrapped.task.drivers = DriverChoice(adaptive=False)  # type: ignore[attr-defined]
        envs[label] = env
    actions = np.zeros((n, 2), dtype=np.float32)

    def rate(label: str) -> float:
        numba.set_num_threads(1 if label == "serial" else threads)
        env = envs[label]
        env.reset(seed=0)
        start = time.perf_counter()
        for _ in range(steps):
            env.step(actions)
        return steps * n / (time.perf_counter() - start)

    header = (f"{'busy processes':<15} {'load':>5} " + " ".join(f"{label:>19}" for label in labels)
              + f" {'default / serial':>17}")  # fmt: skip
    print(f"make_vec, N = {n}, hydraulic, scenario C, zero actions: env-steps/s")
    print(header)
    print("-" * len(header))
    found: dict[int, dict[str, float]] = {}
    for label in labels:  # compile, load caches, first choices
        rate(label)
    for busy in (0, 1, 2):
        spinners = [subprocess.Popen([sys.executable, "-c", BUSY_LOOP]) for _ in range(busy)]
        try:
            time.sleep(0.5)  # the spinners running
            for label in labels:  # one round to settle: the adaptive choice sees the load
                rate(label)
            samples: dict[str, list[float]] = {label: [] for label in labels}
            for _ in range(rounds):
                for label in labels:
                    samples[label].append(rate(label))
            load = os.getloadavg()[0]
        finally:
            for spinner in spinners:
                spinner.kill()
                spinner.wait()
        found[busy] = {label: statistics.median(values) for label, values in samples.items()}
        ratio = found[busy]["default (adaptive)"] / found[busy]["serial"]
        print(f"{busy:<15} {load:>5.2f} "
              + " ".join(f"{found[busy][label]:>19.0f}" for label in labels)
              + f" {ratio:>16.2f}x")  # fmt: skip
    numba.set_num_threads(threads)
    for env in envs.values():
        env.close()
    print()
    header = f"{'target (issue 26)':<64} {'this run':>10} {'met':>4}"
    print(header)
    print("-" * len(header))
    for busy in (1, 2):
        ratio = found[busy]["default (adaptive)"] / found[busy]["serial"]
        print(f"{f'beside {busy} busy process(es): default >= 0.9 x serial':<64} "
              f"{ratio:>9.2f}x {'yes' if ratio >= 0.9 else 'no':>4}")  # fmt: skip
    idle = found[0]["default (adaptive)"]
    print(f"{'no busy process, idle 2 cores: default >= 150 000 env-steps/s':<64} {idle:>10.0f} "
          f"{'yes' if idle >= 150_000 else 'no':>4}")  # fmt: skip
    return found


def kernel_table(repeats: int, physics_rate: float | None) -> None:
    """Part 1: the kernel through CraneBatch.step, both tiers and modes, 1 to 1024 rigs."""
    rates = {tier: physics_rate or PHYSICS_RATE[tier] for tier in PHYSICS_RATE}
    print(
        "physics rate "
        + ", ".join(f"{tier} {rate:.0f} Hz" for tier, rate in rates.items())
        + f"; control period {CONTROL_PERIOD * 1e3:.0f} ms"
    )
    header = (
        f"{'tier':<10} {'mode':<19} {'rigs':>5} {'µs/step':>10} {'µs/rig-step':>12} {'RTF':>10}"
    )
    print(header)
    print("-" * len(header))
    for tier in ("hydraulic", "kinematic"):
        for mode in ("valve", "toolpoint_velocity"):
            for n in (1, 64, 1024):
                steps = max(20, 4000 // n)
                seconds = time_steps(tier, n, mode, steps, repeats, physics_rate)
                per_rig = seconds / n
                print(
                    f"{tier:<10} {mode:<19} {n:>5} {seconds * 1e6:>10.1f} "
                    f"{per_rig * 1e6:>12.2f} {CONTROL_PERIOD / per_rig:>10.0f}"
                )


def _alternated_medians(parts: dict[str, Callable[[], float]], rounds: int) -> dict[str, float]:
    """Median of each timing function in ``parts`` (each returns seconds per step) over
    ``rounds`` rounds, the parts alternated within each round, after one warm-up call each
    (compilation, caches)."""
    for run in parts.values():
        run()
    samples: dict[str, list[float]] = {label: [] for label in parts}
    for _ in range(rounds):
        for label, run in parts.items():
            samples[label].append(run())
    return {label: statistics.median(values) for label, values in samples.items()}


def step_profile(model: str, steps: int, rounds: int) -> None:
    """Part 4: where one step of ``gym.make("HeaveCrane-ScenarioC-v0", model=model)`` (zero
    actions) goes: the physics kernel alone (``kernel.advance`` on the env's own arrays), the
    fused compiled call around it (action, post-step bookkeeping, reward, cost, dispatch), the
    step's return (observation copy, scalars, the info dict), the rest of the env's ``step``
    and Gymnasium's default wrappers; each timed in its own loop (process CPU time), rounds
    alternated, medians."""
    from heave_gym.sim import kernel

    env = gym.make("HeaveCrane-ScenarioC-v0", model=model)
    base = env.unwrapped
    task = base.task  # type: ignore[attr-defined]
    batch = task.batch
    action = np.zeros(env.action_space.shape, np.float32)
    env.reset(seed=0)

    def loop(call: Callable[[], Any]) -> Callable[[], float]:
        def run() -> float:
            env.reset(seed=0)
            start = time.process_time()  # CPU time: the shared machine's other jobs drop out
            for _ in range(steps):
                call()
            return (time.process_time() - start) / steps

        return run

    def physics() -> None:
        kernel.advance(
            batch.state, batch.servo_state, batch.plant, batch.nominal, batch.gains,
            batch.heave_amp, batch.heave_omega, batch.heave_phase, batch.surge_pitch,
            batch.command, task.kernel_mode, batch.tier, batch.time, batch.dt, batch.n_sub,
            batch.diag, batch.sense, batch.noise_keys, batch.sensor_noise, batch.kernel_scratch(),
        )  # fmt: skip

    parts = {
        "gym.make(...).step": loop(lambda: env.step(action)),
        "HeaveCraneEnv.step (unwrapped)": loop(lambda: base.step(action)),
        "CraneTask.single_step": loop(lambda: task.single_step(action)),
        "CraneTask.advance (fused call)": loop(lambda: task.advance(action)),
        "kernel.advance alone": loop(physics),
    }
    us = {label: seconds * 1e6 for label, seconds in _alternated_medians(parts, rounds).items()}
    # steps ends no episode (scenario C runs 1500 steps), so each loop times steps alone
    rows = (
        ("physics kernel", us["kernel.advance alone"]),
        ("fused call around it", us["CraneTask.advance (fused call)"] - us["kernel.advance alone"]),
        (
            "observation copy, scalars, info dict",
            us["CraneTask.single_step"] - us["CraneTask.advance (fused call)"],
        ),
        (
            "rest of HeaveCraneEnv.step",
            us["HeaveCraneEnv.step (unwrapped)"] - us["CraneTask.single_step"],
        ),
        ("Gymnasium's wrappers", us["gym.make(...).step"] - us["HeaveCraneEnv.step (unwrapped)"]),
    )
    header = f"{f'one step of HeaveCrane-ScenarioC-v0, {model}':<48} {'µs':>7} {'share':>7}"
    print(header)
    print("-" * len(header))
    total = us["gym.make(...).step"]
    for label, value in rows:
        print(f"{label:<48} {value:>7.2f} {value / total:>6.0%}")
    print(f"{'total (gym.make step)':<48} {total:>7.2f}")


def batch_profile(n: int, steps: int, rounds: int) -> None:
    """Part 4, batch: one step of the hydraulic ``make_vec`` batch of scenario C (``n`` rows,
    random actions) against its threaded physics kernel alone (``CraneBatch.advance_kernel`` on
    the env's own arrays), wall time (the kernel runs on numba's threads), rounds alternated,
    medians; the rest is the threaded step's checks and post-step (``_compiled.
    env_step_blocks``, in the kernel's threads), the command and the infos."""
    env = gym.make_vec(
        "HeaveCrane-ScenarioC-v0", num_envs=n, vectorization_mode="vector_entry_point"
    )
    task = env.unwrapped.task  # type: ignore[attr-defined]
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.2, 0.2, (steps, n, 2)).astype(np.float32)

    def loop(call: Callable[[int], Any]) -> Callable[[], float]:
        def run() -> float:
            env.reset(seed=0)
            start = time.perf_counter()
            for k in range(steps):
                call(k)
            return (time.perf_counter() - start) / steps

        return run

    parts = {
        "step": loop(lambda k: env.step(actions[k])),
        "kernel": loop(lambda k: task.batch.advance_kernel(task.kernel_mode)),
    }
    medians = _alternated_medians(parts, rounds)
    env.close()
    step, kernel = medians["step"] * 1e3, medians["kernel"] * 1e3
    header = f"{f'one make_vec step, hydraulic, N = {n}':<48} {'ms':>7} {'share':>7}"
    print(header)
    print("-" * len(header))
    print(f"{'threaded physics kernel':<48} {kernel:>7.3f} {kernel / step:>6.0%}")
    print(
        f"{'the rest (checks, post-step, infos)':<48} {step - kernel:>7.3f} "
        f"{(step - kernel) / step:>6.0%}"
    )
    print(f"{'total':<48} {step:>7.3f}   ({n / step * 1e3:.0f} env-steps/s)")
    print(f"{'a step at 150 000 env-steps/s':<48} {n / 150.0:>7.3f}")


def targets_table(
    singles: dict[str, tuple[float, float]], batches: dict[tuple[str, str], float], n: int
) -> None:
    """Issue 13's speed targets against this run's medians of parts 2 and 3 (a target whose
    figures this run did not measure, e.g. MuJoCo missing, is left out)."""
    rows = []
    hydraulic = singles.get("heave_gym C, hydraulic")
    kinematic = singles.get("heave_gym C, kinematic")
    mujoco = singles.get("MuJoCo InvertedDoublePendulum-v5")
    if hydraulic:
        rows.append(("one env, full model: <= 20 us per step", f"{hydraulic[0] * 1e6:.1f} us",
                     hydraulic[0] <= 20e-6))  # fmt: skip
        if mujoco:
            ratio = hydraulic[1] / mujoco[1]
            rows.append(("sim/wall >= MuJoCo InvertedDoublePendulum-v5's", f"{ratio:.2f} of it",
                         ratio >= 1.0))  # fmt: skip
    if kinematic:
        rows.append(("one env, kinematic tier: <= 8 us per step", f"{kinematic[0] * 1e6:.1f} us",
                     kinematic[0] <= 8e-6))  # fmt: skip
    rate = batches.get(("hydraulic", f"make_vec (N = {n})"))
    if rate and n == 256:
        rows.append(("make_vec, N = 256, full model: >= 150 000 env-steps/s", f"{rate:.0f}",
                     rate >= 150_000))  # fmt: skip
    for label, infos in ((f"SB3 adapter, lean infos (N = {n})", "lean"),
                         (f"SB3 VecEnv adapter (N = {n})", "full")):  # fmt: skip
        sb3 = batches.get(("hydraulic", label))
        if rate and sb3:
            rows.append((f"SB3 adapter, {infos} infos: within 10 % of make_vec",
                         f"{sb3 / rate:.2f} of it", sb3 >= 0.9 * rate))  # fmt: skip
    if not rows:
        return
    header = f"{'target (issue 13)':<56} {'this run':>14} {'met':>4}"
    print(header)
    print("-" * len(header))
    for target, value, met in rows:
        print(f"{target:<56} {value:>14} {'yes' if met else 'no':>4}")


def _machine() -> str:
    threads = {v: os.environ.get(v, "unset") for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS")}
    return f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} (1-min average), " + ", ".join(
        f"{k}={v}" for k, v in threads.items()
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument(
        "--part",
        choices=("kernel", "envs", "vector", "profile", "loaded", "all"),
        default="all",
        help="what to time",
    )
    parser.add_argument(
        "--physics-rate", type=float, default=None, help="Hz (default: each tier's PHYSICS_RATE)"
    )
    parser.add_argument("--vector-n", type=int, default=256, help="rows of the vector envs")
    args = parser.parse_args()
    repeats = 3 if args.quick else 7
    print(f"machine: {_machine()}")
    if args.part in ("kernel", "all"):
        kernel_table(repeats, args.physics_rate)
        print()
    singles: dict[str, tuple[float, float]] = {}
    batches: dict[tuple[str, str], float] = {}
    if args.part in ("envs", "all"):
        singles = single_envs(steps=1000 if args.quick else 2000, rounds=repeats)
        print()
    if args.part in ("vector", "all"):
        batches = vector_envs(args.vector_n, steps=max(20, 40000 // args.vector_n), repeats=repeats)
        print()
    if args.part in ("profile", "all"):
        for model in ("hydraulic", "kinematic"):
            step_profile(model, steps=1000, rounds=repeats)
            print()
        batch_profile(args.vector_n, steps=max(20, 40000 // args.vector_n), rounds=repeats)
        print()
    if args.part == "loaded":
        loaded_vector(args.vector_n, steps=100, rounds=repeats)
        print()
    if singles or batches:
        targets_table(singles, batches, args.vector_n)
        print()
    print(f"machine at the end: {_machine()}")


if __name__ == "__main__":
    main()
