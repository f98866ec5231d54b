"""The report's figures at a glance (issue 30): no two text boxes overlap, one colour per policy
(the references always their own), a policy's training runs are one policy, intervals of a
non-negative metric stay ≥ 0, the Vessel series shows surge and pitch, a run without the
references still draws the primary metric, and the report's first 40 lines hold the
per-scenario answer.

Two sources: the session's small benchmark (tests/conftest.py: scenario A, the built-ins and
one shipped agent, two seeds; the same run tests/test_report.py reads), and
synthetic cells and series (no rollout) for what that run lacks: three training runs of one
agent, a moving platform (Vessel), settling times of 0 and ∞, a skewed non-negative metric
whose Student-t interval would reach below 0.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from heave_gym import benchmark
from heave_gym.benchmark import plots, summary
from heave_gym.benchmark.cells import Cell
from heave_gym.benchmark.report import ANSWER_HEADER, render_report
from heave_gym.benchmark.statistics import results_document
from heave_gym.evaluation import BUILTIN_POLICIES

pytest.importorskip("matplotlib")

SYNTHETIC_SCENARIOS = ("A", "Vessel")
AGENT_RUNS = ("sac_A_s0", "sac_A_s1", "sac_A_s2")
SYNTHETIC_POLICIES = (*BUILTIN_POLICIES, *AGENT_RUNS)
SYNTHETIC_SEEDS = (1, 2, 3)
LEVEL = {"none": 5.0, "analytic-nocomp": 2.0, "analytic": 1.0, "lqr-kf": 0.8,
         "analytic-oracle": 0.9}  # fmt: skip
"""Each synthetic policy's size of every error (agents 1.5)."""
STEPS = 400


def _synthetic_cells(out: Path, scenarios=SYNTHETIC_SCENARIOS, policies=SYNTHETIC_POLICIES,
                     seeds=SYNTHETIC_SEEDS) -> list[dict[str, Any]]:  # fmt: skip
    """Cell records and kept series: the agent's runs only on A, the platform moving on
    Vessel (heave, surge and pitch), settling times from 0 to ∞, and a valve saturation of 0
    on two of three seeds (skewed: its Student-t interval reaches below 0)."""
    rng = np.random.default_rng(30)
    (out / "series").mkdir(parents=True, exist_ok=True)
    records = []
    t = np.linspace(0.0, 20.0, STEPS)
    for scenario in scenarios:
        moving = float(scenario == "Vessel")
        for policy in policies:
            if policy.startswith("sac_A") and scenario != "A":
                continue
            for k, seed in enumerate(seeds):
                record: dict[str, Any] = {"policy": policy, "scenario": scenario, "seed": seed,
                                          "model": "hydraulic", "split": "nominal"}  # fmt: skip
                for info in summary.METRICS:
                    value = LEVEL.get(policy, 1.5) * (1.0 + 0.3 * rng.random()) * 1e-2
                    if info.name == "settling_time":
                        value = (0.0, 0.04, 12.0, math.inf)[(k + len(policy)) % 4]
                    elif info.name == "valve_saturation_fraction":
                        value = 0.05 if k == 0 else 0.0
                    elif info.name == "episode_return":
                        value = -1e4 * value
                    record[info.name] = value
                records.append(record)
                swing = 0.1 * np.sin(3.0 * t) * np.exp(-t / (2.0 + LEVEL.get(policy, 4.0)))
                np.savez(out / "series" / f"{Cell(policy, scenario, seed).series_key}.npz",
                         time=t, tool_point=np.c_[np.sin(t) + 0.01 * rng.random(STEPS),
                                                  np.cos(t)],
                         tool_point_ref=np.c_[np.sin(t), np.cos(t)], pendulum_angle=swing,
                         platform_heave=moving * 0.5 * np.sin(t),
                         platform_surge=moving * 0.2 * np.sin(0.7 * t),
                         platform_pitch=moving * 0.02 * np.sin(0.5 * t),
                         valve=np.clip(rng.normal(size=(STEPS, 3)), -1.0, 1.0))  # fmt: skip
    return records


