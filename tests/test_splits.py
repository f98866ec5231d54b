"""Robustness splits (configs/splits.yaml, heave_gym.evaluation.splits) and the benchmark's
``--splits``: every policy on every split, cells keyed and identified by split."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from heave_gym import benchmark
from heave_gym.benchmark.policies import SCENARIO_OF_ID
from heave_gym.envs import load_scenario
from heave_gym.envs.randomization import DEFAULT_RANDOMIZATION
from heave_gym.evaluation.splits import DEFAULT_SPLITS, load_splits, split_env_kwargs


def test_the_three_splits_are_defined_and_nominal_is_the_default() -> None:
    assert set(load_splits()) >= {"nominal", "randomized", "ood"}
    assert DEFAULT_SPLITS == ("nominal",)
    kwargs = split_env_kwargs(["nominal", "randomized"], "A", {"action_mode": "residual",
                                                              "randomize": True})  # fmt: skip
    assert kwargs["nominal"] == {"action_mode": "residual", "randomize": False}  # split wins
    assert kwargs["randomized"]["randomize"] is True
    with pytest.raises(ValueError, match="unknown split 'calm'"):
        split_env_kwargs(["calm"], "A", {})


def test_ood_lies_beyond_the_randomisation_and_the_scenario_draws() -> None:
    ood = load_splits()["ood"]
    plant = ood.plant
    assert plant["pendulum.mass"] > max(DEFAULT_RANDOMIZATION["pendulum.mass"])
    for name in ("valve_command_latency", "mru_latency"):
        assert plant[f"sensors.{name}"] > max(DEFAULT_RANDOMIZATION[f"sensors.{name}"]), name
    hs = ood.env_kwargs("SeaState")["scenario_overrides"]["heave"]["hs"]
    assert min(hs) >= max(load_scenario("SeaState").heave.hs)


def test_every_split_builds_on_every_scenario_and_ood_heaves_harder() -> None:
    heave = {}
    for env_id, scenario in SCENARIO_OF_ID.items():
        for split, kwargs in split_env_kwargs(list(load_splits()), scenario, {}).items():
            env = gym.make(env_id, model="kinematic", **kwargs)
            try:
                env.reset(seed=1000)
                zs = [env.step(np.zeros(env.action_space.shape))[4]["platform_heave"]
                      for _ in range(200)]  # fmt: skip
            finally:
                env.close()
            heave[scenario, split] = float(np.std(zs))
    assert heave["SeaState", "ood"] > heave["SeaState", "nominal"]


def test_benchmark_runs_every_policy_on_every_split(tmp_path: Path) -> None:
    config = benchmark.BenchmarkConfig(("A",), ("none", "analytic"), (11, 12), "kinematic",
                                       ("nominal", "ood"))  # fmt: skip
    results = benchmark.run_benchmark(config, tmp_path, command=["test"])
    names = sorted(p.stem for p in (tmp_path / "cells").glob("*.json"))
    # the tier follows the split in a cell's name (a kinematic run keeps its own cells)
    assert names == sorted(f"{p}__A__{s}{suffix}__kinematic" for p in ("none", "analytic")
                           for s in (11, 12) for suffix in ("", "__ood"))  # fmt: skip
    ood = json.loads((tmp_path / "cells" / "analytic__A__11__ood__kinematic.json").read_text())
    nominal = json.loads((tmp_path / "cells" / "analytic__A__11__kinematic.json").read_text())
    assert ood["_identity"]["split"] == "ood" and ood["split"] == "ood"
    ranges = ood["_identity"]["env_settings"]["randomize_ranges"]
    assert ranges["pendulum.mass"] == [3.5, 3.5]  # the plant, not the design rig
    assert "params" not in ood["_identity"]["env_settings"]
    assert ood["rms_pendulum_angle_deg"] != nominal["rms_pendulum_angle_deg"]
    for split in ("nominal", "ood"):
        rows = results["splits"][split]["aggregates"]
        baseline = next(r for r in rows if r["policy"] == "analytic")
        assert baseline["iqm"] == pytest.approx(1.0)  # the baseline is the score's 1
        assert baseline["improvement"] == pytest.approx(0.5)  # it ties with itself
        assert (baseline["runs"], baseline["episodes"]) == (1, 2)
    report = (tmp_path / "report.md").read_text()
    assert "### Split `ood`" in report and "IQM normalised score" in report
    summary = (tmp_path / "summary.csv").read_text().splitlines()
    assert summary[0].startswith("split,") and any(line.startswith("ood,") for line in summary)
    # a second run with another split list reuses the nominal cells
    again = benchmark.run_benchmark(
        benchmark.BenchmarkConfig(("A",), ("none", "analytic"), (11, 12), "kinematic"),
        tmp_path,
    )
    assert again["reused"] == 4


def test_training_runs_of_an_agent_aggregate_as_one_policy() -> None:
    from heave_gym.benchmark.summary import aggregate_rows, run_groups

    policies = ["none", "analytic", "sac_A_s0", "sac_A_s1", "sac_A_s2", "ppo_A"]
    assert run_groups(policies) == {"none": ["none"], "analytic": ["analytic"],
                                    "sac_A": ["sac_A_s0", "sac_A_s1", "sac_A_s2"],
                                    "ppo_A": ["ppo_A"]}  # fmt: skip
    # RMS q4 (less is better): zero action 10°, baseline 2°, the agent's runs 1.2°-1.8°
    value = {"none": 10.0, "analytic": 2.0, "sac_A_s0": 1.2, "sac_A_s1": 1.5, "sac_A_s2": 1.8,
             "ppo_A": 6.0}  # fmt: skip
    records = [{"policy": p, "scenario": "A", "seed": s, "split": "nominal",
                "rms_pendulum_angle_deg": value[p] + 0.01 * s} for p in policies
               for s in range(20)]  # fmt: skip
    rows = aggregate_rows(records, ["A"], {"A": policies}, {"A": "rms_pendulum_angle_deg"})
    by_policy = {row["policy"]: row for row in rows}
    sac = by_policy["sac_A"]
    assert (sac["runs"], sac["episodes"]) == (3, 20)
    assert sac["iqm"] == pytest.approx((10.0 - 1.5) / 8.0, abs=0.01)
    assert sac["iqm_low"] < sac["iqm"] < sac["iqm_high"]
    assert sac["improvement"] == 1.0 and by_policy["ppo_A"]["improvement"] == 0.0
    assert by_policy["none"]["iqm"] == pytest.approx(0.0, abs=1e-9)
