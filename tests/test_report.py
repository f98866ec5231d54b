"""The benchmark report: its sections and definitions, statistics that hide no failure,
numbers printed to the precision their intervals support, summary.csv against results.csv,
and figures that are valid and not blank."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from heave_gym import benchmark
from heave_gym.benchmark import summary
from heave_gym.benchmark.report import BUILTIN_DESCRIPTIONS, render_report
from heave_gym.evaluation import BUILTIN_POLICIES, NOT_A_GIT_CHECKOUT, summarize

SCENARIO = "A"
POLICIES = (*BUILTIN_POLICIES, "sac_A_s0")
SEEDS = (11, 12)
SECTIONS = (
    "## The answer",
    "## What was run",
    "## Metrics",
    "## How to read the numbers",
    "## Summary",
    "## Robustness splits",
    f"## Scenario {SCENARIO}",
)
ESTIMATE = re.compile(r"(-?\d+(?:\.\d+)?) ± (\d+(?:\.\d+)?)")


@pytest.fixture(scope="module")
def run(small_benchmark: tuple[Path, dict[str, Any]]) -> tuple[Path, dict[str, Any]]:
    """The session's small benchmark (tests/conftest.py): scenario A, the built-ins and one
    shipped agent, two seeds."""
    _, results = small_benchmark
    config = results["config"]
    assert (config["scenarios"], config["policies"], config["seeds"]) == (
        [SCENARIO], list(POLICIES), list(SEEDS))  # fmt: skip
    return small_benchmark


def _decimals(number: str) -> int:
    return len(number.split(".")[1]) if "." in number else 0


def _significant_digits(number: str) -> int:
    """Significant digits of a printed number; an integer's trailing zeros are rounding
    ("730" is two digits, printed to the tens)."""
    digits = number.replace("-", "").replace(".", "").lstrip("0")
    return len(digits if "." in number else digits.rstrip("0")) or 1


def test_report_has_every_section_in_order(run: tuple[Path, dict[str, Any]]) -> None:
    out, _ = run
    report = (out / "report.md").read_text()
    positions = [report.find(section) for section in SECTIONS]
    assert all(p >= 0 for p in positions), dict(zip(SECTIONS, positions, strict=True))
    assert positions == sorted(positions), "sections out of order"
    run_info = report[positions[1] : positions[2]]
    expected = (
        "**Seeds**: [11, 12]",
        "**Model tier**: `hydraulic`",
        "**Command**: `heave-gym benchmark`",
        "**Versions**: python",
        "**Git commit**",
    )
    for item in expected:
        assert item in run_info, item
    assert "Primary metric: residual q4 (°)" in run_info  # scenario A's primary_metric
    assert "None" not in run_info


def test_the_release_angle_is_not_shown_where_it_is_every_policys(run) -> None:
    """A's payload starts at 45°: its peak |q4| is that angle for every policy (44.8°), so its
    table drops the column and says so; B starts at rest and keeps it."""
    out, results = run
    paper = ("none", "analytic-nocomp", "analytic")  # the agent and lqr-kf differ by < 1°
    peaks = {c["peak_pendulum_angle_deg"] for c in results["cells"] if c["policy"] in paper}
    assert max(peaks) - min(peaks) < 0.1 and min(peaks) > 44.0  # the release angle, all alike
    assert min(c["peak_pendulum_angle_deg"] for c in results["cells"]) > 44.0
    assert "peak_pendulum_angle_deg" not in [m.name for m in summary.scenario_metrics("A")]
    assert "peak_pendulum_angle_deg" in [m.name for m in summary.scenario_metrics("B")]
    section = (out / "report.md").read_text().split(f"## Scenario {SCENARIO}")[1]
    header = next(line for line in section.splitlines() if line.startswith("| policy |"))
    assert "peak q4 (°)" not in header and "residual q4 (°)" in header
    assert "Not shown: peak q4 (°)" in section


def test_report_defines_every_policy_and_metric(run: tuple[Path, dict[str, Any]]) -> None:
    out, _ = run
    report = (out / "report.md").read_text()
    for policy in BUILTIN_POLICIES:
        assert f"- `{policy}`: {BUILTIN_DESCRIPTIONS[policy]}" in report
    glossary = report[report.find("## Metrics") : report.find("## How to read")]
    for info in summary.METRICS:
        row = next(line for line in glossary.splitlines() if f"(`{info.name}`)" in line)
        assert info.label in row
        assert len(row.split(" | ")) == 4, f"{info.name}: a bare | splits the table row"
    assert "`normalised_score`" in glossary
    assert "q4 is the payload angle" in glossary and "∞" in glossary


def test_no_number_has_more_digits_than_its_interval(run: tuple[Path, dict[str, Any]]) -> None:
    out, _ = run
    report = (out / "report.md").read_text()
    estimates = ESTIMATE.findall(report)
    assert len(estimates) > 10
    for mean, half in estimates:
        assert _significant_digits(half) <= 2, f"{mean} ± {half}"
        assert _decimals(mean) == _decimals(half), f"{mean} ± {half}"
    assert not re.search(r"\de[-+]\d", report), "a number in e-notation (float noise?)"
    assert "± 0 " not in report and "± 0|" not in report


def test_zero_width_interval_prints_as_exact() -> None:
    """Identical seeds (or float noise around zero) print as exact, never as "± 7.53e-17".

    (The zero action no longer repeats itself across seeds on the full model: the drive's
    pressure transmitters are noisy and seeded per episode, docs/model.md §8.1.)"""
    stat = summary.statistic([0.454e-3] * 5, scale=1e3)
    assert stat.n == 5
    assert summary.format_statistic(stat, summary.metric_info("rms_tool_point_error")) == (
        "0.454 (exact)"
    )
    assert summary.format_estimate(0.454, 7.53e-17) == "0.454 (exact)"
    assert summary.format_estimate(-2.6e-16, 0.0) == "0 (exact)"


def test_format_estimate_rounds_to_the_interval() -> None:
    assert summary.format_estimate(29.9123, 0.137) == "29.91 ± 0.14"
    assert summary.format_estimate(10512.0, 34.2) == "10512 ± 34"
    assert summary.format_estimate(10512.0, 340.0) == "10510 ± 340"
    assert summary.format_estimate(9.96, 0.996) == "10.0 ± 1.0"  # 0.996 rounds up a decade
    assert summary.format_estimate(5.0, math.nan) == "5"  # one seed: no interval
    assert summary.format_estimate(-0.004, 6.3) == "0.0 ± 6.3"  # no "-0.0"


def _records(settling: list[float]) -> list[dict[str, Any]]:
    """Synthetic cells of scenario A: `analytic` with the given settling times, the zero
    action and `analytic-nocomp` with fixed values."""
    records = []
    for policy, rms in (("none", 0.4), ("analytic-nocomp", 0.3), ("analytic", 0.1)):
        for k, seed in enumerate(range(len(settling))):
            record: dict[str, Any] = {
                "policy": policy,
                "scenario": SCENARIO,
                "seed": seed,
                "model": "hydraulic",
            }
            for info in summary.METRICS:
                record[info.name] = 1.0 + 0.01 * k
            record["rms_pendulum_angle_deg"] = rms * 50 + 0.1 * k
            record["settling_time"] = settling[k] if policy == "analytic" else math.inf
            records.append(record)
    return records


def test_infinite_settling_is_k_of_n_never_a_mean_of_the_finite_part() -> None:
    settling = [1.0, math.inf, 2.0, math.inf, math.inf]
    stat = summary.statistic(settling)
    assert (stat.n, stat.finite) == (5, 2)
    assert math.isnan(stat.mean) and math.isinf(stat.median)
    info = summary.metric_info("settling_time")
    assert summary.format_statistic(stat, info) == "∞ (settled in 2 of 5)"
    # results.json and `heave-gym evaluate` share the rule: no mean over the finite part
    assert math.isnan(summarize(settling)["mean"]) and summarize(settling)["finite"] == 2
    records = _records(settling)
    config = benchmark.BenchmarkConfig((SCENARIO,), POLICIES, tuple(range(5)))
    results = {"cells": records, "git_commit": NOT_A_GIT_CHECKOUT, "versions": {}, "command": None}
    report = render_report(config, results, [])
    row = next(line for line in report.splitlines() if line.startswith("| analytic |"))
    columns = [m.name for m in summary.scenario_metrics(SCENARIO)]  # the scenario's table
    settling_cell = row.split(" | ")[1 + columns.index("settling_time")]
    assert settling_cell == "∞ (settled in 2 of 5)"
    assert "1.5" not in row
    assert "**Git commit**: not a git checkout." in report
    rows = summary.summary_rows(
        records, (SCENARIO,), {SCENARIO: POLICIES}, {SCENARIO: "rms_pendulum_angle_deg"}
    )
    settled = next(r for r in rows if r["policy"] == "analytic" and r["metric"] == "settling_time")
    assert (settled["n"], settled["finite"], settled["mean"]) == (5, 2, "")


def test_best_only_among_policies_attempting_the_task_and_outside_intervals() -> None:
    info = summary.metric_info("rms_tool_point_error")
    zero = summary.statistic([0.001, 0.001, 0.001])  # holds still: smallest error, no attempt
    near = summary.statistic([0.0020, 0.0021, 0.0022])
    far = summary.statistic([0.0100, 0.0110, 0.0120])
    overlapping = summary.statistic([0.0019, 0.0022, 0.0025])
    assert summary.best_policy({"none": zero, "a": near, "b": far}, info) == "a"
    assert summary.best_policy({"none": zero, "a": near, "b": overlapping}, info) is None
    assert summary.best_policy({"none": zero, "a": near}, info) is None  # nobody to beat
    single = summary.statistic([0.002])
    assert summary.best_policy({"a": single, "b": summary.statistic([0.01])}, info) is None
    returns = summary.metric_info("episode_return")  # more is better
    assert summary.best_policy({"a": near, "b": far}, returns) == "b"


def test_normalised_score_is_zero_for_the_zero_action_one_for_the_baseline(
    run: tuple[Path, dict[str, Any]],
) -> None:
    _, results = run
    scores, reason = summary.normalised_scores(
        results["cells"], SCENARIO, "rms_pendulum_angle_deg", POLICIES
    )
    assert reason is None
    assert scores["none"].mean == pytest.approx(0.0, abs=1e-12)
    assert scores["analytic"].mean == pytest.approx(1.0, abs=1e-12)
    cells = [c for c in results["cells"] if c["policy"] in ("none", "analytic-nocomp", "analytic")]
    means = {
        p: np.mean([c["rms_pendulum_angle_deg"] for c in cells if c["policy"] == p])
        for p in ("none", "analytic-nocomp", "analytic")
    }
    expected = (means["none"] - means["analytic-nocomp"]) / (means["none"] - means["analytic"])
    assert scores["analytic-nocomp"].mean == pytest.approx(expected, rel=1e-9)


def test_summary_csv_agrees_with_results_csv(run: tuple[Path, dict[str, Any]]) -> None:
    out, _ = run
    with (out / "results.csv").open(newline="") as handle:
        cells = list(csv.DictReader(handle))
    with (out / "summary.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    checked = 0
    for row in rows:
        if row["metric"].startswith((summary.NORMALISED_SCORE, summary.RATIO)):
            continue
        info = summary.metric_info(row["metric"])
        assert row["unit"] == info.unit
        values = [
            float(c[info.name]) * info.scale
            for c in cells
            if c["policy"] == row["policy"] and c["scenario"] == row["scenario"]
        ]
        assert int(row["n"]) == len(values) == len(SEEDS)
        assert int(row["finite"]) == sum(math.isfinite(v) for v in values)
        assert float(row["median"]) == pytest.approx(np.median(values), rel=1e-12)
        if row["mean"]:
            assert float(row["mean"]) == pytest.approx(np.mean(values), rel=1e-12)
        else:
            assert not all(math.isfinite(v) for v in values)
        checked += 1
    assert checked == len(POLICIES) * len(summary.METRICS)
    scores = [r for r in rows if r["metric"].startswith(summary.NORMALISED_SCORE)]
    assert {r["policy"] for r in scores} == set(POLICIES)
    # the ratio to the baseline: the per-seed primary metric over analytic's on that seed
    ratios = {r["policy"]: r for r in rows if r["metric"].startswith(summary.RATIO)}
    assert set(ratios) == set(POLICIES)
    assert float(ratios["analytic"]["mean"]) == pytest.approx(1.0)
    metric = ratios["none"]["metric"].split(":", 1)[1]
    by = {(c["policy"], c["seed"]): float(c[metric]) for c in cells}
    expected = [by["none", str(s)] / by["analytic", str(s)] for s in SEEDS]
    assert float(ratios["none"]["mean"]) == pytest.approx(np.mean(expected), rel=1e-12)


def test_every_png_is_valid_not_blank_and_in_the_report(run: tuple[Path, dict[str, Any]]) -> None:
    from matplotlib import image

    out, _ = run
    report = (out / "report.md").read_text()
    pngs = sorted(out.glob("*.png"))
    names = {path.name for path in pngs}
    assert {"summary.png", f"series_{SCENARIO}.png", f"metrics_{SCENARIO}.png"} <= names
    for path in pngs:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path.name
        pixels = image.imread(path)
        assert pixels.ndim == 3 and min(pixels.shape[:2]) > 100, path.name
        colours = np.unique(pixels.reshape(-1, pixels.shape[2]).round(2), axis=0)
        assert len(colours) > 20, f"{path.name} looks blank"
        assert f"]({path.name})" in report, f"{path.name} is not linked from the report"


def test_a_primary_metric_that_is_no_report_metric_is_named(monkeypatch, tmp_path: Path) -> None:
    import heave_gym.envs

    real = heave_gym.envs.load_scenario
    monkeypatch.setattr(
        heave_gym.envs,
        "load_scenario",
        lambda name: real(name, overrides={"primary_metric": "rms_error"}),
    )
    from heave_gym.benchmark.summary import primary_metrics

    with pytest.raises(ValueError, match="scenario 'A': primary_metric: metric 'rms_error'"):
        primary_metrics(["A"])
    # the benchmark refuses it before any cell runs
    from heave_gym.benchmark.run import BenchmarkConfig, BenchmarkError, validate

    config = BenchmarkConfig(("A",), ("none",), (1000,))
    with pytest.raises(BenchmarkError, match="primary_metric"):
        validate(config, tmp_path / "out")


def test_video_shows_the_baseline_beside_the_contender(run: tuple[Path, dict[str, Any]]) -> None:
    from PIL import Image

    from heave_gym.benchmark.video import VIDEO_FPS, contender, make_videos

    out, results = run
    config = benchmark.BenchmarkConfig((SCENARIO,), POLICIES, SEEDS)
    from heave_gym.benchmark.policies import agent_staleness

    # a current agent is the contender; a stale one never is (then analytic-nocomp)
    current = agent_staleness("sac_A_s0") is None
    expected = "sac_A_s0" if current else "analytic-nocomp"
    assert contender(results["cells"], SCENARIO, POLICIES) == expected
    names = make_videos(config, results["cells"], out, seconds=1.0)
    assert names == [f"video_{SCENARIO}.gif"]
    with Image.open(out / names[0]) as gif:
        assert gif.format == "GIF"
        assert gif.n_frames == 1 + VIDEO_FPS  # the reset frame and one per 0.1 s
        gif.seek(gif.n_frames - 1)
        frame = np.asarray(gif.convert("RGB"))
    half = frame.shape[1] // 2
    left, right = frame[:, : half - 2], frame[:, half + 2 :]
    for side in (left, right):
        assert len(np.unique(side.reshape(-1, 3), axis=0)) > 10, "a blank side"
    assert not np.array_equal(left, right)  # labels and (after 1 s) the crane differ
    report = render_report(config, results, names)
    assert f"[video_{SCENARIO}.gif](video_{SCENARIO}.gif)" in report


def test_learning_curves_one_panel_per_run(tmp_path: Path) -> None:
    """Runs of scenarios with different episode lengths get their own axes."""
    import json

    from matplotlib import image

    from heave_gym.benchmark.plots import learning_curves

    runs = []
    for name, scale in (("sac_A", 1000.0), ("ppo_SeaState", 3000.0)):
        run_dir = tmp_path / name
        run_dir.mkdir()
        history = [
            {
                "timesteps": 1000 * k,
                "agent": {"episode_return": scale * k / 5},
                "analytic": {"episode_return": scale},
            }
            for k in range(1, 6)
        ]
        (run_dir / "evaluations.json").write_text(json.dumps(history))
        runs.append(run_dir)
    assert learning_curves(runs, tmp_path) == ["learning_curves.png"]
    pixels = image.imread(tmp_path / "learning_curves.png")
    assert pixels.shape[0] > pixels.shape[1] * 0.35  # two rows of panels (one row: 0.23)
    assert len(np.unique(pixels.reshape(-1, pixels.shape[2]).round(2), axis=0)) > 20


def test_a_shipped_agent_is_described_from_its_metadata() -> None:
    from heave_gym.benchmark.report import policy_description
    from heave_gym.evaluation import agent_metadata, pretrained_agents

    assert "sac_A_s0" in pretrained_agents()
    steps = agent_metadata("sac_A_s0")["timesteps_done"]
    text = policy_description("sac_A_s0")
    assert "SAC agent trained on `HeaveCrane-ScenarioA-v0`" in text
    assert f"{steps:,} steps".replace(",", " ") in text


def test_video_without_its_dependencies_is_one_clear_error(monkeypatch) -> None:
    import importlib.util

    from heave_gym.benchmark.video import check_video
    from heave_gym.evaluation import UsageError

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "pygame" else real(name, *a)
    )
    with pytest.raises(UsageError, match="--video: pygame not installed"):
        check_video()


def test_a_model_path_is_cut_to_a_short_figure_label() -> None:
    from heave_gym.benchmark.plots import LABEL_CHARACTERS, short_name

    path = "/a/long/folder/of/training/runs/sac_HeaveCrane-ScenarioC-v0_0/model.zip"
    label = short_name(path)
    assert len(label) == LABEL_CHARACTERS and label.endswith("v0_0/model.zip")
    assert short_name("sac_A") == "sac_A"


def test_video_flag_writes_and_links_a_gif(run: tuple[Path, dict[str, Any]], tmp_path) -> None:
    import shutil

    out, _ = run
    copy = tmp_path / "run"
    shutil.copytree(out, copy)  # the cells are reused; only the videos are new
    argv = [
        "--scenarios",
        SCENARIO,
        "--policies",
        *POLICIES,
        "--seeds",
        *map(str, SEEDS),
        "--out",
        str(copy),
        "--jobs",
        "1",
        "--video",
    ]
    assert benchmark.main(argv) == 0
    assert (copy / f"video_{SCENARIO}.gif").read_bytes()[:6] == b"GIF89a"
    assert f"[video_{SCENARIO}.gif](video_{SCENARIO}.gif)" in (copy / "report.md").read_text()


def test_learning_curves_band_over_seeds_against_steps_and_wall_time(tmp_path: Path) -> None:
    """Three training seeds of one agent are one row: their mean and range on a common grid,
    against env steps, wall time and the CPU time of learning, with the baseline's line."""
    import json

    from matplotlib import image

    from heave_gym.benchmark import plots

    runs = []
    for seed, slope in enumerate((1.0, 2.0, 3.0)):
        run_dir = tmp_path / f"sac_A_s{seed}"
        run_dir.mkdir()
        history = [{"timesteps": 1000 * k, "wall_time": 10.0 * k * (seed + 1),
                    "learning_cpu_time": 8.0 * k + seed,
                    "agent": {"episode_return": slope * k},
                    "analytic": {"episode_return": 894.0}} for k in range(1, 6)]  # fmt: skip
        (run_dir / "evaluations.json").write_text(json.dumps(history))
        runs.append(run_dir)
    groups = plots._run_curves(runs)
    assert list(groups) == ["sac_A"] and len(groups["sac_A"]) == 3
    curves = [(e["time/total_timesteps"], e["agent"]) for e in groups["sac_A"]]
    grid, mean, low, high = plots._seed_band(curves)  # type: ignore[misc]
    np.testing.assert_allclose(mean, 2.0 * grid / 1000)  # slopes 1, 2, 3: mean 2
    np.testing.assert_allclose((low, high), (grid / 1000, 3.0 * grid / 1000))
    walls = [(e["time/wall_time"], e["agent"]) for e in groups["sac_A"]]
    wall_grid, _, _, _ = plots._seed_band(walls)  # type: ignore[misc]
    assert (wall_grid.min(), wall_grid.max()) == (30.0, 50.0)  # the range all seeds cover
    cpus = [(e["time/learning_cpu_time"], e["agent"]) for e in groups["sac_A"]]
    cpu_grid, _, _, _ = plots._seed_band(cpus)  # type: ignore[misc]
    assert (cpu_grid.min(), cpu_grid.max()) == (10.0, 40.0)
    assert plots._curve_group(tmp_path / "ppo_B" / "seed_2") == "ppo_B"  # --seeds folders
    assert plots.learning_curves(runs, tmp_path) == ["learning_curves.png"]
    pixels = image.imread(tmp_path / "learning_curves.png")
    assert pixels.shape[1] > 2 * pixels.shape[0]  # one row of three panels