def _drawn_texts(fig: Any) -> list[tuple[str, Any]]:
    """Every text the rendered figure shows, with its window extent (px): titles, labels,
    tick labels inside the view, annotations, legend entries."""
    from matplotlib.text import Text

    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    hidden = set()
    for axes in fig.axes:
        for axis, (low, high) in ((axes.xaxis, axes.get_xlim()), (axes.yaxis, axes.get_ylim())):
            low, high = min(low, high), max(low, high)
            span = high - low
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                if not low - 1e-9 * span <= tick.get_loc() <= high + 1e-9 * span:
                    hidden.update((id(tick.label1), id(tick.label2)))
    boxes = []
    for text in fig.findobj(Text):
        if id(text) in hidden or not text.get_visible() or not text.get_text().strip():
            continue
        if text.axes is not None and not text.axes.get_visible():
            continue
        boxes.append((text.get_text(), text.get_window_extent(renderer)))
    return boxes


GAP = 1.0
"""Two texts closer than this (px) touch: "100×200×" reads as one label."""


def _overlaps(boxes: list[tuple[str, Any]]) -> list[tuple[str, str]]:
    """The pairs of texts whose boxes overlap or come within :data:`GAP` of each other."""
    found = []
    for i, (text_a, a) in enumerate(boxes):
        for text_b, b in boxes[i + 1 :]:
            width = min(a.x1, b.x1) - max(a.x0, b.x0)
            height = min(a.y1, b.y1) - max(a.y0, b.y0)
            if width > -GAP and height > -GAP:
                found.append((text_a, text_b))
    return found


@pytest.fixture(scope="module")
def figures(small_benchmark, tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict[str, Any]]:
    """Every figure make_plots draws, for the shared benchmark run and for the synthetic cells,
    captured as it is saved: its PNG path, text boxes and point charts (per axes: title, the
    y labels top to bottom, the marker colours, the error bars' x ends)."""
    import matplotlib.colors

    captured: dict[str, dict[str, Any]] = {}
    original = plots.save_figure

    def capture(fig: Any, path: Path) -> None:
        original(fig, path)
        panels = []
        for axes in fig.axes:
            ticks = zip(axes.get_yticks(), axes.get_yticklabels(), strict=True)
            labels = [t.get_text() for _, t in sorted(ticks, key=lambda pair: -pair[0])]
            colours, ends = [], []
            for container in axes.containers:
                line = container.lines[0]
                colours.append(matplotlib.colors.to_hex(line.get_color()))
                for collection in container.lines[2]:
                    for segment in collection.get_segments():
                        ends.extend(np.asarray(segment)[:, 0])
            panels.append({"title": axes.get_title(), "ylabel": axes.get_ylabel(),
                           "labels": labels, "colours": colours, "ends": ends})  # fmt: skip
        source = re.sub(r"\d+$", "", path.parent.name)  # mktemp's folder: "synthetic0"
        captured[f"{source}/{path.name}"] = {
            "path": path, "texts": _drawn_texts(fig), "panels": panels,
            "legend": [t.get_text() for legend in fig.legends for t in legend.get_texts()],
        }  # fmt: skip

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(plots, "save_figure", capture)
        out, results = small_benchmark
        real = tmp_path_factory.mktemp("real")
        (real / "series").symlink_to(out / "series")
        config = _config(results)
        plots.make_plots(config, results["cells"], real)
        synthetic = tmp_path_factory.mktemp("synthetic")
        records = _synthetic_cells(synthetic)
        config = benchmark.BenchmarkConfig(SYNTHETIC_SCENARIOS, SYNTHETIC_POLICIES, SYNTHETIC_SEEDS)
        plots.make_plots(config, records, synthetic)
        quick = tmp_path_factory.mktemp("quick")  # --quick with an agent only: no references
        records = _synthetic_cells(quick, ("A",), ("sac_A_s0",), (1,))
        plots.make_plots(benchmark.BenchmarkConfig(("A",), ("sac_A_s0",), (1,)), records, quick)
    return captured


def _config(results: dict[str, Any]) -> benchmark.BenchmarkConfig:
    config = results["config"]
    return benchmark.BenchmarkConfig(tuple(config["scenarios"]), tuple(config["policies"]),
                                     tuple(config["seeds"]))  # fmt: skip


def _panels(figures: dict[str, dict[str, Any]], prefix: str) -> Iterator[tuple[str, dict]]:
    for name, figure in figures.items():
        if name.split("/")[1].startswith(prefix):
            for panel in figure["panels"]:
                yield name, panel


