"""The benchmark command: its files, its numbers, resuming, and bad input."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import heave_gym
from heave_gym import benchmark
from heave_gym.benchmark.run import REPORT_MEDIA
from heave_gym.controllers import AnalyticController
from heave_gym.evaluation import json_ready
from heave_gym.metrics import episode_metrics, record_episode

SCENARIO = "A"
POLICIES = ("none", "analytic")
SEEDS = (11, 12)


def _run(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "heave_gym.benchmark", "--out", str(out), *extra],
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )


def _small(out: Path) -> dict:
    config = benchmark.BenchmarkConfig((SCENARIO,), POLICIES, SEEDS)
    return benchmark.run_benchmark(config, out, command=["test"])


def _descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (from /proc: children, their children...)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    found, frontier = [], [pid]
    while frontier:
        parent = frontier.pop()
        children = [child for child, ppid in parents.items() if ppid == parent]
        found += children
        frontier += children
    return found


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has exited and waits only to be reaped


def _wait_for_a_cell(process: subprocess.Popen, out: Path) -> None:
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and process.poll() is None:
        if len(list((out / "cells").glob("*.json"))) >= 1:
            return
        time.sleep(0.05)


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("bench")
    return out, _small(out)


def test_writes_the_files(finished: tuple[Path, dict]) -> None:
    out, results = finished
    for name in ("results.json", "results.csv", "report.md", f"series_{SCENARIO}.png"):
        assert (out / name).is_file(), name
    assert len(list((out / "cells").glob("*.json"))) == len(POLICIES) * len(SEEDS)
    on_disk = json.loads((out / "results.json").read_text())
    assert on_disk["config"]["seeds"] == list(SEEDS)
    assert set(on_disk["versions"]) >= {"python", "heave_gym", "gymnasium", "numpy"}
    assert on_disk["command"] == ["test"]
    csv_lines = (out / "results.csv").read_text().strip().splitlines()
    assert len(csv_lines) == 1 + len(POLICIES) * len(SEEDS)
    report = (out / "report.md").read_text()
    assert f"## Scenario {SCENARIO}" in report
    assert results["summary"][SCENARIO]["analytic"]["rms_tool_point_error"]["n"] == len(SEEDS)


def test_numbers_equal_direct_rollouts(finished: tuple[Path, dict]) -> None:
    _, results = finished
    cells = {(c["policy"], c["seed"]): c for c in results["cells"]}
    for seed in SEEDS:
        env = gym.make(heave_gym.envs.ENV_IDS[SCENARIO])
        episode = record_episode(env, AnalyticController(env), seed=seed)
        direct = episode_metrics(episode).as_dict()
        for key, value in direct.items():
            stored = cells[("analytic", seed)][key]
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(stored), key
            else:
                assert stored == value, key


def test_summary_is_mean_and_t_interval(finished: tuple[Path, dict]) -> None:
    _, results = finished
    values = [c["rms_tool_point_error"] for c in results["cells"] if c["policy"] == "none"]
    stats = results["summary"][SCENARIO]["none"]["rms_tool_point_error"]
    assert stats["mean"] == pytest.approx(np.mean(values))
    # two seeds: t(0.975, 1) = 12.706
    expected = 12.7062047 * np.std(values, ddof=1) / np.sqrt(2)
    assert stats["ci95"] == pytest.approx(expected, rel=1e-6)


def test_pngs_are_valid_and_not_blank(finished: tuple[Path, dict]) -> None:
    from matplotlib import image

    out, _ = finished
    pngs = sorted(out.glob("*.png"))
    assert len(pngs) >= 2
    for path in pngs:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        pixels = image.imread(path)
        assert pixels.ndim == 3 and pixels.shape[0] > 100 and pixels.shape[1] > 100
        colours = np.unique(pixels.reshape(-1, pixels.shape[2]).round(2), axis=0)
        assert len(colours) > 20, f"{path.name} looks blank"


def test_rerun_recomputes_nothing(finished: tuple[Path, dict], monkeypatch) -> None:
    out, results = finished

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a finished cell was recomputed")

    monkeypatch.setattr(benchmark.run, "run_cell", refuse)
    again = _small(out)
    assert again["cells"] == results["cells"]


def test_killed_run_resumes_to_the_same_results(
    finished: tuple[Path, dict], tmp_path: Path
) -> None:
    _, uninterrupted = finished
    out = tmp_path / "killed"
    args = [
        "--scenarios", SCENARIO, "--policies", *POLICIES, "--seeds", *map(str, SEEDS),
    ]  # fmt: skip
    process = subprocess.Popen(
        [sys.executable, "-m", "heave_gym.benchmark", "--out", str(out), *args, "--jobs", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    _wait_for_a_cell(process, out)
    workers = _descendants(process.pid)
    assert workers, "no worker processes to watch"
    process.send_signal(signal.SIGKILL)
    process.wait()
    finished_cells = len(list((out / "cells").glob("*.json")))
    assert finished_cells < len(POLICIES) * len(SEEDS), "the run finished before the kill"
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(pid) for pid in workers):
        time.sleep(0.1)
    assert not [pid for pid in workers if _alive(pid)], "workers outlived the killed run"
    result = _run(out, *args)
    assert result.returncode == 0, result.stderr
    resumed = json.loads((out / "results.json").read_text())
    assert resumed["cells"] == json.loads(json.dumps(json_ready(uninterrupted["cells"])))


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--scenarios", "Z"), "unknown scenario 'Z'"),
        (("--policies", "magic"), "unknown policy 'magic'"),
        (("--seeds", "1", "1"), "[1] given more than once"),
        (("--seeds", "-1"), "--seeds -1: expected non-negative integers"),
        (("--jobs", "0"), "--jobs 0: expected a positive number"),
        (("--jobs", "-2"), "--jobs -2: expected a positive number"),
    ],
)
def test_bad_input_stops_with_one_line(
    tmp_path: Path, extra: tuple[str, ...], message: str
) -> None:
    result = _run(tmp_path / "out", *extra)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], result.stderr
    assert not (tmp_path / "out" / "cells").exists() or not any(
        (tmp_path / "out" / "cells").iterdir()
    )


def _refused(capsys: pytest.CaptureFixture[str], out: Path, *extra: str) -> str:
    """The one line ``heave-gym benchmark`` (in process) refuses ``extra`` with, before any
    cell."""
    assert benchmark.cli.main(["--out", str(out), *extra]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1, lines
    assert not list(out.glob("cells/*.json"))
    return lines[0]


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (("--policies", "analytic", "sac_A_s1", "sac_A_s1"), "'sac_A_s1' given more than once"),
        (("--scenarios", "A", "A"), "--scenarios ['A', 'A']: 'A' given more than once"),
    ],
)
def test_a_repeated_name_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: tuple[str, ...], message: str
) -> None:
    """Each name's cells would enter every interval twice (n = 4 from two seeds)."""
    line = _refused(capsys, tmp_path / "out", *extra, "--seeds", "1000", "1001")
    assert message in line and "counted twice" in line


