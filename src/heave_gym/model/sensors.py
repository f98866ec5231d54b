"""The crane's sensor suite, batched over N rigs and compiled with numba (docs/model.md §8).

Each rig's measurement is a float64 row of ``N_MEAS = 20`` columns:

========  ===============  ====================================================  ======
column    constant         sensor                                                unit
========  ===============  ====================================================  ======
0, 1      ``M_Q + 0, 1``   q1, q2: quadrature encoders, quantised, noise-free    rad
2         ``M_Q + 2``      q3: linear potentiometer, Gaussian noise              m
3, 4      ``M_QD + 0, 1``  q̇1, q̇2: the drive's velocity estimate, Gaussian       rad/s
5         ``M_QD + 2``     q̇3: potentiometer-derived rate, Gaussian              m/s
6         ``M_Q4``         q4 + θ: IMU angle from the true vertical, bias + Gauss rad
7         ``M_Q4D``        q̇4: IMU (gyro) rate, Gaussian                         rad/s
8..10     ``M_PA + j``     p_A (boom, knuckle, telescope): transducers, Gaussian  Pa
11..13    ``M_PB + j``     p_B (boom, knuckle, telescope): transducers, Gaussian  Pa
14        ``M_HEAVE``      z: MRU platform heave, Gaussian                       m
15        ``M_HEAVE_RATE`` ż: MRU platform heave rate, Gaussian                  m/s
16        ``M_SURGE``      x: MRU platform surge, Gaussian                       m
17        ``M_SURGE_RATE`` ẋ: MRU platform surge rate, Gaussian                  m/s
18        ``M_PITCH``      θ: MRU platform pitch, Gaussian                       rad
19        ``M_PITCH_RATE`` θ̇: MRU platform pitch rate, Gaussian                  rad/s
========  ===============  ====================================================  ======

The IMU on the payload measures its angle from the true vertical, q4 + θ with θ the platform's
pitch (docs/model.md §4.4); in pure heave (θ = 0) that is q4.

Noise switch. With ``noise_on=False`` every column is the exact true value (the IMU bias is
not applied either), except q1 and q2, which stay quantised to ``encoder_resolution`` because
quantisation is what an encoder *is*, not noise. ``encoder_resolution = 0`` means an ideal,
unquantised encoder. Quantisation rounds to the nearest count, ties to even (``np.rint``).

Randomness. The noise is a pure function of ``(key, step, column)``: each rig carries a uint64
``key`` (drawn at reset with :func:`draw_key` from the env's seeded Generator) and a step
counter. A rig's measurement therefore does not depend on which batch it is in, on its row,
or on how many other rigs are simulated, and no generator state has to be carried around. The
generator is counter-based: a keyed 64-bit bijection (three rounds of the splitmix64 finaliser,
each with its own round key) of the block ``counter << 18 | stream << 16 | channel``, turned into
53-bit uniforms and Box–Muller normals. :func:`uniform01` and :func:`standard_normal` are public
for reuse (e.g. process noise). The sensors use normal channels ``0 .. 15`` (channel = the
measurement column) for columns 0–15, ``POSE_CHANNEL`` (20) onwards for the MRU's surge and
pitch; the drive takes ``INNER_CHANNEL`` (16) to 19 and ``DRIVE_PB_CHANNEL`` (24, 25); other
users should take channels ``>= 26``
or a different key.
Limits: ``0 <= channel < 2**16`` and ``0 <= counter < 2**46`` (higher bits are discarded).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from heave_gym.model._jit import flush_tiny
from heave_gym.model.layout import (
    N_STATE,
    P_LAT_ENCODER,
    P_LAT_IMU,
    P_LAT_PRESSURE,
    P_LAT_VALVE,
    P_NOISE_PRESSURE,
    P_RES_ENCODER,
    P_RES_PRESSURE,
    P_RES_TRANSDUCER,
    P_SW_SENSING,
    S_PA,
    S_PB,
    S_Q,
    S_QD,
)
from heave_gym.params import SensorParams

__all__ = [
    "COLUMNS",
    "DRIVE_PB_CHANNEL",
    "INNER_CHANNEL",
    "MAX_CHANNEL",
    "MAX_COUNTER",
    "M_HEAVE",
    "M_HEAVE_RATE",
    "M_PA",
    "M_PB",
    "M_PITCH",
    "M_PITCH_RATE",
    "M_Q",
    "M_Q4",
    "M_Q4D",
    "M_QD",
    "M_SURGE",
    "M_SURGE_RATE",
    "N_MEAS",
    "N_SENSE",
    "N_SENSOR_PARAMS",
    "POSE_CHANNEL",
    "RING_DEPTH",
    "SV_ENCODER_RESOLUTION",
    "SV_IMU_BIAS_MAX",
    "SV_STD",
    "column_names",
    "column_units",
    "delay_split",
    "delayed_command",
    "delayed_state",
    "draw_imu_bias",
    "draw_key",
    "drive_latencies",
    "inner_measure",
    "measure",
    "measure_batch",
    "measure_row",
    "sense_push",
    "sense_reset",
    "sensor_vector",
    "standard_normal",
    "uniform01",
    "velocity_filter_gain",
]

# --- measurement columns -------------------------------------------------------------------
M_Q = 0  # q1 (encoder), q2 (encoder), q3 (potentiometer)
M_QD = 3  # q̇1, q̇2, q̇3
M_Q4 = 6  # pendulum angle (IMU)
M_Q4D = 7  # pendulum rate (IMU gyro)
M_PA = 8  # piston-side pressures, boom/knuckle/telescope
M_PB = 11  # rod-side pressures
M_HEAVE = 14  # platform heave z (MRU)
M_HEAVE_RATE = 15  # platform heave rate ż (MRU)
M_SURGE = 16  # platform surge x (MRU)
M_SURGE_RATE = 17  # platform surge rate ẋ (MRU)
M_PITCH = 18  # platform pitch θ (MRU)
M_PITCH_RATE = 19  # platform pitch rate θ̇ (MRU)
N_MEAS = 20
# Normal channels: columns 0..15 use their own column number; 16..19 belong to the drive's
# pressure noise (INNER_CHANNEL, fixed since before the MRU measured surge and pitch, so the
# heave-only runs keep their noise), and the MRU's surge and pitch columns 16..19 take
# channels 20..23 (POSE_CHANNEL).
INNER_CHANNEL = 16  # normal channels INNER_CHANNEL .. + 3 hold the drive's pressure noise
POSE_CHANNEL = 20
DRIVE_PB_CHANNEL = 24  # the drive's rod-side pressure noise: p_B of the boom on channel 19 (the
# spare of INNER_CHANNEL's second pair), of the knuckle and telescope on 24 and 25

COLUMNS: tuple[tuple[str, str], ...] = (
    ("q1", "rad"),
    ("q2", "rad"),
    ("q3", "m"),
    ("q1_rate", "rad/s"),
    ("q2_rate", "rad/s"),
    ("q3_rate", "m/s"),
    ("q4", "rad"),
    ("q4_rate", "rad/s"),
    ("p_a_boom", "Pa"),
    ("p_a_knuckle", "Pa"),
    ("p_a_telescope", "Pa"),
    ("p_b_boom", "Pa"),
    ("p_b_knuckle", "Pa"),
    ("p_b_telescope", "Pa"),
    ("heave", "m"),
    ("heave_rate", "m/s"),
    ("surge", "m"),
    ("surge_rate", "m/s"),
    ("pitch", "rad"),
    ("pitch_rate", "rad/s"),
)
"""(name, SI unit) of each measurement column, in column order."""

# --- sensor parameter vector -----------------------------------------------------------------
SV_STD = 0  # N_MEAS entries: the noise std of each column, in that column's unit (0 = exact)
SV_ENCODER_RESOLUTION = SV_STD + N_MEAS  # rad per count; 0 = no quantisation
SV_IMU_BIAS_MAX = SV_ENCODER_RESOLUTION + 1  # rad; the bias is drawn in ±this at reset
N_SENSOR_PARAMS = SV_IMU_BIAS_MAX + 1

# --- counter-based generator ---------------------------------------------------------------
MAX_CHANNEL = 1 << 16  # channels must lie in [0, MAX_CHANNEL)
MAX_COUNTER = 1 << 46  # counters must lie in [0, MAX_COUNTER)

_M1 = np.uint64(0xBF58476D1CE4E5B9)  # splitmix64 finaliser multipliers (Stafford mix 13)
_M2 = np.uint64(0x94D049BB133111EB)
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)  # 2^64 / φ, for the round-key schedule
_GOLDEN2 = np.uint64(0xD1B54A32D192ED03)
_S27, _S30, _S31 = np.uint64(27), np.uint64(30), np.uint64(31)
_S11, _S16, _S18 = np.uint64(11), np.uint64(16), np.uint64(18)
_CHANNEL_MASK = np.uint64(0xFFFF)
_STREAM_UNIFORM = np.uint64(0)  # domain separation: uniforms and the two Box–Muller inputs
_STREAM_RADIUS = np.uint64(1)  # never share bits even when they share a channel number
_STREAM_ANGLE = np.uint64(2)
_TWO_M53 = 1.0 / 9007199254740992.0  # 2^-53
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _mix64(z: np.uint64) -> np.uint64:
    """The splitmix64 finaliser: a bijection of uint64 with full avalanche."""
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@njit(cache=True, inline="always")
def _round_keys(key: np.uint64) -> tuple[np.uint64, np.uint64]:
    """Two further round keys derived from ``key`` (computed once per rig in the kernel)."""
    k2 = _mix64(key + _GOLDEN)
    k3 = _mix64(k2 + _GOLDEN2)
    return k2, k3


@njit(cache=True, inline="always")
def _hash(
    k1: np.uint64,
    k2: np.uint64,
    k3: np.uint64,
    counter: np.uint64,
    stream: np.uint64,
    ch: np.uint64,
) -> np.uint64:
    """64 random bits for one (counter, stream, channel) block under round keys k1..k3.

    For a fixed key this is a bijection of the block, so distinct blocks never collide; the
    independent round keys keep keys that differ in a few bits from giving shifted streams.
    """
    block = (counter << _S18) | (stream << _S16) | (ch & _CHANNEL_MASK)
    x = _mix64(block ^ k1)
    x = _mix64(x ^ k2)
    return _mix64(x ^ k3)


@njit(cache=True, inline="always")
def _bits_to_unit(x: np.uint64) -> float:
    """The top 53 bits as a float in [0, 1)."""
    return float(x >> _S11) * _TWO_M53


@njit(cache=True, inline="always")
def _normal_pair(
    k1: np.uint64, k2: np.uint64, k3: np.uint64, counter: np.uint64, pair: np.uint64
) -> tuple[float, float]:
    """Box–Muller: two independent standard normals (channels 2·pair and 2·pair + 1)."""
    # +0.5 keeps the radius uniform in the open interval (0, 1), so log() stays finite.
    u = (float(_hash(k1, k2, k3, counter, _STREAM_RADIUS, pair) >> _S11) + 0.5) * _TWO_M53
    theta = _TWO_PI * _bits_to_unit(_hash(k1, k2, k3, counter, _STREAM_ANGLE, pair))
    r = math.sqrt(-2.0 * math.log(u))
    return r * math.cos(theta), r * math.sin(theta)


@njit(cache=True)
def uniform01(key: np.uint64, counter: np.int64, channel: np.int64) -> float:
    """A uniform draw in [0, 1) (53-bit resolution) for ``(key, counter, channel)``.

    Parameters
    ----------
    key
        The rig's uint64 key (any integer; it is taken modulo 2^64).
    counter
        Step counter, ``0 <= counter < MAX_COUNTER``.
    channel
        Channel, ``0 <= channel < MAX_CHANNEL``.

    Returns
    -------
    float
        Dimensionless, in [0, 1); a pure function of the three arguments.
    """
    k1 = np.uint64(key)
    k2, k3 = _round_keys(k1)
    return _bits_to_unit(_hash(k1, k2, k3, np.uint64(counter), _STREAM_UNIFORM, np.uint64(channel)))


@njit(cache=True)
def standard_normal(key: np.uint64, counter: np.int64, channel: np.int64) -> float:
    """A standard normal draw (mean 0, std 1) for ``(key, counter, channel)``.

    Channels ``2m`` and ``2m + 1`` are the cosine and sine halves of one Box–Muller pair, which
    are exactly independent; the kernel uses both halves of each pair at once. Normals and
    :func:`uniform01` draws on the same channel are independent (separate streams).

    Parameters
    ----------
    key, counter, channel
        As for :func:`uniform01`.

    Returns
    -------
    float
        Dimensionless; a pure function of the three arguments.
    """
    k1 = np.uint64(key)
    k2, k3 = _round_keys(k1)
    ch = np.uint64(channel)
    z_cos, z_sin = _normal_pair(k1, k2, k3, np.uint64(counter), ch >> np.uint64(1))
    return z_sin if ch & np.uint64(1) else z_cos


# --- measurement kernel --------------------------------------------------------------------


@njit(cache=True)
def measure_row(
    x: np.ndarray,
    heave_z: float,
    heave_rate: float,
    surge: float,
    surge_rate: float,
    pitch: float,
    pitch_rate: float,
    imu_pitch: float,
    key: np.uint64,
    step: np.int64,
    imu_bias: float,
    sensor_vec: np.ndarray,
    noise_on: bool,
    out: np.ndarray,
) -> None:
    """Measure one rig into ``out`` (length ``N_MEAS``); no checks, no allocation.

    Parameters
    ----------
    x
        The rig's state, length ``N_STATE`` (layout.py; rad, m, rad/s, m/s, Pa).
    heave_z, heave_rate
        True platform heave (m) and heave rate (m/s).
    surge, surge_rate, pitch, pitch_rate
        True platform surge (m), its rate (m/s), pitch (rad) and its rate (rad/s), at the
        MRU's sample time.
    imu_pitch
        The platform's pitch (rad) at the IMU's sample time: the IMU measures q4 + θ.
    key, step
        The rig's noise key and step counter (the generator's counter).
    imu_bias
        The episode's IMU angle bias (rad); applied only with ``noise_on``.
    sensor_vec
        From :func:`sensor_vector`.
    noise_on
        False: exact values (q1, q2 still quantised).
    out
        Written in place; units as in the module table.
    """
    for j in range(3):
        out[M_Q + j] = x[S_Q + j]
        out[M_QD + j] = x[S_QD + j]
        out[M_PA + j] = x[S_PA + j]
        out[M_PB + j] = x[S_PB + j]
    out[M_Q4] = x[S_Q + 3] + imu_pitch
    out[M_Q4D] = x[S_QD + 3]
    out[M_HEAVE] = heave_z
    out[M_HEAVE_RATE] = heave_rate
    out[M_SURGE] = surge
    out[M_SURGE_RATE] = surge_rate
    out[M_PITCH] = pitch
    out[M_PITCH_RATE] = pitch_rate
    if noise_on:
        k1 = np.uint64(key)
        k2, k3 = _round_keys(k1)
        ctr = np.uint64(step)
        # Column c takes standard_normal(key, step, c); pair 0 (q1, q2) is noise-free.
        for pair in range(1, M_SURGE // 2):
            z_cos, z_sin = _normal_pair(k1, k2, k3, ctr, np.uint64(pair))
            c = 2 * pair
            out[c] += sensor_vec[SV_STD + c] * z_cos
            out[c + 1] += sensor_vec[SV_STD + c + 1] * z_sin
        for pair in range(2):  # the MRU's surge and pitch, channels POSE_CHANNEL..
            z_cos, z_sin = _normal_pair(k1, k2, k3, ctr, np.uint64(POSE_CHANNEL // 2 + pair))
            c = M_SURGE + 2 * pair
            out[c] += sensor_vec[SV_STD + c] * z_cos
            out[c + 1] += sensor_vec[SV_STD + c + 1] * z_sin
        out[M_Q4] += imu_bias
    res = sensor_vec[SV_ENCODER_RESOLUTION]
    if res > 0.0:
        out[M_Q + 0] = np.rint(out[M_Q + 0] / res) * res
        out[M_Q + 1] = np.rint(out[M_Q + 1] / res) * res


@njit(cache=True)
def measure_batch(
    state: np.ndarray,
    heave: np.ndarray,
    keys: np.ndarray,
    step: np.ndarray,
    imu_bias: np.ndarray,
    sensor_vec: np.ndarray,
    noise_on: bool,
    out: np.ndarray,
) -> None:
    """Measure N rigs in place; the compiled kernel (no checks; use :func:`measure` from Python).

    Parameters
    ----------
    state
        (N, N_STATE) float64 true states (layout.py units).
    heave
        (N, 6) float64 true platform motion [z (m), ż (m/s), x (m), ẋ (m/s), θ (rad),
        θ̇ (rad/s)]; the IMU sees the same θ.
    keys
        (N,) uint64 per-rig noise keys.
    step
        (N,) int64 per-rig step counters.
    imu_bias
        (N,) float64 per-rig IMU angle bias (rad).
    sensor_vec
        (N_SENSOR_PARAMS,) float64 from :func:`sensor_vector`.
    noise_on
        False: exact values (q1, q2 still quantised).
    out
        (N, N_MEAS) float64, overwritten; units as in the module table.
    """
    for i in range(state.shape[0]):
        measure_row(
            state[i],
            heave[i, 0],
            heave[i, 1],
            heave[i, 2],
            heave[i, 3],
            heave[i, 4],
            heave[i, 5],
            heave[i, 4],
            keys[i],
            step[i],
            imu_bias[i],
            sensor_vec,
            noise_on,
            out[i],
        )


# --- Python-side helpers -------------------------------------------------------------------


def column_names() -> tuple[str, ...]:
    """Names of the ``N_MEAS`` measurement columns, in order (see the module table)."""
    return tuple(name for name, _ in COLUMNS)


def column_units() -> tuple[str, ...]:
    """SI units of the ``N_MEAS`` measurement columns, in order."""
    return tuple(unit for _, unit in COLUMNS)


def sensor_vector(sensor: SensorParams) -> np.ndarray:
    """Pack ``sensor`` into the float64 vector (length ``N_SENSOR_PARAMS``) the kernel reads.

    ``v[SV_STD + c]`` is the noise std of column ``c`` in its unit (0 for the encoders q1, q2);
    ``v[SV_ENCODER_RESOLUTION]`` is rad per count; ``v[SV_IMU_BIAS_MAX]`` is rad.
    """
    v = np.zeros(N_SENSOR_PARAMS)
    std = v[SV_STD : SV_STD + N_MEAS]
    std[M_Q + 2] = sensor.potentiometer_noise
    std[M_QD + 0] = std[M_QD + 1] = sensor.encoder_velocity_noise
    std[M_QD + 2] = sensor.potentiometer_velocity_noise
    std[M_Q4] = sensor.imu_angle_noise
    std[M_Q4D] = sensor.imu_rate_noise
    std[M_PA : M_PA + 3] = sensor.pressure_noise
    std[M_PB : M_PB + 3] = sensor.pressure_noise
    std[M_HEAVE] = sensor.mru_heave_noise
    std[M_HEAVE_RATE] = sensor.mru_heave_rate_noise
    std[M_SURGE] = sensor.mru_surge_noise
    std[M_SURGE_RATE] = sensor.mru_surge_rate_noise
    std[M_PITCH] = sensor.mru_pitch_noise
    std[M_PITCH_RATE] = sensor.mru_pitch_rate_noise
    v[SV_ENCODER_RESOLUTION] = sensor.encoder_resolution
    v[SV_IMU_BIAS_MAX] = sensor.imu_bias_max
    return v


def draw_key(rng: np.random.Generator) -> np.uint64:
    """A fresh uint64 noise key for one rig (call at reset; consumes one draw of ``rng``)."""
    return np.uint64(rng.integers(0, 2**64, dtype=np.uint64))


def draw_imu_bias(rng: np.random.Generator, sensor: SensorParams) -> float:
    """The episode's IMU angle bias (rad), uniform in ±``imu_bias_max``; one draw of ``rng``.

    The draw is consumed even when ``imu_bias_max = 0`` so the generator's sequence does not
    depend on the sensor config.
    """
    return float(sensor.imu_bias_max * (2.0 * rng.random() - 1.0))


def _as_1d(name: str, value: np.ndarray, n: int, dtype: type) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected shape ({n},), got {arr.shape}")
    if dtype is np.uint64:
        # Any integer dtype is accepted; negative keys are rejected rather than wrapped.
        if not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"{name}: expected an integer array, got dtype {arr.dtype}")
        if arr.dtype.kind == "i" and np.any(arr < 0):
            raise ValueError(f"{name}: expected non-negative integers")
    elif dtype is np.int64:
        if not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"{name}: expected an integer array, got dtype {arr.dtype}")
        if np.any(arr < 0) or np.any(arr >= MAX_COUNTER):
            raise ValueError(f"{name}: expected integers in [0, 2**46)")
    return np.ascontiguousarray(arr, dtype=dtype)


def measure(
    state: np.ndarray,
    heave: np.ndarray,
    keys: np.ndarray,
    step: np.ndarray,
    imu_bias: np.ndarray,
    sensor_vec: np.ndarray,
    noise_on: bool = True,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Checked Python entry point to :func:`measure_batch`.

    Parameters
    ----------
    state
        (N, N_STATE) true states (layout.py units: rad, m, rad/s, m/s, Pa).
    heave
        (N, 2) true platform heave [z (m), ż (m/s)], or (N, 6) the platform's motion
        [z, ż, x (m), ẋ (m/s), θ (rad), θ̇ (rad/s)] (heave only: no surge, no pitch).
    keys
        (N,) non-negative integer noise keys (uint64 preferred).
    step
        (N,) step counters in [0, 2**46).
    imu_bias
        (N,) IMU angle biases (rad).
    sensor_vec
        (N_SENSOR_PARAMS,) from :func:`sensor_vector`.
    noise_on
        False: exact values (q1, q2 still quantised unless the resolution is 0).
    out
        Optional (N, N_MEAS) C-contiguous float64 array to fill; allocated when None.

    Returns
    -------
    np.ndarray
        ``out``: (N, N_MEAS) measurements, units as in the module table.

    Raises
    ------
    ValueError
        Naming the offending argument when a shape or dtype is wrong.
    """
    state = np.asarray(state, dtype=np.float64)
    if state.ndim != 2 or state.shape[1] != N_STATE:
        raise ValueError(f"state: expected shape (N, {N_STATE}), got {state.shape}")
    n = state.shape[0]
    state = np.ascontiguousarray(state)
    heave = np.asarray(heave, dtype=np.float64)
    if heave.shape not in ((n, 2), (n, 6)):
        raise ValueError(
            f"heave: expected shape ({n}, 2) for [z, ż] or ({n}, 6) for [z, ż, x, ẋ, θ, θ̇], "
            f"got {heave.shape}"
        )
    motion = np.zeros((n, 6))
    motion[:, : heave.shape[1]] = heave
    heave = motion
    keys = _as_1d("keys", keys, n, np.uint64)
    step = _as_1d("step", step, n, np.int64)
    imu_bias = _as_1d("imu_bias", imu_bias, n, np.float64)
    sensor_vec = np.ascontiguousarray(sensor_vec, dtype=np.float64)
    if sensor_vec.shape != (N_SENSOR_PARAMS,):
        raise ValueError(f"sensor_vec: expected shape ({N_SENSOR_PARAMS},), got {sensor_vec.shape}")
    if out is None:
        out = np.empty((n, N_MEAS))
    elif not isinstance(out, np.ndarray) or out.shape != (n, N_MEAS):
        shape = getattr(out, "shape", None)
        raise ValueError(f"out: expected an array of shape ({n}, {N_MEAS}), got {shape}")
    elif out.dtype != np.float64 or not out.flags.c_contiguous or not out.flags.writeable:
        raise ValueError("out: expected a writeable C-contiguous float64 array")
    measure_batch(state, heave, keys, step, imu_bias, sensor_vec, bool(noise_on), out)
    return out


