"""The task's per-step bookkeeping, compiled: measurements, observation, truth, reward, cost.

One call per control step for all rows, so the single env pays one dispatch instead of dozens
of small numpy operations. Every column is named by the tables of
:mod:`heave_gym.envs.layouts`: ``OBS`` (observation), ``T`` (truth), ``R`` (reward terms) and
``K`` (cost terms).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit, prange, types
from numba.experimental import structref

from heave_gym.envs.layouts import N_POSE_OBSERVATION, OBS, REWARD_TERMS, K, R, T, scaled
from heave_gym.model import sensors
from heave_gym.model._jit import NO_REFCOUNT
from heave_gym.model.kinematics import forward
from heave_gym.model.layout import (
    N_STATE,
    P_L1,
    P_L2,
    P_LAT_IMU,
    P_LAT_MRU,
    P_LC,
    P_SW_SENSING,
    S_PA,
    S_QD,
    S_U,
)
from heave_gym.model.platform import base_pose_at
from heave_gym.sim.kernel import (
    D_NONFINITE,
    D_RELIEF,
    D_SATURATION,
    D_STOP,
    D_SUPPLY_ENERGY,
    PARALLEL_BLOCKS,
    advance_tier,
    block_rows,
    joint_rates_exceed,
    scratch_size,
)

REF_HOLD = 0
REF_LINE = 1
TIMING_MINIMUM_JERK = 0
TIMING_TRAPEZOIDAL = 1


@njit(cache=True)
def reference(ref: np.ndarray, t: float) -> tuple[float, float, float, float]:
    """Global reference position and velocity at ``t`` (m, m/s).

    ``ref`` = (kind, x0, y0, x1, y1, hold_before, move_duration, timing, ramp_time). A line
    follows its timing law s(τ) from 0 to 1 over ``move_duration`` T (docs/model.md §12): the
    minimum-jerk law s = 10τ³ − 15τ⁴ + 6τ⁵ (τ = t'/T), or the trapezoidal velocity profile:
    constant acceleration for ``ramp_time`` t_r, constant speed 1/(T − t_r), constant
    deceleration for t_r.
    """
    if ref[0] == REF_HOLD:
        return ref[1], ref[2], 0.0, 0.0
    duration = ref[6]
    elapsed = min(max(t - ref[5], 0.0), duration)
    if ref[7] == TIMING_TRAPEZOIDAL:
        ramp = ref[8]
        speed = 1.0 / (duration - ramp)  # 1/s, the cruise rate of s
        accel = speed / ramp
        remaining = duration - elapsed
        if elapsed < ramp:
            s = 0.5 * accel * elapsed * elapsed
            ds = accel * elapsed
        elif remaining < ramp:
            s = 1.0 - 0.5 * accel * remaining * remaining
            ds = accel * remaining
        else:
            s = speed * (elapsed - 0.5 * ramp)
            ds = speed
    else:
        tau = elapsed / duration
        s = tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)
        ds = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / duration
    dx = ref[3] - ref[1]
    dy = ref[4] - ref[2]
    return ref[1] + s * dx, ref[2] + s * dy, ds * dx, ds * dy


@njit(cache=True)
def clip_and_scale(
    action: np.ndarray,
    scale: np.ndarray,
    clipped: np.ndarray,
    was_clipped: np.ndarray,
    command: np.ndarray,
) -> bool:
    """Clip the agent's ``action`` (N, dim) to [−1, 1] into ``clipped`` and scale it by
    ``scale`` (dim, physical units per unit action) into the kernel's ``command`` (N, 3;
    columns beyond dim zero); ``was_clipped`` (N) says which rows left the box. Returns False,
    leaving the buffers partly written, if a value is NaN or infinite."""
    n, dim = clipped.shape
    for i in range(n):
        flag = False
        for k in range(dim):
            value = float(action[i, k])
            if not math.isfinite(value):
                return False
            bounded = min(max(value, -1.0), 1.0)
            flag = flag or bounded != value
            clipped[i, k] = bounded
            command[i, k] = bounded * scale[k]
        for k in range(dim, 3):
            command[i, k] = 0.0
        was_clipped[i] = flag
    return True


@njit(cache=True)
def step_outcome(
    truth: np.ndarray,
    terms: np.ndarray,
    costs: np.ndarray,
    steps: np.ndarray,
    max_angle: float,
    max_error: float,
    max_steps: int,
    reward: np.ndarray,
    cost: np.ndarray,
    terminated: np.ndarray,
    truncated: np.ndarray,
) -> None:
    """Each row's reward and cost (the sums of its terms, in table order), ``terminated``
    (the payload angle beyond ``max_angle`` rad or the tool-point error beyond ``max_error``
    m) and ``truncated`` (``max_steps`` reached without terminating)."""
    for i in range(truth.shape[0]):
        ended = (
            abs(truth[i, T.pendulum_angle]) > max_angle or truth[i, T.tool_point_error] > max_error
        )
        terminated[i] = ended
        truncated[i] = steps[i] >= max_steps and not ended
        total = 0.0
        for k in range(terms.shape[1]):
            total += terms[i, k]
        reward[i] = total
        total = 0.0
        for k in range(costs.shape[1]):
            total += costs[i, k]
        cost[i] = total


STILLNESS_FROM = len(REWARD_TERMS)
"""Index, after one weight per reward term, of the time (s since the episode start) from which
the ``stillness`` bonus is paid: the scenario's ``residual_from`` (``CraneTask`` appends it)."""