def test_two_names_of_one_model_file_are_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A run folder and its model.zip are one policy (refused before the model loads)."""
    run = tmp_path / "k" / "x"
    run.mkdir(parents=True)
    (run / "model.zip").write_bytes(b"not loaded before the check")
    line = _refused(capsys, tmp_path / "out", "--policies", str(run), str(run / "model.zip"))
    assert f"{str(run)!r} and {str(run / 'model.zip')!r} (one model file)" in line


def test_model_paths_that_flatten_alike_get_their_own_cells(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``k/x/model.zip`` and ``k/x_model.zip`` flattened to one name: the second cell
    overwrote the first. Each path's cells now carry a hash of its resolved path."""
    (tmp_path / "k" / "x").mkdir(parents=True)
    first, second = tmp_path / "k" / "x" / "model.zip", tmp_path / "k" / "x_model.zip"
    first.write_bytes(b"one")
    second.write_bytes(b"two")
    config = benchmark.BenchmarkConfig(("A",), ("none", str(first), str(second)), (1000,))
    keys = benchmark.run.cell_identities(config)
    assert len(keys) == len(config.cells()) == 3
    assert sorted(keys) == sorted(cell.key for cell in config.cells())
    stems = sorted(key.split("__")[0].split("+")[0] for key in keys)
    assert stems == ["k_x_model.zip", "none", "x_model.zip"]
    # the hash is of the resolved path: a relative spelling names the same cells
    monkeypatch.chdir(tmp_path)
    assert benchmark.Cell("k/x/model.zip", "A", 1000).key == config.cells()[1].key
    assert benchmark.Cell("k/../k/x", "A", 1000).key == config.cells()[1].key


