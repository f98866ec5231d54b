"""The shared evaluation stack (heave_gym.evaluation): progress that reads well in a log, the
git state recorded with results, and JSON that keeps inf and NaN."""

from __future__ import annotations

import hashlib
import io
import math
import re
import subprocess
from pathlib import Path

import pytest

import heave_gym
from heave_gym.evaluation import (
    NOT_A_GIT_CHECKOUT,
    from_json,
    git_commit,
    git_state,
    json_ready,
)
from heave_gym.evaluation.progress import Progress

RATE = r"([\d.e+]+ steps/s|\? steps/s|[\d.e+-]+ s/steps)"
LINE = re.compile(rf"^train: \d+/100 steps \(\d+ %\) \[\d\d:\d\d<(\d\d:\d\d|\?), {RATE}\]$")


def test_progress_in_a_log_is_plain_lines_at_intervals() -> None:
    stream = io.StringIO()  # not a terminal
    progress = Progress(100, "train", "steps", stream=stream, interval=3600.0)
    for done in range(1, 100):
        progress.update(done)
    assert stream.getvalue().count("\n") == 1  # the first line only: the interval holds
    progress.update(100)
    progress.close()
    text = stream.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert len(lines) == 2, lines  # the first and the last, nothing redrawn
    for line in lines:
        assert LINE.match(line), line
    assert lines[-1].startswith("train: 100/100 steps (100 %)")


def test_progress_rate_counts_only_this_session() -> None:
    stream = io.StringIO()
    progress = Progress(10, "benchmark", "cells", initial=6, stream=stream, interval=0.0)
    progress.update(8)
    progress.close()
    assert stream.getvalue().splitlines()[0].startswith("benchmark: 8/10 cells (80 %)")


def _git(folder: Path, *args: str) -> str:
    return subprocess.run(
        ["git", "-C", str(folder), *args], capture_output=True, text=True, check=True
    ).stdout


def test_git_state_outside_a_checkout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "site-packages" / "heave_gym"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    monkeypatch.setattr(heave_gym, "__file__", str(package / "__init__.py"))
    assert git_state() == {"commit": NOT_A_GIT_CHECKOUT}
    assert git_commit() == NOT_A_GIT_CHECKOUT


def test_git_state_records_the_diff_hash(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = tmp_path / "repo" / "src" / "heave_gym"
    package.mkdir(parents=True)
    init = package / "__init__.py"
    init.write_text("x = 1\n")
    repo = tmp_path / "repo"
    _git(repo, "init", "-q")
    _git(repo, "add", ".")
    _git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "first")
    monkeypatch.setattr(heave_gym, "__file__", str(init))
    head = _git(repo, "rev-parse", "HEAD").strip()
    assert git_state() == {"commit": head, "dirty": False, "diff_sha256": None}
    init.write_text("x = 2\n")
    state = git_state()
    diff = _git(repo, "diff", "HEAD", "--no-ext-diff", "--binary")
    assert state["dirty"] is True
    assert state["diff_sha256"] == hashlib.sha256(diff.encode()).hexdigest()
    assert git_commit() == f"{head}-dirty"
    init.write_text("x = 3\n")
    assert git_state()["diff_sha256"] != state["diff_sha256"]  # another change, another hash


def test_json_ready_round_trip() -> None:
    import json

    import numpy as np

    data = {"a": np.float32(1.5), "b": math.inf, "c": [np.int64(3), -math.inf], "p": Path("x")}
    text = json.dumps(json_ready(data))
    back = json.loads(text)
    assert back == {"a": 1.5, "b": "inf", "c": [3, "-inf"], "p": "x"}
    assert from_json(back["b"]) == math.inf and from_json(back["c"][1]) == -math.inf


def test_evaluate_table_reports_settling_as_k_of_n_like_the_report() -> None:
    """`heave-gym evaluate`'s table and the benchmark report use one statistic: a settling
    time infinite in some seeds is a median with "settled in k of n", never a finite mean."""
    import math as _math

    from heave_gym.evaluation import METRICS, summary_table

    def summary(value: float) -> dict[str, float]:
        return {"n": 3, "finite": 3, "mean": value, "ci95": 0.0, "median": value,
                "min": value, "max": value}  # fmt: skip

    from heave_gym.evaluation import summarize

    row = {info.name: summary(0.001) for info in METRICS}
    row["settling_time"] = summarize([1.5, _math.inf, _math.inf])
    table = summary_table({"p": row})
    assert "∞ (settled in 1 of 3)" in table
    assert "1.5" not in table
    assert "1 (exact)" in table  # 0.001 m in mm, every seed the same


def test_recorded_version_is_the_running_code_s() -> None:
    """An editable install's metadata keeps the version it was installed at; results record
    the version of the code that produced them."""
    import heave_gym
    from heave_gym.evaluation.records import package_versions

    assert package_versions()["heave_gym"] == heave_gym.__version__


def _evaluate(out: str, capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    from heave_gym.rl import evaluate

    code = evaluate.main(["none", "--scenarios", "A", "--seeds", "1", "--max-steps", "20",
                          "--no-baseline", "--out", out])  # fmt: skip
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize("case", ["a directory", "under a file", "empty"])
def test_evaluate_refuses_a_bad_out_before_the_work(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, case: str
) -> None:
    """The whole evaluation ran, then IsADirectoryError or FileExistsError lost it: the path is
    now checked first (one line, exit 2, no rollout)."""
    from heave_gym.rl import evaluate

    (tmp_path / "a-file").write_text("x")
    out = {"a directory": str(tmp_path), "under a file": str(tmp_path / "a-file" / "r.json"),
           "empty": ""}[case]  # fmt: skip

    def no_work(*args: object, **kwargs: object) -> None:
        raise AssertionError("evaluated before --out was checked")

    monkeypatch.setattr(evaluate, "run_evaluation", no_work)
    code, lines = _evaluate(out, capsys)
    expected = {"a directory": "is a directory, expected a file path",
                "under a file": f"not writable ({tmp_path / 'a-file'} is a file, not a folder)",
                "empty": "--out '': expected a file path"}[case]  # fmt: skip
    assert code == 2 and len(lines) == 1 and expected in lines[0] and repr(out) in lines[0], lines
    assert (tmp_path / "a-file").read_text() == "x"


def test_evaluate_writes_its_out_atomically(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A good path gets the document, and nothing else is left beside it (no probe, no
    temporary file)."""
    import json

    target = tmp_path / "new" / "results.json"
    code, lines = _evaluate(str(target), capsys)
    assert code == 0, lines
    document = json.loads(target.read_text())
    assert document["seeds"] == [1] and document["max_steps"] == 20
    assert [p.name for p in target.parent.iterdir()] == ["results.json"]