@njit(cache=True, inline="always")
def post_step_work(n_obs: int) -> int:
    """Floats of :func:`post_step`'s scratch space for observations of ``n_obs`` entries: one
    row's physical observation values, then the state as the sensors see it."""
    return n_obs + N_STATE


@njit(cache=True, inline="always")
def _post_step_scratch(work: np.ndarray, n_obs: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`post_step`'s views of ``work``: the physical values of one row's observation
    (``n_obs``), then the state as the sensors see it (``N_STATE``)."""
    if work.shape[0] != post_step_work(n_obs):
        raise ValueError("post_step: work must hold post_step_work(n_obs) floats")
    return work[:n_obs], work[n_obs:]


@njit(cache=True, **NO_REFCOUNT)
def post_step(
    rows: np.ndarray,
    work: np.ndarray,
    state: np.ndarray,
    plant: np.ndarray,
    nominal: np.ndarray,
    heave_amp: np.ndarray,
    heave_omega: np.ndarray,
    heave_phase: np.ndarray,
    surge_pitch: np.ndarray,
    in_plane: np.ndarray,
    time: np.ndarray,
    keys: np.ndarray,
    steps: np.ndarray,
    imu_bias: np.ndarray,
    sensor_vec: np.ndarray,
    noise_on: bool,
    ref: np.ndarray,
    center: np.ndarray,
    scale: np.ndarray,
    bound: float,
    action: np.ndarray,
    previous_action: np.ndarray,
    weights: np.ndarray,
    scales: np.ndarray,
    diag: np.ndarray,
    cost_angle: float,
    sense: np.ndarray,
    dt: float,
    measurement: np.ndarray,
    obs: np.ndarray,
    truth: np.ndarray,
    terms: np.ndarray,
    costs: np.ndarray,
) -> None:
    """Fill measurement, observation, truth, reward-term and cost-term rows for ``rows``.

    Columns are those of :mod:`heave_gym.envs.layouts` (``O``, ``T``, ``R``, ``K``).
    ``sensor_vec`` holds one sensor vector per row (a randomised rig may differ), ``weights``
    one entry per reward term and then the stillness bonus's start (:data:`STILLNESS_FROM`),
    ``scales`` one entry per reward term. ``action`` is this step's clipped action and
    ``previous_action`` the one before (both (N, dim)); the observation carries ``action`` as
    its "previous action" entries. The sensors see the state their latencies ago
    (``sense``, the kernel's ring of past states at the physics step ``dt``, s; the platform's
    motion at ``t`` minus the MRU's latency). ``surge_pitch`` (N, 4, K) is the platform's surge
    and pitch as the kernel takes it; where ``in_plane`` (N,) is True the global reference maps
    to frame L through the measured pose (heave, surge, pitch; docs/model.md §7.3) and the
    observation ends with the measured pose, else through the measured heave alone (the paper).
    ``work`` is scratch space of :func:`post_step_work` floats (its contents do not matter):
    this function allocates nothing, so it runs without reference counting.
    """
    dim = action.shape[1]
    n_obs = obs.shape[1]
    values, seen = _post_step_scratch(work, n_obs)
    for r in range(rows.shape[0]):
        i = rows[r]
        x = state[i]
        t = time[i]
        motion = (heave_amp[i], heave_omega[i], heave_phase[i], surge_pitch[i])
        xb, xbd, z, zd, th, thd = base_pose_at(t, *motion)
        sensors.delayed_state(plant[i], sense[i], x, dt, seen)
        mx_true, mxd_true, mz_true, mzd_true, mth_true, mthd_true = xb, xbd, z, zd, th, thd
        imu_th = th
        sensing = plant[i, P_SW_SENSING] != 0.0
        if sensing and plant[i, P_LAT_MRU] > 0.0:
            t_mru = t - plant[i, P_LAT_MRU]
            mx_true, mxd_true, mz_true, mzd_true, mth_true, mthd_true = base_pose_at(t_mru, *motion)
        if in_plane[i] and sensing and plant[i, P_LAT_IMU] > 0.0:
            imu_th = base_pose_at(t - plant[i, P_LAT_IMU], *motion)[4]
        m = measurement[i]
        sensors.measure_row(
            seen, mz_true, mzd_true, mx_true, mxd_true, mth_true, mthd_true, imu_th, keys[i],
            steps[i], imu_bias[i], sensor_vec[i], noise_on, m,
        )  # fmt: skip
        rx, ry, rvx, rvy = reference(ref, t)
        # --- observation from measurements ---
        mz = m[sensors.M_HEAVE]
        mzd = m[sensors.M_HEAVE_RATE]
        px, py = forward(
            m[sensors.M_Q], m[sensors.M_Q + 1], m[sensors.M_Q + 2], nominal[P_L1], nominal[P_L2]
        )
        if in_plane[i]:
            # the global reference in frame L through the measured pose (docs/model.md eq. P4):
            # l = Rᵀ(θ) (r − r_O), l̇ = Rᵀ(θ) (ṙ − ṙ_O) + θ̇ (l_y, −l_x)
            mth = m[sensors.M_PITCH]
            mthd = m[sensors.M_PITCH_RATE]
            cp = math.cos(mth)
            sp = math.sin(mth)
            gx = rx - m[sensors.M_SURGE]
            gy = ry - mz
            lrx = cp * gx + sp * gy
            lry = cp * gy - sp * gx
            gvx = rvx - m[sensors.M_SURGE_RATE]
            gvy = rvy - mzd
            lrvx = cp * gvx + sp * gvy + mthd * lry
            lrvy = cp * gvy - sp * gvx - mthd * lrx
        else:
            lrx = rx
            lry = ry - mz  # local reference: global minus the measured heave (paper §4.3)
            lrvx = rvx
            lrvy = rvy - mzd
        for c in range(3):
            values[OBS.q1 + c] = m[sensors.M_Q + c]
            values[OBS.q1_rate + c] = m[sensors.M_QD + c]
        values[OBS.q4] = m[sensors.M_Q4]
        values[OBS.q4_rate] = m[sensors.M_Q4D]
        values[OBS.tool_point_x] = px
        values[OBS.tool_point_y] = py
        values[OBS.reference_x] = lrx
        values[OBS.reference_y] = lry
        values[OBS.reference_rate_x] = lrvx
        values[OBS.reference_rate_y] = lrvy
        values[OBS.error_x] = lrx - px
        values[OBS.error_y] = lry - py
        values[OBS.heave] = mz
        values[OBS.heave_rate] = mzd
        for c in range(6):  # p_A then p_B, as the measurement holds them
            values[OBS.pressure_boom_a + c] = m[sensors.M_PA + c]
        for c in range(dim):
            values[OBS.previous_action + c] = action[i, c]
        pose = OBS.previous_action + dim  # the measured pose, where the layout has it
        if n_obs >= pose + N_POSE_OBSERVATION:
            values[pose] = m[sensors.M_SURGE]
            values[pose + 1] = m[sensors.M_SURGE_RATE]
            values[pose + 2] = m[sensors.M_PITCH]
            values[pose + 3] = m[sensors.M_PITCH_RATE]
        for k in range(n_obs):
            obs[i, k] = scaled(values[k], center[k], scale[k], bound)
        # --- truth ---
        lx, ly = forward(x[0], x[1], x[2], plant[i, P_L1], plant[i, P_L2])
        # global: r_O + R(θ) p (pure heave: exactly p + (0, z))
        cth = math.cos(th)
        sth = math.sin(th)
        tx = xb + (cth * lx - sth * ly)
        ty = (sth * lx + cth * ly) + z
        swing = x[3] + th  # the payload's angle from the true vertical
        swing_rate = x[S_QD + 3] + thd
        error = math.sqrt((tx - rx) ** 2 + (ty - ry) ** 2)
        tr = truth[i]
        tr[T.time] = t
        tr[T.tool_point] = tx
        tr[T.tool_point + 1] = ty
        tr[T.tool_point_ref] = rx
        tr[T.tool_point_ref + 1] = ry
        tr[T.tool_point_error] = error
        tr[T.pendulum_angle] = swing
        tr[T.pendulum_rate] = swing_rate
        tr[T.platform_heave] = z
        tr[T.platform_surge] = xb
        tr[T.platform_pitch] = th
        for c in range(4):
            tr[T.q + c] = x[c]
            tr[T.qd + c] = x[S_QD + c]
        for c in range(6):
            tr[T.pressures + c] = x[S_PA + c]
        for c in range(3):
            tr[T.valve + c] = x[S_U + c]
        # --- reward terms (one line per row of layouts.REWARD_TERMS) ---
        a2 = 0.0
        da2 = 0.0
        for c in range(dim):
            a2 += action[i, c] * action[i, c]
            da2 += (action[i, c] - previous_action[i, c]) ** 2
        w = weights
        s = scales
        terms[i, R.alive] = w[R.alive]
        terms[i, R.tracking] = -w[R.tracking] * (error / s[R.tracking]) ** 2
        terms[i, R.pendulum_angle] = -w[R.pendulum_angle] * (swing / s[R.pendulum_angle]) ** 2
        terms[i, R.pendulum_rate] = -w[R.pendulum_rate] * (swing_rate / s[R.pendulum_rate]) ** 2
        # the payload's centre of mass P + L_C (sin q4, −cos q4) from its rest below the
        # reference, with the nominal L_C as heave_gym.metrics.payload_error has it
        length = nominal[P_LC]
        payload_dx = tx + length * math.sin(swing) - rx
        payload_dy = ty - length * math.cos(swing) - (ry - length)
        payload2 = (payload_dx * payload_dx + payload_dy * payload_dy) / s[R.payload] ** 2
        terms[i, R.payload] = -w[R.payload] * payload2
        terms[i, R.action] = -w[R.action] * a2 / dim
        terms[i, R.action_rate] = -w[R.action_rate] * da2 / dim
        paid = 1.0 if t >= w[STILLNESS_FROM] else 0.0  # in the scenario's residual window
        still = paid * w[R.stillness] * math.exp(-((swing / s[R.stillness]) ** 2))
        terms[i, R.stillness] = still
        raw = 0.0
        for k in range(R.floor):  # the floor term is last: it lifts the sum above
            raw += terms[i, k]
        raw -= still  # the bonus is not floored: it adds to the floored sum
        terms[i, R.floor] = w[R.floor] * max(0.0, -raw)
        # --- cost terms (one line per row of layouts.COST_TERMS) ---
        costs[i, K.joint_stop] = 1.0 if diag[i, D_STOP] > 0.0 else 0.0
        costs[i, K.pressure_relief] = 1.0 if diag[i, D_RELIEF] > 0.0 else 0.0
        costs[i, K.valve_saturation] = 1.0 if diag[i, D_SATURATION] > 0.0 else 0.0
        costs[i, K.pendulum_angle] = 1.0 if abs(swing) > cost_angle else 0.0


# --- the fused control step -----------------------------------------------------------------
# What env_step reports (its return value).
STEP_OK = 0
STEP_BAD_ACTION = 1  # a NaN or infinite action value: nothing advanced, the checked path names it
STEP_NONFINITE = 2  # a row's physics state became non-finite (kernel diag D_NONFINITE)
STEP_OUT_OF_BOUNDS = 3  # a joint rate beyond its bound (CraneBatch's PhysicalBoundsError)


@structref.register
class StepArraysType(types.StructRef):
    """The numba type of :class:`StepArrays`."""

    def preprocess_fields(self, fields: tuple) -> tuple:
        return tuple((name, types.unliteral(kind)) for name, kind in fields)


class StepArrays(structref.StructRefProxy):
    """Every array (and setting) one control step of a ``CraneTask`` reads or writes, in one
    object, so that :func:`env_step` is called with two arguments instead of some fifty.

    Numba unboxes each array argument of a call (≈ 0.05 µs each, and the dispatcher's type
    look-up as much again); a structure is one pointer. The fields reference the task's and
    its ``CraneBatch``'s own arrays (no copies): whatever Python writes into those arrays the
    step sees, but an array the batch *replaces* (``CraneBatch.set_heave`` pads the motion
    arrays) needs a new :class:`StepArrays`, and so does a changed setting (the scalars, e.g.
    ``max_steps``, are copied in): ``CraneTask`` builds one at the first step after each reset,
    with :func:`new_step_arrays`.
    """


STEP_FIELDS = (
    # CraneBatch: the kernel's arrays and settings (kernel.advance's arguments)
    "state", "servo_state", "plant", "nominal", "gains", "heave_amp", "heave_omega",
    "heave_phase", "surge_pitch", "command", "mode", "tier", "time", "dt", "n_sub", "diag",
    "sense", "noise_keys", "drive_noise", "rate_bound", "kernel_work",
    # CraneTask: post_step's arrays and settings
    "nominal_plant", "in_plane", "keys", "steps", "imu_bias", "sensor_vec", "sensor_noise",
    "ref", "center", "scale", "bound", "previous_action", "weights", "scales", "cost_angle",
    "rows", "measurement", "observation", "truth", "terms", "costs", "post_work",
    # the action path and the step's outcome
    "action_scale", "clipped", "was_clipped", "clipped_actions", "max_angle", "max_error",
    "max_steps", "reward", "cost", "terminated", "truncated", "supply_energy", "info",
)  # fmt: skip
structref.define_proxy(StepArrays, StepArraysType, STEP_FIELDS)


@njit(cache=True)
def new_step_arrays(
    state, servo_state, plant, nominal, gains, heave_amp, heave_omega, heave_phase,
    surge_pitch, command, mode, tier, time, dt, n_sub, diag, sense, noise_keys, drive_noise,
    rate_bound, kernel_work, nominal_plant, in_plane, keys, steps, imu_bias, sensor_vec,
    sensor_noise, ref, center, scale, bound, previous_action, weights, scales, cost_angle,
    rows, measurement, observation, truth, terms, costs, post_work, action_scale, clipped,
    was_clipped, clipped_actions, max_angle, max_error, max_steps, reward, cost, terminated,
    truncated, supply_energy, info,
):  # type: ignore[no-untyped-def]  # fmt: skip
    """A :class:`StepArrays` of the given fields, in the order of :data:`STEP_FIELDS`
    (compiled and cached, so that building one costs microseconds, not a compilation)."""
    return StepArrays(
        state, servo_state, plant, nominal, gains, heave_amp, heave_omega, heave_phase,
        surge_pitch, command, mode, tier, time, dt, n_sub, diag, sense, noise_keys,
        drive_noise, rate_bound, kernel_work, nominal_plant, in_plane, keys, steps, imu_bias,
        sensor_vec, sensor_noise, ref, center, scale, bound, previous_action, weights, scales,
        cost_angle, rows, measurement, observation, truth, terms, costs, post_work, action_scale,
        clipped, was_clipped, clipped_actions, max_angle, max_error, max_steps, reward, cost,
        terminated, truncated, supply_energy, info,
    )  # fmt: skip


@njit(cache=True, inline="always")
def _step_rows(
    s: StepArrays, lo: int, hi: int, kernel_work: np.ndarray, post_work: np.ndarray, tier: int
) -> int:
    """Rows ``lo .. hi − 1`` of one control step once their command is written; returns a
    ``STEP_*``. ``tier`` is ``s.tier`` as a compile-time constant (:func:`env_step_entry`).
    As ``CraneBatch.step``: the kernel (``advance_tier`` on ``kernel_work``, its
    :func:`~heave_gym.sim.kernel.scratch_size` floats) over one control period, the clock, and
    the checks for a non-finite state and joint rates beyond their bounds, which return at once
    and leave the rest of these rows' step undone; then as ``CraneTask.step``: the step
    counters and :func:`post_step` (on ``post_work``, :func:`post_step_work` floats)."""
    advance_tier(
        s.state[lo:hi], s.servo_state[lo:hi], s.plant[lo:hi], s.nominal, s.gains,
        s.heave_amp[lo:hi], s.heave_omega[lo:hi], s.heave_phase[lo:hi], s.surge_pitch[lo:hi],
        s.command[lo:hi], s.mode, tier, s.time[lo:hi], s.dt, s.n_sub, s.diag[lo:hi],
        s.sense[lo:hi], s.noise_keys[lo:hi], s.drive_noise, kernel_work,
    )  # fmt: skip
    period = s.n_sub * s.dt  # s, as CraneBatch.step advances its clock
    for i in range(lo, hi):
        s.time[i] += period
    for i in range(lo, hi):
        if s.diag[i, D_NONFINITE] != 0.0:
            return STEP_NONFINITE
    if joint_rates_exceed(s.state[lo:hi], s.rate_bound[lo:hi]):
        return STEP_OUT_OF_BOUNDS
    for i in range(lo, hi):
        s.steps[i] += 1
        s.clipped_actions[i] += s.was_clipped[i]
    post_step(
        s.rows[lo:hi], post_work, s.state, s.plant, s.nominal_plant, s.heave_amp, s.heave_omega,
        s.heave_phase, s.surge_pitch, s.in_plane, s.time, s.keys, s.steps, s.imu_bias,
        s.sensor_vec, s.sensor_noise, s.ref, s.center, s.scale, s.bound, s.clipped,
        s.previous_action, s.weights, s.scales, s.diag, s.cost_angle, s.sense, s.dt,
        s.measurement, s.observation, s.truth, s.terms, s.costs,
    )  # fmt: skip
    return STEP_OK


@njit(cache=True)
def env_step(s: StepArrays, action: np.ndarray, clip: bool, tier: int) -> int:
    """One control step of every row of a task, in one compiled call; returns a ``STEP_*``.
    Called through :func:`env_step_entry`, which makes ``tier`` (``s.tier``) a compile-time
    constant.

    With ``clip`` the agent's ``action`` ((N, dim) or (dim,) for one row, any real dtype) is
    clipped to [−1, 1] into ``s.clipped`` and scaled into the kernel's ``s.command`` as
    :func:`clip_and_scale` does; without it (the residual mode, whose baseline law runs in
    Python, and the checked path) ``s.clipped``, ``s.was_clipped`` and ``s.command`` are
    already written and ``action`` is not read. Then :func:`_step_rows` of all rows on
    ``s.kernel_work`` and row 0 of ``s.post_work`` (a failed check returns its status, for
    the caller to raise the batch's error) and :func:`finish_step`. :func:`env_step_blocks`
    is its threaded twin.
    """
    if clip:
        rows = action.ravel().reshape(s.clipped.shape)  # (dim,) for one row; any layout
        if not clip_and_scale(rows, s.action_scale, s.clipped, s.was_clipped, s.command):
            return STEP_BAD_ACTION
    status = _step_rows(s, 0, s.clipped.shape[0], s.kernel_work, s.post_work[0], tier)
    if status != STEP_OK:
        return status
    finish_step(s)
    return STEP_OK


@njit(cache=True, parallel=True)
def _env_step_blocks(s: StepArrays, tier: int) -> int:
    """Threaded :func:`env_step` without the clip (the caller writes the command first): the
    rows in :data:`~heave_gym.sim.kernel.PARALLEL_BLOCKS` blocks that the numba threads
    share, each block :func:`_step_rows` on its own kernel scratch and row of ``s.post_work``,
    so that a block's post-step reads the states its kernel has just left in the cache. Rows
    are independent, so the bits are :func:`env_step`'s. A block that fails a check skips its
    rows' counters and post-step; the other blocks complete theirs (the episode cannot
    continue either way), and the status is the serial path's: a non-finite state anywhere
    first, then a joint rate beyond its bound. Called from Python by the vector env's
    threaded branch (a cached function cannot call a threaded one: its cache entry crashes
    when loaded), through :func:`env_step_blocks`."""
    n = s.clipped.shape[0]
    n_blocks = min(PARALLEL_BLOCKS, n)
    size = scratch_size(s.n_sub, s.heave_amp.shape[1])
    status = np.empty(n_blocks, dtype=np.int64)
    for b in prange(n_blocks):
        lo, hi = block_rows(b, n)
        status[b] = _step_rows(s, lo, hi, np.empty(size), s.post_work[b], tier)
    for failure in (STEP_NONFINITE, STEP_OUT_OF_BOUNDS):
        for b in range(n_blocks):
            if status[b] == failure:
                return failure
    finish_step(s)
    return STEP_OK


_ACTION_TYPES = {np.dtype(np.float32): types.float32, np.dtype(np.float64): types.float64}
_STEP_ENTRIES: dict[tuple, Any] = {}


def _compiled_entry(function: Any, signature: tuple) -> Any:
    """``function``'s compiled entry point for ``signature`` (compiled, or loaded from the
    cache, at the first request), kept in :data:`_STEP_ENTRIES`."""
    entry = _STEP_ENTRIES.get(signature)
    if entry is None:
        if signature not in function.overloads:
            function.compile(signature)
        entry = _STEP_ENTRIES[signature] = function.get_overload(signature)
    return entry


def env_step_entry(arrays: StepArrays, dtype: np.dtype, ndim: int, tier: int) -> Any:
    """:func:`env_step`'s compiled function for ``arrays``' type, a C-contiguous action of
    ``dtype`` (float32 or float64) and ``ndim`` dimensions and the kernel tier ``tier``
    (``arrays.tier``), called without numba's dispatch, as ``entry(arrays, action, clip,
    tier)``.

    The tier is a literal of the signature, so that the kernel is compiled for that tier alone
    (numba prunes the other tier's branches before typing them): a fresh install's first
    process compiles half the kernel (docs/speed.md, "Cold start"). A dispatched call would
    type it as an integer and compile both.

    The dispatcher works out the type of every argument at each call, and a StructRef has no
    fast type fingerprint: that costs ≈ 0.7 µs of a ≈ 20 µs single-env step. The function
    returned here (``Dispatcher.get_overload``, the overload's entry point) converts the
    arguments directly, checking an array's dtype but not its dimensions or layout, so the
    caller must pass exactly an action of this dtype, ``ndim`` and C order, with ``arrays``
    of this type (or another ``StepArrays`` of the same type). Compiled (or loaded from the
    cache) at the first request of each signature, then kept."""
    signature = (
        arrays._numba_type_,
        types.Array(_ACTION_TYPES[np.dtype(dtype)], ndim, "C"),
        types.boolean,
        types.literal(int(tier)),
    )
    return _compiled_entry(env_step, signature)


def env_step_blocks(arrays: StepArrays, tier: int) -> int:
    """:func:`_env_step_blocks` of ``arrays`` compiled for the kernel tier ``tier``
    (``arrays.tier``) alone, as :func:`env_step_entry` compiles the serial step; returns a
    ``STEP_*``."""
    signature = (arrays._numba_type_, types.literal(int(tier)))
    return _compiled_entry(_env_step_blocks, signature)(arrays, tier)


@njit(cache=True)
def finish_step(s: StepArrays) -> None:
    """The end of :func:`env_step` after the post-step: the previous action, then
    :func:`step_outcome` into ``s.reward`` … ``s.truncated``, each row's supply energy (J)
    into ``s.supply_energy`` and the rows of info values (:func:`info_rows`)."""
    n = s.clipped.shape[0]
    # element by element: an array assignment compiles the formatting of its shape-mismatch
    # error, seconds of a fresh install's first step
    for i in range(n):
        for c in range(s.clipped.shape[1]):
            s.previous_action[i, c] = s.clipped[i, c]
    step_outcome(
        s.truth, s.terms, s.costs, s.steps, s.max_angle, s.max_error, s.max_steps, s.reward,
        s.cost, s.terminated, s.truncated,
    )  # fmt: skip
    for i in range(n):
        s.supply_energy[i] = s.diag[i, D_SUPPLY_ENERGY]
    info_rows(
        s.truth, s.terms, s.cost, s.costs, s.was_clipped, s.clipped_actions, s.supply_energy,
        s.info,
    )  # fmt: skip


@njit(cache=True)
def info_rows(
    truth: np.ndarray,
    terms: np.ndarray,
    cost: np.ndarray,
    costs: np.ndarray,
    clipped: np.ndarray,
    n_clipped: np.ndarray,
    supply_energy: np.ndarray,
    info: np.ndarray,
) -> None:
    """Each row's info values side by side in ``info`` (N, N_TRUTH + n_terms + 1 + n_costs +
    3), in the order of the info dict's keys: truth, reward terms, cost, cost terms, clipped
    (0/1), clipped count, supply energy (J); one ``tolist`` then gives a row's values."""
    n_truth = truth.shape[1]
    n_terms = terms.shape[1]
    n_costs = costs.shape[1]
    for i in range(truth.shape[0]):
        k = 0
        for c in range(n_truth):
            info[i, k] = truth[i, c]
            k += 1
        for c in range(n_terms):
            info[i, k] = terms[i, c]
            k += 1
        info[i, k] = cost[i]
        k += 1
        for c in range(n_costs):
            info[i, k] = costs[i, c]
            k += 1
        info[i, k] = 1.0 if clipped[i] else 0.0
        info[i, k + 1] = n_clipped[i]
        info[i, k + 2] = supply_energy[i]
