"""The environment's one configuration (:class:`heave_gym.envs.EnvConfig`) and the input checks
around it: strict types, scenario validation against the rig, randomisation by parameter path,
stepping before reset, the time limit at any control rate, and the drawn plant in ``info``."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import heave_gym  # noqa: F401  (registers the ids)
from heave_gym.envs import (
    DEFAULT_RANDOMIZATION,
    EnvConfig,
    HeaveCraneEnv,
    HeaveCraneVectorEnv,
    RewardWeights,
    load_scenario,
)
from heave_gym.model.layout import (
    C_FC,
    C_FV,
    C_QN,
    L_FS,
    L_VS,
    P_BETA,
    P_I1,
    P_I2,
    P_I3,
    P_LAT_MRU,
    P_LAT_VALVE,
    P_M1,
    P_M2,
    P_M3,
    P_MC,
    V_BIAS,
    V_LEAK_CONDUCTANCE,
    cylinder_index,
    lugre_index,
    valve_index,
)
from heave_gym.params import config_dir, load_rig

ENV_ID = "HeaveCrane-ScenarioA-v0"


# --- one configuration ---------------------------------------------------------------------------
def test_gym_make_keywords_and_an_env_config_build_the_same_env() -> None:
    settings: dict[str, Any] = {
        "model": "kinematic",
        "action_mode": "joint_velocity",
        "control_hz": 25,
        "reward_weights": {"tracking": 2.0},
    }
    made = gym.make(ENV_ID, **settings)
    config = EnvConfig(scenario="A", **settings)
    raw = HeaveCraneEnv(config)
    assert made.unwrapped.config == config == raw.config
    obs_a, _ = made.reset(seed=3)
    obs_b, _ = raw.reset(seed=3)
    np.testing.assert_array_equal(obs_a, obs_b)
    action = np.array([0.3, -0.2, 0.1], dtype=np.float32)
    step_a, step_b = made.step(action), raw.step(action)
    np.testing.assert_array_equal(step_a[0], step_b[0])
    assert step_a[1] == step_b[1]
    # keywords replace fields of a given config
    assert HeaveCraneEnv(config, control_hz=50).config.control_hz == 50.0


def test_servo_and_analytic_settings_set_the_action_scaling_from_gym_make() -> None:
    env = gym.make(
        ENV_ID,
        model="kinematic",
        analytic={"toolpoint_speed_limit": 0.2},
        servo={"joint_velocity_limits": [0.1, 0.2, 0.05]},
    )
    task = env.unwrapped.task
    assert task.analytic.toolpoint_speed_limit == 0.2
    np.testing.assert_allclose(task.physical_command(np.ones((1, 2)))[0, :2], [0.2, 0.2])
    # the joint velocity limits scale the joint rates in the observation
    assert task.layout.scale[task.layout.index("q3_rate")] == 0.05
    joint = gym.make(
        ENV_ID, action_mode="joint_velocity", servo={"joint_velocity_limits": [0.1, 0.2, 0.05]}
    )
    np.testing.assert_allclose(
        joint.unwrapped.task.physical_command(np.ones((1, 3)))[0], [0.1, 0.2, 0.05]
    )


@pytest.mark.parametrize(
    "build",
    [
        lambda: HeaveCraneEnv(colour="red"),
        lambda: gym.make(ENV_ID, colour="red"),
        lambda: HeaveCraneVectorEnv(num_envs=2, colour="red"),
        lambda: EnvConfig(colour="red"),
    ],
    ids=["env", "make", "vector", "config"],
)
def test_unknown_keys_raise_type_error_listing_the_valid_ones(build: Any) -> None:
    standard = r"\.__init__\(\) got an unexpected keyword argument 'colour'; valid arguments"
    with pytest.raises(TypeError, match=standard + r".*'randomize_ranges'"):
        build()


def test_sb3_adapter_takes_the_config_too() -> None:
    sb3 = pytest.importorskip("heave_gym.sb3")
    with pytest.raises(TypeError, match=r"'colour'.*valid arguments"):
        sb3.make_vec_env(ENV_ID, 2, colour="red")
    config = EnvConfig(scenario="B", model="kinematic")
    venv = sb3.make_vec_env(ENV_ID, 2, monitor=False, config=config)
    assert venv.task.config == config and venv.task.scenario.name == "ScenarioB"
    # the drawn plant of each row is in its reset info
    randomized = sb3.make_vec_env(ENV_ID, 2, seed=4, monitor=False, randomize=True)
    randomized.reset()
    for row in range(2):
        drawn = randomized.reset_infos[row]["randomized"]
        assert drawn["pendulum.mass"] == randomized.task.batch.plant[row, P_MC]


def test_to_dict_is_json_and_rebuilds_the_config() -> None:
    scenario = load_scenario("C", overrides={"duration": 2.0})
    config = EnvConfig(
        scenario=scenario,
        params={"pendulum": {"mass": 2.5}},
        randomize={"pendulum.mass": {"relative": [0.8, 1.2]}},
        reward_weights={"action": 0.2},
    )
    data = json.loads(json.dumps(config.to_dict()))
    again = EnvConfig(**data)
    assert again == config
    assert again.content_hash() == config.content_hash()
    assert data["randomize_ranges"] == {"pendulum.mass": {"relative": [0.8, 1.2]}}
    # the hash follows what the settings load
    assert (
        EnvConfig(params={"pendulum": {"mass": 2.6}}).content_hash() != EnvConfig().content_hash()
    )


# --- one deep merge ---------------------------------------------------------------------------
def test_scenario_overrides_merge_deeply() -> None:
    # a shallow merge would replace the whole heave section and lose kind and frequency
    scenario = load_scenario("C", overrides={"heave": {"amplitude": 0.1}})
    assert (scenario.heave.kind, scenario.heave.amplitude, scenario.heave.frequency) == (
        "sine",
        0.1,
        0.2,
    )
    env = gym.make("HeaveCrane-ScenarioC-v0", scenario_overrides={"heave": {"amplitude": 0.1}})
    assert env.unwrapped.task.scenario.heave.amplitude == 0.1
    with pytest.raises(ValueError, match=r"heave\.amplitud: unknown key"):
        load_scenario("C", overrides={"heave": {"amplitud": 0.1}})


# --- randomisation by parameter path ---------------------------------------------------------
def test_randomisation_draws_any_rig_parameter_by_path() -> None:
    env = HeaveCraneEnv(
        "A",
        model="kinematic",
        randomize={
            "pendulum.mass": [3.0, 3.0],  # absolute
            "cylinders.boom.valve_nominal_flow": {"relative": [2.0, 2.0]},
            "sensors.imu_angle_noise": [0.0, 0.0],
        },
    )
    _, info = env.reset(seed=0)
    plant, nominal = env.task.batch.plant[0], env.task.nominal_plant
    assert plant[P_MC] == 3.0
    assert plant[cylinder_index(0, C_QN)] == 2.0 * nominal[cylinder_index(0, C_QN)]
    assert plant[cylinder_index(1, C_QN)] == nominal[cylinder_index(1, C_QN)]
    assert info["randomized"] == {
        "pendulum.mass": 3.0,
        "cylinders.boom.valve_nominal_flow": 2.0 * load_rig().cylinders.boom.valve_nominal_flow,
        "sensors.imu_angle_noise": 0.0,
    }


def test_default_randomisation_shares_one_factor_per_key() -> None:
    env = HeaveCraneEnv("A", model="kinematic", randomize=True)
    assert env.config.randomize_ranges.keys() == DEFAULT_RANDOMIZATION.keys()
    seen = set()
    for seed in range(3):
        _, info = env.reset(seed=seed)
        p, nominal = env.task.batch.plant[0], env.task.nominal_plant
        assert 1.5 <= p[P_MC] <= 2.5 and 6e8 <= p[P_BETA] <= 1e9
        flow = [p[cylinder_index(j, C_QN)] / nominal[cylinder_index(j, C_QN)] for j in range(3)]
        friction = [
            p[cylinder_index(j, c)] / nominal[cylinder_index(j, c)]
            for j in range(3)
            for c in (C_FC, C_FV)
        ]
        assert 0.9 <= flow[0] <= 1.1 and np.allclose(flow, flow[0], rtol=1e-12)
        assert 0.5 <= friction[0] <= 1.5 and np.allclose(friction, friction[0], rtol=1e-12)
        ratio = [p[lugre_index(j, L_FS)] / p[cylinder_index(j, C_FC)] for j in range(3)]
        assert 1.2 <= ratio[0] <= 2.0 and np.allclose(ratio, ratio[0], rtol=1e-12)
        v_s = [p[lugre_index(j, L_VS)] / nominal[lugre_index(j, L_VS)] for j in range(3)]
        assert 0.5 <= v_s[0] <= 2.0 and np.allclose(v_s, v_s[0], rtol=1e-12)
        assert info["randomized"]["pendulum.mass"] == p[P_MC]
        links = [p[k] / nominal[k] for k in (P_M1, P_I1, P_M2, P_I2, P_M3, P_I3)]
        assert 1.0 <= links[0] <= 1.2 and np.allclose(links, links[0], rtol=1e-12)
        assert 0.0 <= p[P_LAT_VALVE] <= 2e-3 and 0.0 <= p[P_LAT_MRU] <= 10e-3
        # 4 absolute, Q_N of 3 valves, 2 frictions of 3 cylinders; 6 link factors, J_C, ω_v,
        # 5 latencies; the valve null region: 3 biases, leakage, hysteresis, threshold of 3
        # valves; the seal stiction: breakaway ratio and Stribeck velocity of 3 cylinders
        assert len(info["randomized"]) == 4 + 3 + 6 + 6 + 1 + 1 + 5 + 3 + 9 + 3 + 3
        bias = [p[valve_index(j, V_BIAS)] for j in range(3)]
        leak = [
            p[valve_index(j, V_LEAK_CONDUCTANCE)] / nominal[valve_index(j, V_LEAK_CONDUCTANCE)]
            for j in range(3)
        ]
        assert all(-0.005 <= b <= 0.005 for b in bias) and len(set(bias)) == 3  # one per valve
        assert 0.5 <= leak[0] <= 1.5 and np.allclose(leak, leak[0], rtol=1e-12)
        seen.add(float(p[P_MC]))
    assert len(seen) == 3  # a new plant per episode


@pytest.mark.parametrize(
    ("ranges", "fragment"),
    [
        ({"pendulum.mas": [1.0, 2.0]}, r"'pendulum\.mas'\]: matches no rig parameter"),
        ({"pendulum": [1.0, 2.0]}, r"matches a section or pair, not a number"),
        ({"workspace.margin": [0.1, 0.2]}, r"workspace is checked once"),
        ({"pendulum.mass": [-1.0, 2.0]}, r"at -1 the rig is invalid.*pendulum\.mass"),
        ({"pendulum.mass": [2.0, 1.0]}, r"low <= high"),
        ({"pendulum.mass": {"scale": [1.0, 2.0]}}, r"'relative': \[low, high\]"),
        ({"pendulum.mass": [1.0, math.nan]}, r"finite bounds"),
        ({"pendulum.mass": "heavy"}, r"pendulum\.mass'\] = 'heavy'"),
    ],
)
def test_bad_randomisation_is_named(ranges: dict[str, Any], fragment: str) -> None:
    with pytest.raises(ValueError, match=fragment):
        HeaveCraneEnv("A", randomize=True, randomize_ranges=ranges)


def test_randomized_parameters_are_in_the_vector_envs_infos() -> None:
    venv = gym.make_vec(
        "HeaveCrane-ScenarioC-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        model="kinematic",
        randomize=True,
        max_tool_point_error=0.02,  # episodes end within a few steps: autoresets
    )
    _, infos = venv.reset(seed=1)
    masses = infos["randomized"]["pendulum.mass"]
    np.testing.assert_array_equal(masses, venv.unwrapped.task.batch.plant[:, P_MC])
    assert infos["_randomized"].all()
    single = HeaveCraneEnv("C", model="kinematic", randomize=True)
    assert single.reset(seed=2)[1]["randomized"]["pendulum.mass"] == masses[1]
    fresh_seen = False
    for _ in range(40):
        _, _, _, _, infos = venv.step(np.zeros((3, 2), dtype=np.float32))
        if "randomized" in infos:
            rows = infos["_randomized"]
            np.testing.assert_array_equal(
                infos["randomized"]["pendulum.mass"][rows],
                venv.unwrapped.task.batch.plant[rows, P_MC],
            )
            fresh_seen = True
    assert fresh_seen


# --- stepping before reset --------------------------------------------------------------------
def test_step_before_reset_raises_reset_needed() -> None:
    with pytest.raises(ResetNeeded):
        HeaveCraneEnv("A", model="kinematic").step(np.zeros(2))
    with pytest.raises(ResetNeeded):
        HeaveCraneVectorEnv(num_envs=2, model="kinematic").step(np.zeros((2, 2)))
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(ResetNeeded):
        venv.step(np.zeros((2, 2)))
    venv.reset(seed=0)
    venv.step(np.zeros((2, 2)))  # fine after a reset


def test_sb3_step_before_reset_raises_reset_needed() -> None:
    sb3 = pytest.importorskip("heave_gym.sb3")
    venv = sb3.make_vec_env(ENV_ID, 2, model="kinematic")
    with pytest.raises(ResetNeeded):
        venv.step(np.zeros((2, 2), dtype=np.float32))
    venv.reset()
    venv.step(np.zeros((2, 2), dtype=np.float32))


# --- scenario validation -----------------------------------------------------------------------
def test_nan_in_a_scenario_yaml_is_refused_with_the_field(tmp_path: Path) -> None:
    text = (config_dir() / "scenarios" / "A.yaml").read_text()
    path = tmp_path / "nan.yaml"
    path.write_text(text.replace("start: [1.0, 1.0]", "start: [.nan, 1.0]"))
    with pytest.raises(ValueError, match=r"reference\.start\.0 = nan: expected a finite number"):
        HeaveCraneEnv(str(path))


@pytest.mark.parametrize(
    ("scenario", "overrides", "fragment"),
    [
        ("C", {"heave": {"amplitude": 0.5}}, r"heave\.amplitude = 0\.5 m: expected at most.*0\.3"),
        ("A", {"initial": {"pendulum_angle": 1.6}}, r"initial\.pendulum_angle = 1\.6.*termination"),
        (
            "SeaState",
            {"initial": {"pendulum_angle_spread": 1.3, "pendulum_angle": 0.3}},
            r"spread 1\.3",
        ),
        (
            "A",
            {"reference": {"start": [3.0, 1.0]}},
            r"reference\.start = \[3\.0, 1\.0\].*workspace",
        ),
        ("B", {"reference": {"end": [0.0, 3.0]}}, r"reference\.start/end.*outside the rig's"),
        ("A", {"initial": {"tool_point": [0.0, 3.0]}}, r"initial\.tool_point.*workspace"),
        ("C", {"duration": -1.0}, r"duration = -1\.0: expected greater than 0"),
        ("C", {"heave": {"frequency": math.inf}}, r"heave\.frequency = inf: expected a finite"),
        ("B", {"reference": {"hold_before": 20.0}}, r"hold_before = 20\.0"),
        # 0.5 m in 1.0 s with 0.3 s ramps: 0.714 m/s, beyond the 0.4 m/s tool-point command
        (
            "B",
            {"reference": {"move_duration": 1.0}},
            r"move_duration = 1\.0 s gives a peak reference speed of 0\.714 m/s.*0\.4 m/s",
        ),
        ("C", {"heave": {"n_components": 2.5}}, r"n_components = 2\.5: expected an integer"),
    ],
)
def test_scenario_fields_are_checked_against_the_rig(
    scenario: str, overrides: dict[str, Any], fragment: str
) -> None:
    with pytest.raises(ValueError, match=fragment):
        HeaveCraneEnv(scenario, scenario_overrides=overrides)


def test_the_speed_limit_is_the_envs_own_tool_point_scale() -> None:
    # B's 0.158 m/s line runs within the default 0.4 m/s and is refused below its speed
    HeaveCraneEnv("B", model="kinematic").close()
    with pytest.raises(ValueError, match=r"toolpoint_speed_limit = 0\.1 m/s"):
        HeaveCraneEnv("B", analytic={"toolpoint_speed_limit": 0.1})


def test_scenario_heave_beyond_a_smaller_stroke_is_refused() -> None:
    # the limit is the rig's own stroke, not a constant
    with pytest.raises(ValueError, match=r"heave_limit = 0\.1 m"):
        HeaveCraneEnv("C", params={"platform": {"heave_limit": 0.1}})


# --- strict types --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("settings", "fragment"),
    [
        ({"randomize": "false"}, r"randomize = 'false': expected True or False"),
        ({"sensor_noise": "no"}, r"sensor_noise = 'no': expected True or False"),
        ({"sensor_noise": 1}, r"sensor_noise = 1: expected True or False"),
        ({"control_hz": math.inf}, r"control_hz = inf: expected a finite number"),
        ({"control_hz": "50"}, r"control_hz = '50': expected a real number"),
        ({"control_hz": True}, r"control_hz = True: expected a real number"),
        ({"control_hz": 70}, r"control_hz = 70: expected a divisor of physics_hz = 600 Hz"),
        ({"params": {"pendulum": {"mass": True}}}, r"pendulum\.mass = True: expected a real"),
        ({"params": 5}, r"params = 5: expected None, a nested mapping"),
        ({"reward_weights": [1, 2]}, r"reward_weights = \[1, 2\]: expected None, a RewardWeights"),
        ({"reward_weights": {"angle": 1.0}}, r"reward_weights: unknown keys \['angle'\]"),
        ({"reward_weights": {"tracking": -1.0}}, r"tracking = -1\.0: expected greater than"),
        ({"randomize_ranges": [("pendulum.mass", 1, 2)]}, r"randomize_ranges = .*expected None or"),
        (
            {"scenario": 123},
            r"scenario = 123: expected one of \['A', 'B', 'C', 'SeaState', 'Vessel'\]",
        ),
        ({"model": "fast"}, r"model = 'fast': expected one of \['hydraulic', 'kinematic'\]"),
        ({"max_pendulum_angle": -1}, r"max_pendulum_angle = -1: expected greater than 0"),
    ],
)
def test_bad_setting_values_are_named(settings: dict[str, Any], fragment: str) -> None:
    with pytest.raises(ValueError, match=fragment):
        gym.make(ENV_ID, **settings)


def test_bad_max_episode_steps_is_named() -> None:
    # gym.make takes max_episode_steps itself (its TimeLimit); the envs take it as a setting
    with pytest.raises(ValueError, match=r"max_episode_steps = 10\.5: expected an integer"):
        HeaveCraneEnv("A", max_episode_steps=10.5)
    with pytest.raises(ValueError, match=r"max_episode_steps = 0: expected greater than"):
        HeaveCraneVectorEnv(num_envs=2, max_episode_steps=0)


def test_numpy_scalars_are_numbers() -> None:
    env = gym.make(ENV_ID, control_hz=np.int64(50))
    assert env.unwrapped.task.control_hz == 50.0
    assert HeaveCraneEnv("A", max_episode_steps=np.int32(10)).task.max_steps == 10
    config = EnvConfig(control_hz=np.float32(25), sensor_noise=np.bool_(False))
    assert config.control_hz == 25.0 and config.sensor_noise is False
    assert EnvConfig(max_episode_steps=np.int64(7)).episode_steps == 7


@pytest.mark.parametrize(
    "action",
    [
        {"x": 1.0},
        "0.5, 0.5",
        np.array([0.1 + 1j, 0.0]),
        np.array([True, False]),
        np.zeros((1, 2)),
        [[0.1], [0.2, 0.3]],
        None,
    ],
    ids=["dict", "str", "complex", "bool", "shape-1x2", "ragged", "none"],
)
def test_actions_of_the_wrong_kind_are_refused_as_actions(action: object) -> None:
    env = HeaveCraneEnv("A", model="kinematic")
    env.reset(seed=0)
    before = env.task.batch.state.copy()
    with pytest.raises(ValueError, match=r"^action"):
        env.step(action)  # type: ignore[arg-type]
    np.testing.assert_array_equal(env.task.batch.state, before)


def test_integer_actions_are_real_numbers() -> None:
    env = HeaveCraneEnv("A", model="kinematic")
    env.reset(seed=0)
    env.step(np.array([1, 0]))
    env.step([0, -1])


# --- the time limit follows the rate ----------------------------------------------------------
def test_time_limit_follows_the_control_rate() -> None:
    # scenario A lasts 20 s: 2000 steps at 100 Hz (a 50 Hz step count would end at 10 s)
    env = gym.make(ENV_ID, model="kinematic", control_hz=100)
    env.reset(seed=0)
    zero = np.zeros(2, dtype=np.float32)
    steps = 0
    truncated = False
    while not truncated and steps < 2100:
        _, _, terminated, truncated, info = env.step(zero)
        steps += 1
        assert not terminated
    assert steps == 2000 and truncated
    assert info["time"] == pytest.approx(20.0)
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", control_hz=100)
    assert venv.unwrapped.task.max_steps == 2000
    # an explicit limit still ends episodes earlier
    assert HeaveCraneVectorEnv(num_envs=2, max_episode_steps=30).task.max_steps == 30


# --- reward weights follow the reward table ----------------------------------------------------
def test_reward_weights_are_validated() -> None:
    weights = RewardWeights(tracking=2.0)
    assert weights.pendulum_angle == 2.0 and weights.tracking_scale == 0.1  # defaults kept
    with pytest.raises(ValueError):
        RewardWeights(pendulum_angle_scale=0.0)


# --- round 3 of the hostile-user probes (issue 26) --------------------------------------------
def test_step_after_the_episode_ended_or_after_close_raises_reset_needed() -> None:
    """The raw env stepped on past its truncation and after close(): both now need a reset,
    which starts an episode again."""
    env = HeaveCraneEnv("A", model="kinematic", max_episode_steps=3)
    env.reset(seed=0)
    ends = [env.step(np.zeros(2))[3] for _ in range(3)]
    assert ends == [False, False, True]
    with pytest.raises(ResetNeeded, match="after the episode ended"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    env.step(np.zeros(2))  # a new episode steps
    env.close()
    with pytest.raises(ResetNeeded, match="after close"):
        env.step(np.zeros(2))
    env.reset(seed=0)
    assert env.step(np.zeros(2))[4]["time"] > 0.0  # stepping again


def test_step_after_termination_raises_reset_needed() -> None:
    env = HeaveCraneEnv("A", model="kinematic", max_tool_point_error=1e-6)
    env.reset(seed=0)
    terminated = False
    for _ in range(50):
        _, _, terminated, truncated, _ = env.step(np.ones(2))
        if terminated or truncated:
            break
    assert terminated
    with pytest.raises(ResetNeeded):
        env.step(np.zeros(2))


@pytest.mark.parametrize("make", ["vector", "single"])
def test_numpy_integer_seeds_are_seeds(make: str) -> None:
    """make_vec(...).reset(seed=np.int64(5)) raised TypeError ('not iterable'); a numpy
    integer now seeds as the int does, alone or in a per-row list, in both envs."""
    if make == "vector":
        env = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                           model="kinematic")  # fmt: skip
        rows = [np.int64(5), np.uint16(6)]
    else:
        env = gym.make(ENV_ID, model="kinematic")
        rows = None
    expected, _ = env.reset(seed=5)
    np.testing.assert_array_equal(env.reset(seed=np.int64(5))[0], expected)
    if rows is not None:
        np.testing.assert_array_equal(env.reset(seed=rows)[0], expected)
        np.testing.assert_array_equal(env.reset(seed=np.array([5, 6]))[0], expected)
        for bad in (True, 1.5, "5", [5.0, 6], [5]):
            with pytest.raises(ValueError, match="seed"):
                env.reset(seed=bad)


@pytest.mark.parametrize(
    ("weights", "named"),
    [
        ({"tracking": 1e308, "tracking_scale": 1e-308}, "reward_weights.tracking = 1e+308"),
        ({"pendulum_angle": 1e7}, "reward_weights.pendulum_angle = 10000000.0"),
        ({"pendulum_rate_scale": 1e-9}, "reward_weights.pendulum_rate_scale = 1e-09"),
    ],
)
def test_reward_weights_that_overflow_are_refused(weights: dict, named: str) -> None:
    """``tracking = 1e308, tracking_scale = 1e-308`` passed and made every reward NaN."""
    with pytest.raises(ValueError, match=re.escape(named)):
        EnvConfig(reward_weights=weights)


def test_the_most_extreme_accepted_weights_give_finite_rewards() -> None:
    """Every weight at its bound and every scale at its bound, a full-deflection action on the
    hydraulic tier until the episode ends: each reward and term is finite."""
    from heave_gym.envs.config import MAX_REWARD_WEIGHT, MIN_REWARD_SCALE

    extreme = {name: (MIN_REWARD_SCALE if name.endswith("_scale") else MAX_REWARD_WEIGHT)
               for name in RewardWeights.model_fields}  # fmt: skip
    env = HeaveCraneEnv("A", reward_weights=extreme, max_tool_point_error=10.0)
    env.reset(seed=0)
    rewards = []
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(np.ones(2))
        rewards.append(reward)
        assert all(math.isfinite(v) for v in info["reward_terms"].values()), info
        if terminated or truncated:
            break
    assert all(math.isfinite(r) for r in rewards) and max(rewards) > 1e6  # the floor lifts


def test_an_absurd_payload_mass_is_refused_naming_it() -> None:
    """pendulum.mass = 1e30 was accepted and building the env raised ZeroDivisionError in the
    stiffness screen."""
    with pytest.raises(ValueError, match=r"pendulum\.mass = 1e\+30: expected less than or"):
        EnvConfig(params={"pendulum": {"mass": 1e30}})
    with pytest.raises(ValueError, match=r"pendulum\.mass"):
        gym.make(ENV_ID, params={"pendulum": {"mass": 1e20}})


def test_a_malformed_scenario_yaml_is_a_value_error(tmp_path: Path) -> None:
    """yaml's ParserError escaped; docs/howto.md promises ValueError (yaml's message kept)."""
    path = tmp_path / "broken.yaml"
    path.write_text("duration: 10\nreference: [1, 2\n")
    with pytest.raises(ValueError, match=r"broken\.yaml' is not valid YAML: expected ',' or "
                       r"']', but got '<stream end>' \(line 3, column 1; while parsing a flow "
                       r"sequence from line 2, column 12\)$"):  # fmt: skip
        load_scenario(path)
    with pytest.raises(ValueError, match="not valid YAML"):
        gym.make(ENV_ID, scenario=str(path))