def test_an_agent_with_no_cell(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A trained agent runs only on its own scenario: alone on another, nothing runs and the
    command refuses; beside a built-in, one line says so and the report is written."""
    line = _refused(capsys, tmp_path / "alone", "--policies", "sac_B_s1", "--scenarios", "A",
                    "--seeds", "1")  # fmt: skip
    assert "no cell to run" in line and "sac_B_s1: B" in line
    config = benchmark.BenchmarkConfig(("A",), ("none", "sac_B_s1"), (11,))
    results = benchmark.run_benchmark(config, tmp_path / "beside")
    lines = capsys.readouterr().err.strip().splitlines()
    assert [line for line in lines if "sac_B_s1" in line] == [
        "heave-gym benchmark: sac_B_s1 runs only on its own scenario B, not on --scenarios "
        "['A']; it has no cell"
    ]
    assert [cell["policy"] for cell in results["cells"]] == ["none"]
    assert (tmp_path / "beside" / "report.md").is_file()


def test_the_two_tiers_keep_their_cells_in_one_out(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Alternating ``--model`` into one ``--out`` evicted the other tier's cells (one key)."""
    out = tmp_path / "out"
    tiers = {model: benchmark.BenchmarkConfig(("A",), ("none",), (11,), model)
             for model in ("hydraulic", "kinematic")}  # fmt: skip
    first = {model: benchmark.run_benchmark(config, out) for model, config in tiers.items()}
    assert len(list((out / "cells").glob("*.json"))) == 2
    assert len(list((out / "series").glob("*.npz"))) == 2  # each tier's plots draw its own

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("a finished cell was recomputed")

    monkeypatch.setattr(benchmark.run, "run_cell", refuse)
    for model, config in tiers.items():
        again = benchmark.run_benchmark(config, out)
        assert again["reused"] == 1 and again["cells"] == first[model]["cells"]
    assert first["hydraulic"]["cells"] != first["kinematic"]["cells"]


def test_model_file_that_does_not_load(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    broken = tmp_path / "model.zip"
    broken.write_bytes(b"not a model")
    result = _run(tmp_path / "out", "--policies", str(broken))
    assert result.returncode == 2
    assert "does not load" in result.stderr and str(broken) in result.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes everywhere; permissions cannot fail")
def test_unwritable_out(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    result = _run(locked / "out")
    assert result.returncode == 2 and "not writable" in result.stderr


def test_out_that_is_a_file(tmp_path: Path) -> None:
    target = tmp_path / "a-file"
    target.write_text("x")
    result = _run(target)
    assert result.returncode == 2
    assert "not writable" in result.stderr and str(target) in result.stderr


def test_a_write_probe_never_meets_another_process_s(tmp_path: Path) -> None:
    """Two processes checking one --out both wrote and removed ``.write-test``: one removed the
    other's, which then failed "not writable (No such file or directory)" (6 in 3000). Each
    probe now has a name of its own: another's probe in the folder (here one that cannot be
    written over, a folder under the old name) and many concurrent checks never collide."""
    from concurrent.futures import ThreadPoolExecutor

    out = tmp_path / "out"
    for folder in (out, out / "cells"):
        (folder / ".write-test").mkdir(parents=True)
    benchmark.run._check_out(out)
    with ThreadPoolExecutor(8) as pool:
        list(pool.map(lambda _: benchmark.run._check_out(out), range(2000)))
    assert sorted(p.name for p in out.rglob("*")) == [".write-test", ".write-test", "cells"]


def test_empty_out_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                              monkeypatch: pytest.MonkeyPatch) -> None:  # fmt: skip
    """``--out ""`` wrote the report into the current directory."""
    monkeypatch.chdir(tmp_path)
    assert benchmark.cli.main(["--out", "", "--scenarios", "A", "--policies", "none"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [
        "heave-gym benchmark: --out '': expected a folder path"
    ]
    assert not list(tmp_path.iterdir())


@pytest.mark.expensive
def test_ray_executor_matches_local(finished: tuple[Path, dict], tmp_path: Path) -> None:
    pytest.importorskip("ray")
    config = benchmark.BenchmarkConfig((SCENARIO,), POLICIES, SEEDS)
    results = benchmark.run_benchmark(config, tmp_path / "ray", executor="ray")
    assert results["cells"] == finished[1]["cells"]


def test_learning_curves_from_training_logs(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    rows = ["time/total_timesteps,rollout/ep_rew_mean,eval/mean_reward,eval/analytic_mean_reward"]
    rows += [f"{k * 1000},{k * 10.0},{'' if k % 2 else k * 12.0},{'' if k % 2 else 900.0}"
             for k in range(1, 11)]  # fmt: skip
    (run / "progress.csv").write_text("\n".join(rows) + "\n")
    columns = benchmark.read_progress(run)
    assert columns["rollout/ep_rew_mean"][-1] == 100.0
    assert np.isnan(columns["eval/mean_reward"][0])
    config = benchmark.BenchmarkConfig((SCENARIO,), ("none",), (11,))
    out = tmp_path / "out"
    benchmark.run_benchmark(config, out, training_logs=[run])
    assert (out / "learning_curves.png").is_file()
    assert "learning_curves.png" in (out / "report.md").read_text()


def test_a_rerun_removes_the_figures_it_did_not_write(tmp_path: Path) -> None:
    """A second run into the same folder leaves only its own figures beside its report (not
    the first run's scenarios' or learning curves), keeps the reusable cells and series, and
    keeps files that are not the benchmark's."""
    run = tmp_path / "run"
    run.mkdir()
    rows = ["time/total_timesteps,eval/mean_reward"] + [f"{k * 1000},{k * 1.0}" for k in (1, 2)]
    (run / "progress.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "out"
    both = benchmark.BenchmarkConfig(("A", "B"), ("none",), (11,), "kinematic")
    benchmark.run_benchmark(both, out, training_logs=[run])
    first = {path.name for path in out.iterdir() if path.suffix in (".png", ".gif")}
    assert {"series_B.png", "metrics_B.png", "learning_curves.png", "summary.png"} <= first
    for name in first:  # every figure a run writes is one the cleanup knows
        assert any(Path(name).match(pattern) for pattern in REPORT_MEDIA), name
    (out / "notes.png").write_bytes(b"the user's own file")
    only_a = benchmark.BenchmarkConfig(("A",), ("none",), (11,), "kinematic")
    benchmark.run_benchmark(only_a, out)
    figures = {path.name for path in out.iterdir() if path.suffix in (".png", ".gif")}
    assert figures == {"summary.png", "series_A.png", "metrics_A.png", "notes.png"}
    report = (out / "report.md").read_text()
    for name in figures - {"notes.png"}:
        assert f"]({name})" in report, name  # the folder holds what the report shows
    assert len(list((out / "cells").glob("*.json"))) == 2  # B's cell kept for reuse
    again = benchmark.run_benchmark(both, out)
    assert again["reused"] == 2
    assert {"series_B.png", "metrics_B.png"} <= {path.name for path in out.iterdir()}


def test_bad_training_log_stops_before_rollouts(tmp_path: Path) -> None:
    result = _run(tmp_path / "out", "--training-logs", str(tmp_path / "missing"))
    assert result.returncode == 2 and "no evaluations.json or progress.csv" in result.stderr
    assert not (tmp_path / "out").exists()


def test_learning_curves_from_train_evaluations(tmp_path: Path) -> None:
    run = tmp_path / "run"
    run.mkdir()
    history = [
        {
            "timesteps": k * 500,
            "agent": {"episode_return": 10.0 * k},
            "analytic": {"episode_return": 900.0},
        }
        for k in range(1, 5)
    ]
    (run / "evaluations.json").write_text(json.dumps(history))
    columns = benchmark.read_progress(run)
    np.testing.assert_array_equal(columns["time/total_timesteps"], [500, 1000, 1500, 2000])
    np.testing.assert_array_equal(columns["eval/analytic_mean_reward"], [900.0] * 4)
    assert columns["eval/mean_reward"][-1] == 40.0


def _copy_run(source: Path, target: Path) -> Path:
    import shutil

    shutil.copytree(source, target)
    return target


def test_damaged_cells_are_recomputed_with_one_line_each(
    finished: tuple[Path, dict], tmp_path: Path
) -> None:
    source, uninterrupted = finished
    out = _copy_run(source, tmp_path / "damaged")
    cells = out / "cells"
    (cells / "analytic__A__11.json").write_bytes(b'{"policy": "\xff\xfe"}')  # bad UTF-8
    wrong = json.loads((cells / "analytic__A__12.json").read_text())
    wrong["rms_tool_point_error"] = [1, 2]  # wrong type
    (cells / "analytic__A__12.json").write_text(json.dumps(wrong))
    (cells / "none__A__12.json").write_text((cells / "none__A__11.json").read_text())  # seed 11
    missing = json.loads((cells / "none__A__11.json").read_text())
    del missing["settling_time"]
    (cells / "none__A__11.json").write_text(json.dumps(missing))
    series = out / "series" / "analytic__A__11.npz"
    series.write_bytes(series.read_bytes()[:200])  # truncated
    (out / "config.json").write_text("{not json")
    result = _run(out, "--scenarios", SCENARIO, "--policies", *POLICIES,
                  "--seeds", *map(str, SEEDS), "--jobs", "1")  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr
    lines = [line for line in result.stderr.splitlines() if "recomputed" in line]
    assert len(lines) == 4, result.stderr
    joined = "\n".join(lines)
    for needle in ("analytic__A__11.json: unreadable (UnicodeDecodeError)",
                   "analytic__A__12.json: rms_tool_point_error = [1, 2] is not a number",
                   "none__A__12.json: recorded with other seed",
                   "none__A__11.json: missing ['settling_time']"):  # fmt: skip
        assert needle in joined, joined
    assert "config.json unreadable; rewritten" in result.stderr
    resumed = json.loads((out / "results.json").read_text())
    assert resumed["cells"] == json.loads(json.dumps(json_ready(uninterrupted["cells"])))
    assert resumed["reused"] == 0
    with np.load(series) as data:  # rewritten whole
        assert len(data["time"]) == len(data["valve"]) > 10


def test_a_series_file_cut_short_recomputes_its_cell(finished: tuple[Path, dict], tmp_path: Path):
    source, _ = finished
    out = _copy_run(source, tmp_path / "series")
    series = out / "series" / "none__A__11.npz"
    series.write_bytes(series.read_bytes()[:-100])
    config = benchmark.BenchmarkConfig((SCENARIO,), POLICIES, SEEDS)
    results = benchmark.run_benchmark(config, out)
    assert results["reused"] == len(POLICIES) * len(SEEDS) - 1
    with np.load(series) as data:
        assert set(data.files) == set(benchmark.run.SERIES_KEYS)


def test_a_changed_record_recomputes_and_the_report_counts_reuse(
    finished: tuple[Path, dict], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    source, _ = finished
    out = _copy_run(source, tmp_path / "stale")
    config = benchmark.BenchmarkConfig((SCENARIO,), POLICIES, SEEDS)
    again = benchmark.run_benchmark(config, out)
    assert again["reused"] == 4
    assert "reused from an earlier run: 4 of 4" in (out / "report.md").read_text()
    recomputed: list[str] = []
    real = benchmark.run.run_cell

    def counting(cell, *args, **kwargs):  # type: ignore[no-untyped-def]
        recomputed.append(cell.key)
        return real(cell, *args, **kwargs)

    monkeypatch.setattr(benchmark.run, "run_cell", counting)
    monkeypatch.setattr(benchmark.run, "source_sha256", lambda: "another version of the code")
    changed = benchmark.run_benchmark(config, out)
    assert changed["reused"] == 0 and len(recomputed) == 4
    assert "reused from an earlier run: 0 of 4" in (out / "report.md").read_text()


def test_a_replaced_model_file_is_recomputed(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3")
    import shutil

    from heave_gym.evaluation import pretrained_agents

    agents = pretrained_agents()
    model = tmp_path / "agent" / "model.zip"
    model.parent.mkdir()
    shutil.copy(agents["sac_A_s0"], model)  # no metadata.json: runs on the scenarios given
    config = benchmark.BenchmarkConfig((SCENARIO,), ("none", str(model)), (11,))
    out = tmp_path / "out"
    first = benchmark.run_benchmark(config, out)
    shutil.copy(agents["sac_A_s1"], model)  # `heave-gym train --resume` rewrote it, say
    second = benchmark.run_benchmark(config, out)
    assert second["reused"] == 1  # the zero action only
    old = next(c for c in first["cells"] if c["policy"] == str(model))
    new = next(c for c in second["cells"] if c["policy"] == str(model))
    assert old["episode_return"] != new["episode_return"]


def test_two_jobs_with_a_model_path_finish(tmp_path: Path) -> None:
    """The parent loads the model (validation) and the workers load it again: with a fork
    after torch started its threads, a worker deadlocked; spawned workers do not."""
    pytest.importorskip("stable_baselines3")
    from heave_gym.evaluation import pretrained_agents

    model = pretrained_agents()["sac_A_s0"]
    # torch's OpenMP pool with more than one thread is what a forked worker deadlocked in
    threads = {name: "2" for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    result = subprocess.run(
        [sys.executable, "-m", "heave_gym.benchmark", "--out", str(tmp_path / "out"),
         "--scenarios", "A", "--policies", str(model), "--seeds", "1", "2", "--jobs", "2"],
        capture_output=True, text=True, timeout=300, check=False,
        env={**os.environ, **threads},
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    cells = json.loads((tmp_path / "out" / "results.json").read_text())["cells"]
    assert sorted(c["seed"] for c in cells) == [1, 2]
    assert "\r" not in result.stderr  # progress in a log: lines, not redraws
    assert "benchmark: 2/2 cells (100 %)" in result.stderr


def _cell_count(out: Path) -> int:
    return len(list((out / "cells").glob("*.json"))) if (out / "cells").is_dir() else 0


@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_stops_the_workers_at_once(tmp_path: Path, presses: int) -> None:
    """Ctrl-C as a terminal sends it, to the whole process group (the parent and its workers),
    a second one 50 ms later: no cell starts after it (at most the ``--jobs`` cells in progress
    may have finished writing meanwhile), the workers are gone within seconds, exit 130, one
    line. 80 cells keep the run going until the signal arrives; before the fix the pool went on
    computing the queued cells (all of them when the signal hit outside the pool's wait)."""
    out = tmp_path / "out"
    seeds = [str(seed) for seed in range(1, 41)]
    process = subprocess.Popen(
        [sys.executable, "-m", "heave_gym.benchmark", "--out", str(out), "--scenarios", "A",
         "--policies", *POLICIES, "--seeds", *seeds, "--jobs", "2"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )  # fmt: skip
    try:
        _wait_for_a_cell(process, out)
        time.sleep(1.0)  # a few cells on: the pool's queue is full
        workers = _descendants(process.pid)
        before = _cell_count(out)
        os.killpg(process.pid, signal.SIGINT)
        signalled = time.monotonic()
        if presses == 2:
            time.sleep(0.05)
            os.killpg(process.pid, signal.SIGINT)
        _, stderr = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "KeyboardInterrupt" not in stderr, stderr
    interrupted = [line for line in stderr.splitlines() if "interrupted" in line]
    assert len(interrupted) == 1 and "the same command resumes" in interrupted[0], stderr
    assert before < 80 and _cell_count(out) <= before + 2, (before, _cell_count(out))
    while time.monotonic() < signalled + 5 and any(_alive(pid) for pid in workers):
        time.sleep(0.05)
    assert not [pid for pid in workers if _alive(pid)]
    time.sleep(0.5)  # nothing left behind writes on
    assert _cell_count(out) <= before + 2


def test_workers_start_with_the_thread_count(monkeypatch: pytest.MonkeyPatch) -> None:
    """A spawned worker reads the thread variables before it imports torch or numba; the
    parent's own environment is restored afterwards."""
    import multiprocessing

    monkeypatch.setenv("OMP_NUM_THREADS", "4")
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    context = multiprocessing.get_context("spawn")
    with benchmark.run._worker_environment(1), context.Pool(1) as pool:
        seen = pool.map(os.getenv, benchmark.run.THREAD_VARIABLES)
    assert seen == ["1"] * len(benchmark.run.THREAD_VARIABLES)
    assert os.environ["OMP_NUM_THREADS"] == "4" and "NUMBA_NUM_THREADS" not in os.environ


def test_the_parent_compiles_before_the_workers_start(monkeypatch: pytest.MonkeyPatch) -> None:
    """With workers (--jobs > 1 or Ray), one env is stepped in the parent first, so that a
    fresh install compiles the kernels once and the workers load them from the cache."""
    from heave_gym.benchmark import run as runner

    order: list[str] = []
    monkeypatch.setattr(runner, "_compile_once", lambda cell: order.append(f"compile {cell.key}"))
    monkeypatch.setattr(runner, "_pooled", lambda jobs, n, threads: order.append("pool") or [])
    cell = benchmark.Cell("none", "A", 1000)
    runner._execute([(cell, "", False, {})], 2, "local", None, 1)
    assert order == [f"compile {cell.key}", "pool"]
    order.clear()
    list(runner._execute([], 2, "local", None, 1))  # nothing to run: nothing compiled
    assert order == []
    monkeypatch.setattr(runner, "_run_cell_job", lambda args: {})
    list(runner._execute([(cell, "", False, {})], 1, "local", None, 1))  # one process: no need
    assert order == []