# --- latency and the inner loops' sensing (docs/model.md §8) --------------------------------
#
# Each rig carries one float64 row ``sense`` (length N_SENSE): a ring buffer of the true signals
# at the physics rate, from which every consumer reads its own delay, and the drive's velocity
# filter. The kernel pushes the state at the start of every sub-step, so slot ``head - k`` holds
# the state k sub-steps ago; the spool commands are pushed after they are computed.
SN_HEAD = 0  # index of the newest ring slot (stored as a float)
SN_PREV_Q = 1  # 3: the quantised joint positions read at the previous sub-step (rad, rad, m)
SN_VEL = 4  # 3: the filtered joint rates (rad/s, rad/s, m/s)
SN_RING = 7
RING_DEPTH = 32  # slots: delays of 0 .. RING_DEPTH - 1 physics steps
RC_Q = 0  # ring channels: q1..q4
RC_QD = 4  # q1..q4 rates
RC_PA = 8  # p_A (3)
RC_PB = 11  # p_B (3)
RC_CMD = 14  # spool commands (3), as computed, before the network delay
N_RING_CH = 17
N_SENSE = SN_RING + RING_DEPTH * N_RING_CH


@njit(cache=True, inline="always")
def delay_split(latency: float, dt: float) -> tuple[int, float]:
    """A latency (s) as physics steps of ``dt`` (s): (whole steps k, fraction f in [0, 1)).

    A delayed signal is read between the ring slots k and k + 1 steps old, linearly
    interpolated (docs/model.md §8), so a latency means the same at every physics rate; a
    latency within 1e-9 of a whole number of steps reads one slot (exactly). At most
    ``RING_DEPTH - 2`` steps (:func:`heave_gym.sim.simulator.check_latencies` refuses more).
    """
    steps = latency / dt
    whole = math.floor(steps + 0.5)
    if abs(steps - whole) < 1e-9:
        steps = float(whole)
    k = math.floor(steps)
    if k >= RING_DEPTH - 2:
        return RING_DEPTH - 2, 0.0
    return k, steps - k


