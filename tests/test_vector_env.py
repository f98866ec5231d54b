"""The vector env: ``gym.make_vec`` returns :class:`HeaveCraneVectorEnv`, whose row i is a
single :class:`HeaveCraneEnv` seeded ``s + i`` step for step, through episode ends and
Gymnasium's next-step autoreset (SB3's VecEnv adapter is a later issue, not tested here)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import heave_gym  # noqa: F401  (registers the ids)
from heave_gym.envs import HeaveCraneVectorEnv
from heave_gym.sim.simulator import PARALLEL_MIN_ROWS

# info keys compared row by row (the reward terms are compared term by term)
KEY_INFOS = (
    "time",
    "tool_point",
    "tool_point_ref",
    "tool_point_error",
    "pendulum_angle",
    "pendulum_rate",
    "platform_heave",
    "q",
    "qd",
    "pressures",
    "valve",
    "cost",
    "action_clipped",
)


def _make_vec(env_id: str, n: int, **kwargs: Any) -> HeaveCraneVectorEnv:
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)
    assert isinstance(venv, HeaveCraneVectorEnv)
    return venv


def _assert_same(actual: Any, desired: Any, where: str, exact: bool) -> None:
    if exact:
        np.testing.assert_array_equal(actual, desired, err_msg=where)
    else:  # the threaded driver's own compilation (a last-bit bound, heave_gym.model._jit)
        np.testing.assert_allclose(actual, desired, rtol=1e-12, atol=1e-15, err_msg=where)


def _check_row_info(
    vinfo: dict[str, Any], row: int, info: dict[str, Any], where: str, exact: bool = True
) -> None:
    for key in KEY_INFOS:
        assert vinfo[f"_{key}"][row], f"{where}: mask _{key}"
        _assert_same(vinfo[key][row], info[key], f"{where}: {key}", exact)
    for name, value in info["reward_terms"].items():
        _assert_same(
            vinfo["reward_terms"][name][row], value, f"{where}: reward_terms.{name}", exact
        )


def _compare(
    env_id: str, n: int, n_steps: int, seed: int, exact: bool = True, **kwargs: Any
) -> tuple[int, int, int]:
    """Run a vector env and n single envs side by side; return (terminations, truncations,
    autoresets) seen. Every step is compared exactly, or to 1e-12 relative (``exact`` False:
    the threaded driver against the serial one)."""
    venv = _make_vec(env_id, n, **kwargs)
    envs = [gym.make(env_id, **kwargs) for _ in range(n)]
    space = venv.observation_space
    vobs, vinfo = venv.reset(seed=seed)
    assert vobs in space
    for i, env in enumerate(envs):
        obs, info = env.reset(seed=seed + i)
        _assert_same(vobs[i], obs, f"reset row {i}", exact)
        _check_row_info(vinfo, i, info, f"reset row {i}", exact)
    rng = np.random.default_rng(seed)
    done = np.zeros(n, dtype=bool)
    counts = np.zeros(3, dtype=int)
    for t in range(n_steps):
        actions = rng.uniform(-0.4, 0.4, venv.action_space.shape).astype(np.float32)
        actions[rng.random(n) < 0.05] *= 4.0  # now and then an out-of-box action
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        assert vobs in space, f"step {t}"
        assert vobs.dtype == np.float32 and vobs.shape == (
            n,
            venv.single_observation_space.shape[0],
        )
        assert vrew.dtype == np.float64 and vrew.shape == (n,)
        assert vterm.dtype == np.bool_ and vtrunc.dtype == np.bool_
        for i, env in enumerate(envs):
            where = f"step {t} row {i}"
            if done[i]:
                # next-step autoreset: the row restarts (its action ignored), reward 0; the
                # single env continues its own generator as the row does
                obs, info = env.reset()
                reward, terminated, truncated = 0.0, False, False
                assert vinfo["time"][i] == 0.0, where
                counts[2] += 1
            else:
                obs, reward, terminated, truncated, info = env.step(actions[i])
                assert vinfo["n_actions_clipped"][i] == info["n_actions_clipped"], where
            _assert_same(vobs[i], obs, where, exact)
            _assert_same(vrew[i], reward, f"{where}: reward", exact)
            assert vterm[i] == terminated and vtrunc[i] == truncated, where
            _check_row_info(vinfo, i, info, where, exact)
            done[i] = terminated or truncated
            counts[0] += terminated
            counts[1] += truncated
    venv.close()
    venv.close()
    for env in envs:
        env.close()
    return int(counts[0]), int(counts[1]), int(counts[2])


def test_make_vec_returns_the_vector_env() -> None:
    venv = _make_vec("HeaveCrane-ScenarioC-v0", 3)
    single = gym.make("HeaveCrane-ScenarioC-v0")
    assert venv.num_envs == 3
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space.shape == (3, *single.observation_space.shape)
    assert venv.action_space.shape == (3, *single.action_space.shape)
    assert venv.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    # the registered limit is passed through (1500 steps of 20 ms = the 30 s duration)
    assert venv.task.max_steps == 1500
    venv.close()


@pytest.mark.parametrize("model", ["hydraulic", "kinematic"])
def test_rows_match_single_envs_through_terminations(model: str) -> None:
    # a tight error limit on scenario C ends episodes every few dozen steps
    terminated, _, autoresets = _compare(
        "HeaveCrane-ScenarioC-v0", 4, 300, seed=10, model=model, max_tool_point_error=0.08
    )
    assert terminated >= 4 and autoresets >= 4


def test_rows_match_single_envs_through_truncation() -> None:
    # scenario A at 10 Hz is 200 steps long
    terminated, truncated, autoresets = _compare(
        "HeaveCrane-ScenarioA-v0", 3, 260, seed=0, model="kinematic", control_hz=10
    )
    assert terminated == 0
    assert truncated == 3 and autoresets == 3


def test_rows_match_single_envs_on_the_threaded_kernel() -> None:
    n = PARALLEL_MIN_ROWS
    terminated, _, autoresets = _compare(
        "HeaveCrane-SeaState-v0",
        n,
        200,
        seed=100,
        exact=False,
        model="kinematic",
        action_mode="joint_velocity",
        max_tool_point_error=0.1,
    )
    assert terminated >= 1 and autoresets >= 1


def test_reset_seeds() -> None:
    venv = _make_vec("HeaveCrane-SeaState-v0", 3, model="kinematic")
    by_int, _ = venv.reset(seed=5)
    by_list, _ = venv.reset(seed=[5, 6, 7])
    np.testing.assert_array_equal(by_int, by_list)
    mixed, _ = venv.reset(seed=[5, None, 7])
    np.testing.assert_array_equal(mixed[[0, 2]], by_int[[0, 2]])
    assert not np.array_equal(mixed[1], by_int[1])  # row 1 continued its generator
    with pytest.raises(ValueError, match="one seed per sub-environment"):
        venv.reset(seed=[1, 2])
    venv.close()


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="num_envs"):
        HeaveCraneVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="render_mode"):
        HeaveCraneVectorEnv(num_envs=2, render_mode="rgb_array")
    venv = HeaveCraneVectorEnv(num_envs=2, model="kinematic")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"action of shape \(2, 3\)"):
        venv.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))
    venv.close()


def test_a_holding_crane_carries_no_subnormal_numbers() -> None:
    """A crane holding still lets its spool velocities and the drive's rate filter decay
    towards zero; below 1e-150 they are set to zero (heave_gym.model._jit.TINY), because
    arithmetic on subnormal numbers is ~100x slower (it doubled the step's cost)."""
    env = gym.make("HeaveCrane-ScenarioC-v0")
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    batch = env.unwrapped.task.batch
    for _ in range(300):
        env.step(action)
        for name in ("state", "sense"):
            values = np.abs(getattr(batch, name))
            assert not np.any((values > 0.0) & (values < 1e-150)), name
    assert np.any(batch.state == 0.0)  # some decayed state did reach zero


# --- the driver of a threaded batch (issue 26) -----------------------------------------------
def _driven(monkeypatch: pytest.MonkeyPatch, slow_threads: float) -> tuple[np.ndarray, int]:
    """The float64 states of a 16-row kinematic batch over 300 random steps where the threaded
    driver may run (``use_threads`` forced on, whatever NUMBA_NUM_THREADS is), its threaded step
    made ``slow_threads`` seconds slower (a thread kept off its core, as beside a busy
    process); and how many steps took the threaded driver."""
    import time as clock

    from heave_gym.envs import _compiled
    from heave_gym.envs import task as task_module

    real = _compiled.env_step_blocks
    calls = [0]

    def slowed(arrays: Any, tier: int) -> int:
        calls[0] += 1
        clock.sleep(slow_threads)
        return real(arrays, tier)

    monkeypatch.setattr(task_module, "use_threads", lambda n: True)
    monkeypatch.setattr(task_module, "env_step_blocks", slowed)
    venv = _make_vec("HeaveCrane-ScenarioC-v0", PARALLEL_MIN_ROWS, model="kinematic")
    rng = np.random.default_rng(7)
    venv.reset(seed=3)
    states = []
    for _ in range(300):
        venv.step(rng.uniform(-0.5, 0.5, venv.action_space.shape).astype(np.float32))
        states.append(venv.unwrapped.task.batch.state.copy())
    venv.close()
    return np.array(states), calls[0]


def test_a_slow_threaded_step_hands_the_batch_to_the_serial_driver(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Beside a busy process the threaded step waited for its slowest thread and ran at half
    the serial speed; the batch now times both drivers and keeps the faster (a few probe steps
    of the slower one), with the serial driver's bits at every step."""
    slow, threaded_steps = _driven(monkeypatch, slow_threads=0.003)
    assert threaded_steps <= 30, threaded_steps  # of 300: the first steps and two probes
    monkeypatch.setattr("heave_gym.envs.task.use_threads", lambda n: False)
    venv = _make_vec("HeaveCrane-ScenarioC-v0", PARALLEL_MIN_ROWS, model="kinematic")
    rng = np.random.default_rng(7)
    venv.reset(seed=3)
    for k in range(300):
        venv.step(rng.uniform(-0.5, 0.5, venv.action_space.shape).astype(np.float32))
        np.testing.assert_array_equal(venv.unwrapped.task.batch.state, slow[k], f"step {k}")
    venv.close()


def test_the_driver_choice_follows_the_load() -> None:
    """The choice driven by step times of a model machine: idle (threaded 1.7 ms, serial
    3.2 ms a step, N = 256 hydraulic as measured), then beside a busy process (threaded 7 ms,
    serial 3.5 ms), then idle again, 5000 steps each. In each phase the time is within 10 % of
    always taking that phase's faster driver; idle, within 2 %."""
    from heave_gym.envs.drivers import DriverChoice

    choice = DriverChoice()
    phases = [{True: 1.7e-3, False: 3.2e-3}, {True: 7.0e-3, False: 3.5e-3},
              {True: 1.7e-3, False: 3.2e-3}]  # fmt: skip
    jitter = np.random.default_rng(0)
    for k, times in enumerate(phases):
        spent = 0.0
        for _ in range(5000):
            threaded = choice.threaded
            seconds = times[threaded] * jitter.uniform(0.9, 1.1)
            choice.record(threaded, seconds)
            spent += seconds
        best = 5000 * min(times.values())
        assert spent <= (1.02 if k == 0 else 1.10) * best, (k, spent / best)
    assert choice.chosen_threaded and choice.switches >= 2
