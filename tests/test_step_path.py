"""Issue 13: the fused compiled step (``CraneTask.advance``, one compiled call per control step)
and the fast info dict give what the checked path gives (the physics to rounding, see
``ROUNDING``; types, keys, flags and counts exactly): the separate calls
(``CraneTask.step_checked``: the action checks, ``CraneBatch.step``, post_step, step_outcome)
and an info dict built field by field from the task's arrays. The single env, the vector env
and the SB3 adapter are each run against a twin stepped through the checked path, with random
actions (some outside the box, float32 and float64), through episode ends and resets."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import heave_gym  # noqa: F401  (registers the ids)
from _compare import assert_identical
from heave_gym.envs import HeaveCraneEnv, HeaveCraneVectorEnv
from heave_gym.envs import task as task_module
from heave_gym.envs.layouts import COST_TERMS, REWARD_TERMS, TRUTH, T
from heave_gym.envs.task import CraneTask
from heave_gym.model.layout import P_BETA, S_QD
from heave_gym.sim.simulator import NonFiniteStateError, PhysicalBoundsError

PHYSICS_HZ = 1000.0  # explicit, so that a change of the default does not change the twins
# The fused step runs its own compiled copy of the kernel (numba links the kernel into
# env_step's module), the checked path the kernel's own compilation. With fast-math flags the
# two rounded a last bit differently, depending on which of them numba compiled afresh and
# which it loaded from its cache (1 ulp of the payload rate in the kinematic tier); the kernels
# now compile with IEEE arithmetic (heave_gym.model._jit), and this tolerance stays as the
# bound on that rounding. Types, keys, flags, counts and the episode ends compare exactly.
ROUNDING = 1e-12
SCENARIOS = ("HeaveCrane-ScenarioA-v0", "HeaveCrane-ScenarioC-v0", "HeaveCrane-SeaState-v0",
             "HeaveCrane-Vessel-v0")  # fmt: skip
STEPS = 300


def reference_info(task: CraneTask, row: int, clipped: bool, energy: float) -> dict[str, Any]:
    """The single env's info for ``row``, field by field from the task's arrays (the keys and
    value types docs/architecture.md's info table names: floats, arrays, dicts of floats)."""
    info: dict[str, Any] = {}
    for field in TRUTH:
        start = getattr(T, field.name)
        values = task.truth[row, start : start + field.width].copy()
        info[field.name] = float(values[0]) if field.width == 1 else values
    info["reward_terms"] = {t.name: float(task.terms[row, k]) for k, t in enumerate(REWARD_TERMS)}
    info["cost"] = float(np.sum(task.costs[row]))
    info["cost_terms"] = {t.name: float(task.costs[row, k]) for k, t in enumerate(COST_TERMS)}
    info["action_clipped"] = clipped
    info["n_actions_clipped"] = int(task.clipped_actions[row])
    info["supply_energy"] = energy
    return info


def checked_single_step(
    env: HeaveCraneEnv, action: Any
) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
    """What ``HeaveCraneEnv.step`` returned before the fused step: the checked path."""
    task = env.task
    result = task.step_checked(action)
    clipped = bool(result["action_clipped"][0])
    info = reference_info(task, 0, clipped, float(result["supply_energy"][0]))
    return (
        task.observation[0].copy(),
        float(result["reward"][0]),
        bool(result["terminated"][0]),
        bool(result["truncated"][0]),
        info,
    )


def checked_reset(env: HeaveCraneEnv, seed: int | None = None) -> tuple[np.ndarray, dict]:
    """``HeaveCraneEnv.reset`` with the reference info (no randomisation in these tests)."""
    obs, _ = env.reset(seed=seed)
    return obs, reference_info(env.task, 0, False, 0.0)


def random_action(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Actions in [-1.3, 1.3] (some rows clipped), float32 or float64 at random."""
    action = rng.uniform(-1.3, 1.3, shape)
    return action.astype(np.float32) if rng.random() < 0.5 else action


def unusual_layout(action: np.ndarray, step: int) -> np.ndarray:
    """``action`` with the same values, now and then in an array the direct compiled call
    must not take: strided, big-endian, read-only (each is a different numba type)."""
    if step % 5 == 1:
        return np.repeat(action, 2)[::2]  # not contiguous
    if step % 5 == 3:
        return action.astype(action.dtype.newbyteorder(">"))
    if step % 10 == 4:
        action = action.copy()
        action.flags.writeable = False
    return action


@pytest.mark.parametrize("env_id", SCENARIOS)
@pytest.mark.parametrize("model", ["hydraulic", "kinematic"])
@pytest.mark.parametrize("action_mode", ["valve", "toolpoint_velocity"])
def test_single_env_fused_step_is_the_checked_step(
    env_id: str, model: str, action_mode: str
) -> None:
    settings = {"model": model, "action_mode": action_mode, "physics_hz": PHYSICS_HZ}
    fused = gym.make(env_id, **settings).unwrapped
    checked = gym.make(env_id, **settings).unwrapped
    assert isinstance(fused, HeaveCraneEnv) and isinstance(checked, HeaveCraneEnv)
    rng = np.random.default_rng(13)
    assert_identical(fused.reset(seed=5), checked_reset(checked, 5), "reset")
    scale = 0.3 if action_mode == "valve" else 1.0  # valve mode: keep the episode going
    ends = 0
    for step in range(STEPS):
        action = (random_action(rng, fused.action_space.shape) * scale).astype(np.float32)
        if step % 7 == 0:
            action = action.astype(np.float64) * 4.0  # clipped, float64
        action = unusual_layout(action, step)
        ours = fused.step(action)
        assert_identical(ours, checked_single_step(checked, action), f"step {step}", ROUNDING)
        if ours[2] or ours[3]:
            ends += 1
            where = f"reset after step {step}"
            assert_identical(fused.reset(), checked_reset(checked), where, ROUNDING)
    assert fused.task.clipped_actions[0] > 0  # the clipping was exercised
    # the actions took env_step's compiled functions (per dtype and dimensions) without the
    # dispatch, which would compile the kernel for both tiers
    assert {dtype for dtype, _ in fused.task._step_entries} == {
        np.dtype(np.float32),
        np.dtype(np.float64),
    }


def test_residual_mode_and_checked_actions_take_the_same_path() -> None:
    """The residual mode (its baseline law runs in Python between clip and kernel) and actions
    that are not float arrays (lists, ints) go through the action checks into the same step."""
    settings = {"action_mode": "residual", "physics_hz": PHYSICS_HZ}
    fused = gym.make("HeaveCrane-ScenarioC-v0", **settings).unwrapped
    checked = gym.make("HeaveCrane-ScenarioC-v0", **settings).unwrapped
    assert_identical(fused.reset(seed=1), checked_reset(checked, 1), "reset")
    rng = np.random.default_rng(2)
    for step in range(100):
        action: Any = rng.uniform(-1.2, 1.2, 2)
        if step % 3 == 1:
            action = action.tolist()
        elif step % 3 == 2:
            action = np.array([1, -1])  # int64: the checked path converts it
        assert_identical(
            fused.step(action), checked_single_step(checked, action), f"{step}", ROUNDING
        )


def test_returned_observation_and_info_do_not_change_with_later_steps() -> None:
    env = gym.make("HeaveCrane-ScenarioC-v0", physics_hz=PHYSICS_HZ)
    obs, info = env.reset(seed=0)
    kept = [(obs, obs.copy(), info["q"], info["q"].copy())]
    for _ in range(5):
        obs, _, _, _, info = env.step(np.full(2, 0.5, np.float32))
        kept.append((obs, obs.copy(), info["q"], info["q"].copy()))
    for obs, obs_then, q, q_then in kept:
        np.testing.assert_array_equal(obs, obs_then)
        np.testing.assert_array_equal(q, q_then)
    assert not np.array_equal(kept[0][0], kept[-1][0])  # the crane did move


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.array([np.nan, 0.0], np.float32), "expected finite values"),
        (np.array([0.0, np.inf]), "expected finite values"),
        (np.zeros(3, np.float32), r"action of shape \(3,\): expected \(2,\)"),
        (np.zeros((1, 2)), r"action of shape \(1, 2\): expected \(2,\)"),
        ({"a": 1}, "a dict"),
        (np.array(["a", "b"]), "values of dtype <U1"),
    ],
)
def test_bad_actions_raise_as_before_and_change_nothing(action: Any, message: str) -> None:
    env = gym.make("HeaveCrane-ScenarioC-v0", physics_hz=PHYSICS_HZ).unwrapped
    twin = gym.make("HeaveCrane-ScenarioC-v0", physics_hz=PHYSICS_HZ).unwrapped
    env.reset(seed=0)
    twin.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)
    with pytest.raises(ValueError, match=message):
        twin.task.step_checked(action)
    good = np.array([0.2, -0.1], np.float32)
    assert_identical(
        env.step(good), checked_single_step(twin, good), "after a bad action", ROUNDING
    )


def test_step_before_reset_raises_reset_needed() -> None:
    env = HeaveCraneEnv("A", physics_hz=PHYSICS_HZ)
    with pytest.raises(gym.error.ResetNeeded, match=r"the rows \[0\] have no episode"):
        env.step(np.zeros(2, np.float32))


def _blow_up(env: HeaveCraneEnv) -> str:
    env.reset(seed=0)
    env.task.batch.plant[0, P_BETA] = 1e13  # oil springs far too stiff for the 1 kHz step
    with pytest.raises(NonFiniteStateError) as info:
        for _ in range(10):
            env.step(np.array([0.5, -0.25, 0.125], np.float32))
    return f"{type(info.value).__name__}: {info.value}"


def test_physics_errors_carry_the_checked_paths_messages() -> None:
    """The fused step's NonFiniteStateError and PhysicalBoundsError are CraneBatch.step's,
    message for message, with the agent's action added."""

    def pair() -> tuple[HeaveCraneEnv, HeaveCraneEnv]:
        env = HeaveCraneEnv("A", action_mode="valve", physics_hz=PHYSICS_HZ)
        twin = HeaveCraneEnv("A", action_mode="valve", physics_hz=PHYSICS_HZ)
        twin.step = lambda action: checked_single_step(twin, action)  # type: ignore[method-assign]
        return env, twin

    fused, checked = pair()
    assert _blow_up(fused) == _blow_up(checked)
    messages = []
    for candidate in pair():
        candidate.reset(seed=0)
        candidate.task.batch.state[0, S_QD + 1] = 300.0  # rad/s: a knuckle beyond its bound
        with pytest.raises(PhysicalBoundsError) as info:
            candidate.step(np.zeros(3, np.float32))
        messages.append(str(info.value))
    assert messages[0] == messages[1]
    assert "beyond the bound" in messages[0] and "agent action [[0.0, 0.0, 0.0]]" in messages[0]


def _checked_vector(venv: HeaveCraneVectorEnv) -> HeaveCraneVectorEnv:
    venv.task.step = venv.task.step_checked  # type: ignore[method-assign]
    return venv


@pytest.mark.parametrize("model", ["hydraulic", "kinematic"])
def test_vector_env_fused_step_is_the_checked_step(model: str) -> None:
    """Through next-step autoresets (short episodes) and randomised rigs."""
    settings = {
        "num_envs": 5,
        "vectorization_mode": "vector_entry_point",
        "model": model,
        "physics_hz": PHYSICS_HZ,
        "max_episode_steps": 37,
        "randomize": True,
    }
    fused = gym.make_vec("HeaveCrane-SeaState-v0", **settings)
    checked = _checked_vector(gym.make_vec("HeaveCrane-SeaState-v0", **settings))
    assert_identical(fused.reset(seed=3), checked.reset(seed=3), "reset")
    rng = np.random.default_rng(4)
    for step in range(120):
        action = random_action(rng, (5, 2))
        assert_identical(fused.step(action), checked.step(action), f"step {step}", ROUNDING)


def test_sb3_adapter_fused_step_is_the_checked_step() -> None:
    pytest.importorskip("stable_baselines3")
    from heave_gym.sb3 import make_vec_env

    settings = {"physics_hz": PHYSICS_HZ, "max_episode_steps": 29, "model": "kinematic"}
    fused = make_vec_env("HeaveCrane-ScenarioC-v0", 4, seed=0, monitor=False, **settings)
    checked = make_vec_env("HeaveCrane-ScenarioC-v0", 4, seed=0, monitor=False, **settings)
    task = checked.task  # type: ignore[attr-defined]
    results: list[dict[str, Any]] = []
    task.step = lambda action: results.append(task.step_checked(action)) or results[-1]
    task.step_infos = lambda: [  # the reference infos
        reference_info(task, row, bool(results[-1]["action_clipped"][row]),
                       float(results[-1]["supply_energy"][row]))
        for row in range(task.n)
    ]  # fmt: skip
    assert_identical(fused.reset(), checked.reset(), "reset")
    rng = np.random.default_rng(6)
    for step in range(80):
        action = random_action(rng, (4, 2))
        assert_identical(fused.step(action), checked.step(action), f"step {step}", ROUNDING)
        assert_identical(fused.reset_infos, checked.reset_infos, f"reset infos {step}", ROUNDING)


def test_threaded_branch_is_the_checked_step(monkeypatch: pytest.MonkeyPatch) -> None:
    """A batch of PARALLEL_MIN_ROWS or more with more than one numba thread takes the threaded
    step (``_compiled.env_step_blocks``); its steps are the checked path's too."""
    from heave_gym.envs.drivers import DriverChoice
    from heave_gym.sim import simulator
    from heave_gym.sim.simulator import PARALLEL_MIN_ROWS

    monkeypatch.setattr(simulator, "get_num_threads", lambda: 2)
    n = PARALLEL_MIN_ROWS
    settings = {"num_envs": n, "vectorization_mode": "vector_entry_point",
                "physics_hz": PHYSICS_HZ, "max_episode_steps": 23}  # fmt: skip
    fused = gym.make_vec("HeaveCrane-ScenarioC-v0", **settings)
    # the threaded driver at every step, not the faster (with one real thread, the serial one)
    fused.unwrapped.task.drivers = DriverChoice(adaptive=False)
    checked = _checked_vector(gym.make_vec("HeaveCrane-ScenarioC-v0", **settings))
    calls = []
    kernel = simulator.kernel
    monkeypatch.setattr(  # the checked twin's threaded kernel
        kernel, "advance_parallel",
        lambda *args, driver=kernel.advance_parallel: calls.append("checked") or driver(*args),
    )  # fmt: skip
    monkeypatch.setattr(  # the fused env's threaded step
        task_module, "env_step_blocks",
        lambda *args, step=task_module.env_step_blocks: calls.append("fused") or step(*args),
    )  # fmt: skip
    assert_identical(fused.reset(seed=8), checked.reset(seed=8), "reset")
    rng = np.random.default_rng(9)
    for step in range(50):
        action = random_action(rng, (n, 2))
        assert_identical(fused.step(action), checked.step(action), f"step {step}", ROUNDING)
    # each twin took its threaded branch at every step
    assert calls.count("fused") == calls.count("checked") == 50


@pytest.mark.parametrize("fault", ["non-finite", "rate bound", "both"])
def test_threaded_step_raises_the_checked_paths_error(
    monkeypatch: pytest.MonkeyPatch, fault: str
) -> None:
    """The threaded step's blocks each check their rows; the error raised is the checked
    path's, message for message: a non-finite state anywhere before a joint rate beyond its
    bound (here in different blocks), and the failing rows' steps are left undone (the other
    blocks may complete theirs: the episode cannot continue either way)."""
    from heave_gym.envs.drivers import DriverChoice
    from heave_gym.sim import simulator
    from heave_gym.sim.simulator import PARALLEL_MIN_ROWS

    monkeypatch.setattr(simulator, "get_num_threads", lambda: 2)
    n = PARALLEL_MIN_ROWS
    settings = {"num_envs": n, "vectorization_mode": "vector_entry_point",
                "physics_hz": PHYSICS_HZ, "model": "hydraulic"}  # fmt: skip
    blown, fast = 1, n - 2  # rows of different blocks (a block per row at this size)
    outcome = []
    for venv in (gym.make_vec("HeaveCrane-ScenarioA-v0", **settings),
                 _checked_vector(gym.make_vec("HeaveCrane-ScenarioA-v0", **settings))):  # fmt: skip
        venv.unwrapped.task.drivers = DriverChoice(adaptive=False)  # the threaded step always
        venv.reset(seed=2)
        batch = venv.unwrapped.task.batch
        if fault in ("non-finite", "both"):
            batch.plant[blown, P_BETA] = 1e13  # oil springs far too stiff for the step
        if fault in ("rate bound", "both"):
            batch.state[fast, S_QD + 1] = 300.0  # rad/s: a knuckle beyond its bound
        with pytest.raises(NonFiniteStateError) as info:
            for _ in range(10):
                venv.step(np.full((n, 2), 0.5, np.float32))
        faulted = [row for row, kind in ((blown, "non-finite"), (fast, "rate bound"))
                   if fault in (kind, "both")]  # fmt: skip
        steps = venv.unwrapped.task.steps[faulted].tolist()
        outcome.append((type(info.value), str(info.value), steps))
    assert outcome[0] == outcome[1]
    expected = PhysicalBoundsError if fault == "rate bound" else NonFiniteStateError
    assert outcome[0][0] is expected
