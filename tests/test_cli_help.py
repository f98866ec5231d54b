"""``heave-gym train|evaluate|benchmark|curves --help``: every option says what it does and what it
defaults to, and every list of choices names what the registries hold."""

from __future__ import annotations

import argparse

import pytest

from heave_gym import cli
from heave_gym.benchmark import cli as benchmark_cli
from heave_gym.benchmark import curves as curves_cli
from heave_gym.envs import ENV_IDS, MODEL_TIERS
from heave_gym.evaluation import BUILTIN_POLICIES, pretrained_agents
from heave_gym.evaluation.choices import EXECUTORS, policy_choices, scenario_choices

pytest.importorskip("stable_baselines3")

from heave_gym.rl import datasets as dataset_cli
from heave_gym.rl import evaluate as evaluate_cli  # (needs the rl extra)
from heave_gym.rl import evolution as evolve_cli
from heave_gym.rl import train as train_cli
from heave_gym.sb3 import ALGORITHMS

PARSERS = {
    "train": train_cli.build_parser,
    "evaluate": evaluate_cli.build_parser,
    "benchmark": benchmark_cli.build_parser,
    "dataset": dataset_cli.build_parser,
    "evolve": evolve_cli.build_parser,
    "curves": curves_cli.build_parser,
}
MIN_OPTIONS = {"curves": 2}
"""Commands with fewer than eight options (the figure of runs takes their folders and --out)."""
FLAGS = (argparse._StoreTrueAction, argparse._StoreFalseAction)
"""Switches: off unless given, their help says what the default does instead."""


def _options(command: str) -> dict[str, argparse.Action]:
    parser = PARSERS[command]()
    return {
        (action.option_strings[-1] if action.option_strings else action.dest): action
        for action in parser._actions
        if not isinstance(action, argparse._HelpAction)
    }


def _help(command: str, option: str) -> str:
    """The option's help as ``--help`` prints it (``%(default)s`` filled in)."""
    action = _options(command)[option]
    formatter = argparse.HelpFormatter(command)
    return " ".join(formatter._expand_help(action).split())


@pytest.mark.parametrize("command", PARSERS)
def test_every_option_has_a_help_that_states_its_default(command: str) -> None:
    options = _options(command)
    assert len(options) >= MIN_OPTIONS.get(command, 8)
    for name, action in options.items():
        text = _help(command, name)
        assert len(text) >= 15, f"{command} {name}: no help text"
        assert "%(" not in text and "None" not in text, f"{command} {name}: {text}"
        if not action.option_strings:  # a positional argument has no default
            continue
        assert "default" in text or "required" in text, f"{command} {name}: {text}"
        if isinstance(action, FLAGS):
            assert action.default is False
        elif action.default not in (None, [], ()) and isinstance(action.default, (int, str)):
            # a plain default is printed as it is typed
            assert str(action.default) in text, f"{command} {name}: {text}"


@pytest.mark.parametrize("command", PARSERS)
def test_help_prints_through_the_heave_gym_command(
    command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as stop:
        cli.main([command, "--help"])
    assert stop.value.code == 0
    printed = " ".join(capsys.readouterr().out.split())
    for name in _options(command):
        assert name in printed


@pytest.mark.parametrize("command", ["evaluate", "benchmark"])
def test_scenario_lists_name_every_registered_scenario(command: str) -> None:
    text = _help(command, "--scenarios")
    listed = text.split("of ", 1)[1].split(" (", 1)[0].split(", ")
    assert listed == list(ENV_IDS), text
    assert "Vessel" in listed  # the scenario the hand-written list had missed
    assert scenario_choices() in text


def test_train_lists_every_env_id_algorithm_and_executor() -> None:
    env_help = _help("train", "--env")
    for env_id in ENV_IDS.values():
        assert env_id in env_help, env_id
    algo_help = _help("train", "--algo")
    for algo in ALGORITHMS:
        assert algo in algo_help, algo
    for command in ("train", "benchmark"):
        assert tuple(_options(command)["--executor"].choices) == EXECUTORS
    assert tuple(_options("benchmark")["--model"].choices) == MODEL_TIERS


@pytest.mark.parametrize(
    ("command", "option"), [("evaluate", "policy"), ("benchmark", "--policies")]
)
def test_policy_lists_name_the_policy_registry(command: str, option: str) -> None:
    text = _help(command, option)
    for name in BUILTIN_POLICIES:
        assert name in text, name
    agents = list(pretrained_agents())
    assert str(len(agents)) in text or not agents
    for agent in agents[:1] + agents[-1:]:
        assert agent in text, agent
    assert policy_choices() in text


def test_benchmark_out_and_jobs_state_their_defaults() -> None:
    assert "reports/latest" in _help("benchmark", "--out")
    assert str(_options("benchmark")["--jobs"].default) in _help("benchmark", "--jobs")
    assert "local" in _help("benchmark", "--executor")


def test_heave_gym_help_names_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert set(cli.SUMMARIES) == set(cli.COMMANDS) == set(PARSERS)
    assert cli.main(["--help"]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    for name, summary in cli.SUMMARIES.items():
        assert f"{name}: {summary}" in printed