@njit(cache=True)
def velocity_filter_gain(cutoff_hz: float, dt: float) -> float:
    """Gain a = 1 − exp(−2π f_c dt) of the drive's first-order rate filter (f_c in Hz, dt in
    s): v_k = v_{k−1} + a (Δq_k/dt − v_{k−1}), the exact discretisation of the lag
    1/(1 + s/(2π f_c)) for an input held over each step; 0 when ``cutoff_hz`` is 0."""
    return 0.0 if cutoff_hz <= 0.0 else 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)


@njit(cache=True, inline="always")
def _slot_base(sense: np.ndarray, lag: int) -> int:
    """Index of channel 0 of the ring slot ``lag`` steps before the newest."""
    k = int(sense[SN_HEAD]) - lag
    if k < 0:
        k += RING_DEPTH
    return SN_RING + k * N_RING_CH


@njit(cache=True, inline="always")
def _slot(sense: np.ndarray, lag: int, channel: int) -> int:
    return _slot_base(sense, lag) + channel


@njit(cache=True, inline="always")
def _ring_read(sense: np.ndarray, k: int, f: float, channel: int) -> float:
    """Ring channel ``channel`` k + f physics steps before the newest slot (linear between the
    slots k and k + 1 steps old; the slot itself when f = 0)."""
    newer = sense[_slot(sense, k, channel)]
    if f == 0.0:
        return newer
    return newer + f * (sense[_slot(sense, k + 1, channel)] - newer)