def test_every_figure_is_a_png_without_overlapping_text(figures) -> None:
    from matplotlib import image

    kinds = {name.split("/")[1].split("_")[0].removesuffix(".png") for name in figures}
    assert kinds == {"summary", "series", "metrics"}
    assert len(figures) == 3 + 5 + 3  # the real run's three, A and Vessel's five, quick's three
    for name, figure in figures.items():
        pixels = image.imread(figure["path"])
        assert pixels.ndim == 3 and min(pixels.shape[:2]) > 100, name
        assert len(figure["texts"]) > 10, name
        assert not _overlaps(figure["texts"]), (
            f"{name}: overlapping text {_overlaps(figure['texts'])}"
        )


def test_the_overlap_check_sees_an_overlap() -> None:
    """The check above can fail: a title drawn over a panel's title is caught."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(6, 4))
    axes[0, 0].set_title("RMS error (mm)")
    fig.suptitle("a two-line figure title\nthat runs into the first row", y=0.93)
    assert _overlaps(_drawn_texts(fig))
    plt.close(fig)


def test_one_colour_per_policy_and_the_references_always_theirs(figures) -> None:
    checked = 0
    for name, panel in [*_panels(figures, "summary"), *_panels(figures, "metrics")]:
        if not panel["colours"]:
            continue
        shown = [label for label in panel["labels"] if label]
        assert len(shown) == len(set(shown)), f"{name}: a policy twice in {panel['title']}"
        if len(panel["colours"]) == len(shown):  # no ∞ centre (drawn as text, no point)
            assert len(set(panel["colours"])) == len(shown), f"{name}: {panel['title']}"
            for label, colour in zip(shown, panel["colours"], strict=True):
                if label in plots.REFERENCE_COLOURS:
                    assert colour == plots.REFERENCE_COLOURS[label], (name, label)
                checked += 1
    assert checked > 50
    # the references' colours do not depend on which policies ran, or in which order
    one = plots.PolicyStyles(("sac_A_s0", "analytic", "none"))
    other = plots.PolicyStyles((*reversed(BUILTIN_POLICIES), "ppo_B_s0", "sac_A_s1"))
    for reference in ("none", "analytic"):
        assert one.colour(reference) == other.colour(reference) == plots.REFERENCE_COLOURS[
            reference]  # fmt: skip
    assert len(set(plots.REFERENCE_COLOURS.values()) | set(plots.FAMILY_COLOURS)) == len(
        plots.REFERENCE_COLOURS) + len(plots.FAMILY_COLOURS)  # fmt: skip
    many = plots.PolicyStyles([f"agent{k}_A_s0" for k in range(30)])
    assert len({many.colour(f"agent{k}_A") for k in range(30)}) == 30


def test_training_runs_are_one_policy_one_colour_a_style_each(figures) -> None:
    styles = plots.PolicyStyles(SYNTHETIC_POLICIES)
    assert styles.groups["sac_A"] == list(AGENT_RUNS)
    assert len({styles.colour(run) for run in AGENT_RUNS}) == 1
    assert len({str(styles(run)["linestyle"]) for run in AGENT_RUNS}) == 3
    assert len({styles(run)["marker"] for run in AGENT_RUNS}) == 3
    summary_panels = [p for n, p in _panels(figures, "summary") if n.startswith("synthetic")]
    metrics_panels = [p for n, p in _panels(figures, "metrics") if n.startswith("synthetic")]
    for panel in summary_panels + metrics_panels:
        assert not any(label.startswith("sac_A_s") for label in panel["labels"]), panel["title"]
    assert any("sac_A" in panel["labels"] for panel in summary_panels)
    legend = figures["synthetic/series_A.png"]["legend"]
    assert set(AGENT_RUNS) <= set(legend)  # the time series show each run, in one colour


def test_intervals_of_non_negative_metrics_stay_non_negative(figures) -> None:
    """Every error bar of a metric that cannot be negative ends at ≥ 0; the synthetic valve
    saturation (5 % on one seed of three, else 0) has a Student-t interval reaching below 0,
    so the check has something to catch."""
    stat = summary.statistic([0.05, 0.0, 0.0], scale=1e2)
    assert stat.mean - stat.half_width < 0.0
    non_negative = [info.label for info in summary.METRICS if info.name != "episode_return"]
    checked = 0
    for name, panel in [*_panels(figures, "metrics"), *_panels(figures, "summary")]:
        title = panel["title"].split(":")[-1].strip()
        if any(title.startswith(label) or label in panel["title"] for label in non_negative):
            assert min(panel["ends"], default=0.0) >= 0.0, (name, panel["title"])
            checked += len(panel["ends"])
    assert checked > 100


def test_the_vessel_series_shows_heave_surge_and_pitch(figures) -> None:
    labels = [p["ylabel"] for p in figures["synthetic/series_Vessel.png"]["panels"]]
    for motion in ("heave z (m)", "surge x (m)", "pitch θ (°)"):
        assert any(motion in label for label in labels), motion
    still = [p["ylabel"] for p in figures["synthetic/series_A.png"]["panels"]]
    assert not any("platform" in label for label in still)


def test_a_run_without_the_references_draws_the_primary_metric(figures) -> None:
    panels = figures["quick/summary.png"]["panels"]
    assert len(panels) == 1
    label = summary.metric_info(summary.primary_metrics(["A"])["A"]).label
    assert label in panels[0]["title"] and panels[0]["labels"] == ["sac_A"]
    assert panels[0]["colours"], "no point drawn"


def test_the_series_legend_is_outside_the_panels(figures) -> None:
    for name, figure in figures.items():
        if "series_" in name:
            assert "reference" in figure["legend"], name  # a figure legend, not a panel's


def test_the_answer_is_in_the_first_40_lines(small_benchmark, tmp_path: Path) -> None:
    out, results = small_benchmark
    head = (out / "report.md").read_text().splitlines()[:40]
    assert ANSWER_HEADER in head
    (scenario,) = results["config"]["scenarios"]
    answer = next(line for line in head if line.startswith(f"| {scenario} |"))
    info = summary.metric_info(summary.primary_metrics([scenario])[scenario])
    assert info.label in answer and "×" in answer  # the ratio to analytic with its interval
    assert any(word in answer for word in ("yes", "no"))
    assert "![" in "\n".join(head) and "(summary.png)" in "\n".join(head)
    # synthetic: two scenarios, and the agent's runs grouped
    records = _synthetic_cells(tmp_path)
    config = benchmark.BenchmarkConfig(SYNTHETIC_SCENARIOS, SYNTHETIC_POLICIES, SYNTHETIC_SEEDS)
    report = render_report(config, results_document(config, records, None), ["summary.png"])
    head = report.splitlines()[:40]
    rows = {line.split(" | ")[0][2:]: line for line in head if line.startswith("| ")}
    assert set(SYNTHETIC_SCENARIOS) <= set(rows)
    # lqr-kf has the smallest errors (LEVEL) and the oracle does not compete
    assert "`lqr-kf`" in rows["A"] and "`lqr-kf`" in rows["Vessel"]


def test_seeds_appear_as_one_policy_but_in_the_detail_tables(tmp_path: Path) -> None:
    records = _synthetic_cells(tmp_path)
    config = benchmark.BenchmarkConfig(SYNTHETIC_SCENARIOS, SYNTHETIC_POLICIES, SYNTHETIC_SEEDS)
    report = render_report(config, results_document(config, records, None), [])
    before, details = report.split("## Scenario A", 1)
    assert "sac_A_s1 " not in before.split("## What was run", 1)[1].split("## Metrics")[0]
    assert not [line for line in before.splitlines()
                if line.startswith("| A | sac_A_s")]  # fmt: skip
    summary_rows = [line for line in before.split("## Summary", 1)[1].splitlines()
                    if line.startswith("| A | sac_A")]  # fmt: skip
    assert len(summary_rows) == 1 and "| 3 × 3 |" in summary_rows[0]
    policy_lines = [line for line in before.splitlines() if line.startswith("- `sac_A")]
    assert len(policy_lines) == 1 and "3 training runs" in policy_lines[0]
    detail = [line for line in details.split("## Scenario Vessel")[0].splitlines()
              if line.startswith("| sac_A_s")]  # fmt: skip
    assert len(detail) == 3