@njit(cache=True, inline="always")
def _end_read(
    sense: np.ndarray, x: np.ndarray, k: int, f: float, column: int, channel: int
) -> float:
    """State column ``column`` k + f physics steps before the end of a period whose last state
    is ``x`` (lag 0 is ``x`` itself, lag j ≥ 1 the slot j − 1 before the newest)."""
    newer = x[column] if k == 0 else sense[_slot(sense, k - 1, channel)]
    if f == 0.0:
        return newer
    return newer + f * (sense[_slot(sense, k, channel)] - newer)


@njit(cache=True, inline="always")
def _quantise(value: float, resolution: float) -> float:
    """Round to the nearest count of ``resolution`` (ties to even); 0 = exact."""
    if resolution > 0.0:
        return np.rint(value / resolution) * resolution
    return value


@njit(cache=True)
def sense_reset(p: np.ndarray, sense: np.ndarray, x: np.ndarray) -> None:
    """Fill rig ``sense`` as if state ``x`` had held forever with the spools commanded to 0."""
    sense[SN_HEAD] = 0.0
    for k in range(RING_DEPTH):
        base = SN_RING + k * N_RING_CH
        for c in range(4):
            sense[base + RC_Q + c] = x[S_Q + c]
            sense[base + RC_QD + c] = x[S_QD + c]
        for c in range(3):
            sense[base + RC_PA + c] = x[S_PA + c]
            sense[base + RC_PB + c] = x[S_PB + c]
            sense[base + RC_CMD + c] = 0.0
    sense[SN_PREV_Q] = _quantise(x[S_Q], p[P_RES_ENCODER])
    sense[SN_PREV_Q + 1] = _quantise(x[S_Q + 1], p[P_RES_ENCODER])
    sense[SN_PREV_Q + 2] = _quantise(x[S_Q + 2], p[P_RES_TRANSDUCER])
    for c in range(3):
        sense[SN_VEL + c] = x[S_QD + c]


@njit(cache=True, inline="always")
def sense_push(sense: np.ndarray, x: np.ndarray) -> None:
    """Advance the ring by one physics step and store the true state ``x`` in the new slot."""
    head = int(sense[SN_HEAD]) + 1
    if head == RING_DEPTH:
        head = 0
    sense[SN_HEAD] = float(head)
    base = SN_RING + head * N_RING_CH
    for c in range(4):
        sense[base + RC_Q + c] = x[S_Q + c]
        sense[base + RC_QD + c] = x[S_QD + c]
    for c in range(3):
        sense[base + RC_PA + c] = x[S_PA + c]
        sense[base + RC_PB + c] = x[S_PB + c]


@njit(cache=True, inline="always")
def drive_latencies(p: np.ndarray, dt: float) -> tuple[int, float, int, float, int, float]:
    """The drive's encoder, pressure and valve-command latencies of rig ``p`` in physics steps
    of ``dt`` (s), each split into whole steps and a fraction (:func:`delay_split`):
    (k_q, f_q, k_p, f_p, k_v, f_v), what :func:`inner_measure` and :func:`delayed_command`
    read. The kernel splits them once per control period, not at every sub-step."""
    kq, fq = delay_split(p[P_LAT_ENCODER], dt)
    kp, fp = delay_split(p[P_LAT_PRESSURE], dt)
    kv, fv = delay_split(p[P_LAT_VALVE], dt)
    return kq, fq, kp, fp, kv, fv


@njit(cache=True, inline="always")
def delayed_command(sense: np.ndarray, latencies: tuple, cmd: np.ndarray) -> None:
    """Store the drive's spool commands ``cmd`` (3) in the newest slot and replace them, in
    place, by those the valves receive now, ``valve_command_latency`` earlier (``latencies``
    from :func:`drive_latencies`)."""
    head = SN_RING + int(sense[SN_HEAD]) * N_RING_CH
    for j in range(3):
        sense[head + RC_CMD + j] = cmd[j]
    for j in range(3):
        cmd[j] = _ring_read(sense, latencies[4], latencies[5], RC_CMD + j)


@njit(cache=True, inline="always")
def inner_measure(
    p: np.ndarray,
    sense: np.ndarray,
    dt: float,
    latencies: tuple,
    gain: float,
    key: np.uint64,
    counter: np.int64,
    noise_on: bool,
    out: np.ndarray,
    read_pb: bool = True,
) -> None:
    """What the drive reads at this sub-step (call after :func:`sense_push`), into ``out``
    (12): q1..q3 (rad, rad, m), their rates (rad/s, rad/s, m/s), p_A (3, Pa), p_B (3, Pa);
    with ``read_pb`` False the p_B entries are left as they were (the kernel reads them only
    for the servo's pressure feedback).

    Joints: delayed by ``encoder_latency`` and quantised (encoders for q1, q2, the linear
    transducer for q3). Rates: the difference quotient over ``dt`` (s) of the quantised joints
    through the first-order filter of gain ``gain`` (:func:`velocity_filter_gain`; 0 = the true
    delayed rates). Pressures: delayed by ``pressure_latency``, with Gaussian transmitter noise
    when ``noise_on`` (channels INNER_CHANNEL.., counter = the physics-step index, so a run
    reproduces from the rig's key), then quantised. ``latencies`` are the rig's
    :func:`drive_latencies`.
    """
    kq, fq, kp, fp = latencies[0], latencies[1], latencies[2], latencies[3]
    for j in range(3):
        res = p[P_RES_TRANSDUCER] if j == 2 else p[P_RES_ENCODER]
        q = _quantise(_ring_read(sense, kq, fq, RC_Q + j), res)
        out[j] = q
        if gain > 0.0:
            v = sense[SN_VEL + j]
            v = flush_tiny(v + gain * ((q - sense[SN_PREV_Q + j]) / dt - v))
            sense[SN_VEL + j] = v
            out[3 + j] = v
        else:
            out[3 + j] = _ring_read(sense, kq, fq, RC_QD + j)
        sense[SN_PREV_Q + j] = q
    for j in range(3):
        out[6 + j] = _ring_read(sense, kp, fp, RC_PA + j)
    if read_pb:
        for j in range(3):
            out[9 + j] = _ring_read(sense, kp, fp, RC_PB + j)
    std = p[P_NOISE_PRESSURE]
    if noise_on and std > 0.0:
        k1 = np.uint64(key)
        k2, k3 = _round_keys(k1)
        ctr = np.uint64(counter)
        pair = np.uint64(INNER_CHANNEL // 2)
        z0, z1 = _normal_pair(k1, k2, k3, ctr, pair)
        z2, z3 = _normal_pair(k1, k2, k3, ctr, pair + np.uint64(1))
        out[6] += std * z0
        out[7] += std * z1
        out[8] += std * z2
        if read_pb:
            z4, z5 = _normal_pair(k1, k2, k3, ctr, np.uint64(DRIVE_PB_CHANNEL // 2))
            out[9] += std * z3
            out[10] += std * z4
            out[11] += std * z5
    res_p = p[P_RES_PRESSURE]
    for j in range(6 if read_pb else 3):
        out[6 + j] = _quantise(out[6 + j], res_p)


@njit(cache=True)
def delayed_state(p: np.ndarray, sense: np.ndarray, x: np.ndarray, dt: float, out: np.ndarray):
    """The state the outer loop's sensors see at the end of a control period, into ``out``
    (N_STATE): joints and rates ``encoder_latency`` old, the payload ``imu_latency`` old, the
    pressures ``pressure_latency`` old; spool columns as in ``x``. With the sensing switch off
    (``P_SW_SENSING = 0``) it is ``x``.

    The ring's newest slot holds the state one sub-step before ``x``, so a delay of k ≥ 1 steps
    reads slot ``head - (k - 1)``; fractions of a step interpolate (:func:`delay_split`).
    """
    for c in range(N_STATE):
        out[c] = x[c]
    if p[P_SW_SENSING] == 0.0:
        return
    kq, fq = delay_split(p[P_LAT_ENCODER], dt)
    ki, fi = delay_split(p[P_LAT_IMU], dt)
    kp, fp = delay_split(p[P_LAT_PRESSURE], dt)
    for j in range(3):
        out[S_Q + j] = _end_read(sense, x, kq, fq, S_Q + j, RC_Q + j)
        out[S_QD + j] = _end_read(sense, x, kq, fq, S_QD + j, RC_QD + j)
        out[S_PA + j] = _end_read(sense, x, kp, fp, S_PA + j, RC_PA + j)
        out[S_PB + j] = _end_read(sense, x, kp, fp, S_PB + j, RC_PB + j)
    out[S_Q + 3] = _end_read(sense, x, ki, fi, S_Q + 3, RC_Q + 3)
    out[S_QD + 3] = _end_read(sense, x, ki, fi, S_QD + 3, RC_QD + 3)
