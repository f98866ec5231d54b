"""Demonstrations (issue 31 item 3): ``heave-gym dataset`` writes Minari datasets that reload
as the episodes a single env records, name what they hold, and refuse bad input; behaviour
cloning reproduces its teacher (docs/training.md, "Demonstrations")."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("minari")

import minari

from heave_gym.controllers import AnalyticController
from heave_gym.envs import ENV_IDS
from heave_gym.evaluation import UsageError, builtin_factory, evaluate
from heave_gym.evaluation.splits import split_env_kwargs
from heave_gym.rl import datasets
from heave_gym.rl.bc import clone_from_datasets, clone_policy
from heave_gym.rl.datasets import dataset_id, load_demonstrations, write_dataset
from heave_gym.sb3 import make_vec_env

SEEDS = [3, 7]
STEPS = 60  # 1.2 s of scenario A at 50 Hz: the arm is moving and the payload swinging


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A datasets folder with scenario A's analytic demonstrations (nominal, SEEDS, STEPS)
    and lqr-kf's on the ood split."""
    folder = tmp_path_factory.mktemp("minari")
    write_dataset("A", "analytic", "nominal", SEEDS, folder, max_steps=STEPS)
    write_dataset("A", "lqr-kf", "ood", SEEDS, folder, max_steps=STEPS)
    return folder


def _load(root: Path, name: str, monkeypatch: pytest.MonkeyPatch) -> object:
    """The dataset through Minari's own loader (its folder set as Minari's)."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return minari.load_dataset(name)


def _single_env_episode(seed: int, steps: int) -> dict[str, np.ndarray]:
    """The analytic controller on a single ``gym.make`` env, recorded by hand."""
    env = gym.make(ENV_IDS["A"], randomize=False)
    controller = AnalyticController(env)
    observation, _ = env.reset(seed=seed)
    observations, actions, rewards = [observation], [], []
    start = np.array([True])
    for _ in range(steps):
        action, _ = controller.predict(observation, episode_start=start)
        start = np.array([False])
        observation, reward, terminated, truncated, _ = env.step(action)
        observations.append(observation)
        actions.append(action)
        rewards.append(reward)
        assert not (terminated or truncated)
    env.close()
    return {"observations": np.array(observations), "actions": np.array(actions),
            "rewards": np.array(rewards)}  # fmt: skip


def test_a_dataset_reloads_as_the_episodes_a_single_env_records(
    root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    dataset = _load(root, "heave_gym/ScenarioA-analytic-nominal-v0", monkeypatch)
    assert dataset.total_episodes == len(SEEDS)
    assert dataset.total_steps == len(SEEDS) * STEPS
    seeds = [meta["seed"] for meta in dataset.storage.get_episode_metadata(range(len(SEEDS)))]
    assert seeds == SEEDS
    for seed, episode in zip(SEEDS, dataset.iterate_episodes(), strict=True):
        expected = _single_env_episode(seed, STEPS)
        assert episode.observations.shape == (STEPS + 1, 26)
        np.testing.assert_array_equal(episode.observations, expected["observations"])
        np.testing.assert_array_equal(episode.actions, expected["actions"])
        np.testing.assert_array_equal(episode.rewards, expected["rewards"])
        # the cut episode ends truncated on its last step, nowhere terminated
        assert not episode.terminations.any()
        assert episode.truncations[-1] and not episode.truncations[:-1].any()
        # the kept truths: time after each step at the control period, the reset's first
        np.testing.assert_allclose(episode.infos["time"], np.arange(STEPS + 1) / 50.0, atol=1e-9)


def test_the_id_and_metadata_name_policy_scenario_split_and_seeds(
    root: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    assert dataset_id("A", "analytic", "nominal") == "heave_gym/ScenarioA-analytic-nominal-v0"
    assert dataset_id("SeaState", "lqr-kf", "friction-low", 2) == (
        "heave_gym/SeaState-lqr-kf-friction-low-v2"
    )
    dataset = _load(root, "heave_gym/ScenarioA-lqr-kf-ood-v0", monkeypatch)
    metadata = dataset.storage.metadata
    described = metadata["heave_gym"]
    assert metadata["dataset_id"] == "heave_gym/ScenarioA-lqr-kf-ood-v0"
    assert metadata["algorithm_name"] == "lqr-kf"
    assert (described["policy"], described["scenario"], described["split"]) == ("lqr-kf", "A",
                                                                                 "ood")  # fmt: skip
    assert described["seeds"] == SEEDS
    assert described["primary_metric"] == "residual_pendulum_angle_deg"
    assert len(described["primary_values"]) == len(SEEDS)
    # the env spec rebuilds the split's plant: the ood payload of configs/splits.yaml
    ood = split_env_kwargs(["ood"], "A", {})["ood"]
    spec = dataset.spec.env_spec
    assert spec.id == ENV_IDS["A"]
    assert spec.kwargs["randomize_ranges"] == ood["randomize_ranges"]
    env = dataset.recover_environment()
    env.reset(seed=0)
    assert env.unwrapped.task.plants[0].pendulum.mass == pytest.approx(3.5)
    env.close()
    assert [drawn["pendulum.mass"] for drawn in described["randomized"]] == [3.5, 3.5]


def test_bad_input_and_existing_datasets_are_refused(
    root: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(UsageError, match="exists"):
        write_dataset("A", "analytic", "nominal", SEEDS, root, max_steps=STEPS)
    with pytest.raises(UsageError, match="held-out"):
        write_dataset("A", "analytic", "nominal", [1, 1003], root, version=1)
    with pytest.raises(UsageError, match="--scenarios 'D'"):
        dataset_id("D", "analytic", "nominal")
    with pytest.raises(UsageError, match="--policies 'none'"):
        dataset_id("A", "none", "nominal")
    with pytest.raises(UsageError, match="--splits 'stormy'"):
        dataset_id("A", "analytic", "stormy")
    with pytest.raises(UsageError, match="--env-kwargs"):
        write_dataset("A", "analytic", "nominal", [1], root, version=1, env_kwargs={"gain": 2})
    with pytest.raises(UsageError, match="more than once"):
        write_dataset("A", "analytic", "nominal", [4, 4], root, version=1)
    blocker = root / "a-file"
    blocker.write_text("")
    with pytest.raises(UsageError, match="--out"):
        write_dataset("A", "analytic", "nominal", [1], blocker, max_steps=5)
    code = datasets.main(["--scenarios", "A", "--policies", "analytic", "--splits", "nominal",
                          "--seeds", "1", "--out", str(root)])  # fmt: skip
    assert code == 2
    assert "heave_gym/ScenarioA-analytic-nominal-v0" in capsys.readouterr().err
    with pytest.raises(UsageError, match="not a Minari dataset"):
        load_demonstrations("heave_gym/ScenarioA-analytic-stormy-v0", root)
    # nothing half-written is left behind: only the two datasets and the namespace marker
    assert sorted(p.name for p in (root / "heave_gym").iterdir()) == [
        "ScenarioA-analytic-nominal-v0", "ScenarioA-lqr-kf-ood-v0", "namespace_metadata.json"
    ]  # fmt: skip
    assert not [p for p in root.iterdir() if p.name.startswith(".staging")]


def test_the_command_writes_each_dataset_and_says_where(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from heave_gym import cli

    code = cli.main(["dataset", "--scenarios", "B", "--policies", "analytic", "lqr-kf",
                     "--splits", "nominal", "--seeds", "8", "--max-steps", "5", "--out",
                     str(tmp_path)])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    for teacher in ("analytic", "lqr-kf"):
        name = f"heave_gym/ScenarioB-{teacher}-nominal-v0"
        assert f"{name}: 1 episodes, 5 steps" in printed
        assert load_demonstrations(name, tmp_path).metadata["heave_gym"]["policy"] == teacher


def test_overwrite_replaces_a_dataset_whole(tmp_path: Path) -> None:
    write_dataset("A", "analytic", "nominal", [1, 2], tmp_path, max_steps=5)
    write_dataset("A", "analytic", "nominal", [5], tmp_path, max_steps=7, overwrite=True)
    loaded = load_demonstrations("heave_gym/ScenarioA-analytic-nominal-v0", tmp_path)
    assert loaded.metadata["heave_gym"]["seeds"] == [5]
    assert loaded.observations.shape == (7, 26)


def _model(algo: str, env_id: str = ENV_IDS["A"]) -> object:
    from heave_gym.rl.hyperparameters import algorithm_kwargs, load_hyperparameters
    from heave_gym.sb3 import algorithm_class

    hyper = load_hyperparameters(algo, env_id)
    venv = make_vec_env(env_id, 1, monitor=False)
    kwargs = algorithm_kwargs(algo, hyper, venv.action_space.shape[0])
    return algorithm_class(algo)(hyper["policy"], venv, seed=0, device="cpu", **kwargs)


@pytest.mark.parametrize("algo", ["sac", "ppo"])
def test_cloning_reproduces_a_linear_teacher(algo: str) -> None:
    """a = W obs: the project's 64 x 64 actor fits it on held-out observations to an RMS
    error under 10 % of the action's spread."""
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1.0, 1.0, (6000, 26)).astype(np.float32)
    teacher = rng.normal(0.0, 0.3 / np.sqrt(26), (26, 2))
    actions = (obs @ teacher).astype(np.float32)
    starts = np.zeros(len(obs), dtype=bool)
    starts[::1000] = True  # six "episodes", the last one held out
    model = _model(algo)
    result = clone_policy(model, obs, actions, starts, epochs=60)
    assert result.pairs_holdout == 1000
    assert result.holdout_rmse < 0.015 < 0.1 * actions.std()
    predicted, _ = model.predict(obs[-1000:], deterministic=True)
    np.testing.assert_allclose(
        np.sqrt(np.mean((predicted - actions[-1000:]) ** 2)), result.holdout_rmse, rtol=1e-4
    )
    with pytest.raises(UsageError, match="observations of shape"):
        clone_policy(model, obs[:, :20], actions)
    with pytest.raises(UsageError, match="within"):
        clone_policy(model, obs, 2.0 * actions / np.abs(actions).max())
    with pytest.raises(UsageError, match="epochs"):
        clone_policy(model, obs, actions, epochs=0)


def test_cloning_the_analytic_controller_reproduces_its_metric(tmp_path: Path) -> None:
    """Scenario C (heave compensation, 30 s): a clone of analytic fitted on seeds 0–9 acts
    like its teacher on held-out observations and, closed loop on unseen seeds, its primary
    metric (RMS payload error) is within 10 % of the teacher's. (On A the residual swing is
    far more sensitive: docs/training.md gives the measured gap.)"""
    write_dataset("C", "analytic", "nominal", list(range(10)), tmp_path)
    model = _model("sac", ENV_IDS["C"])
    summary = clone_from_datasets(model, ["heave_gym/ScenarioC-analytic-nominal-v0"], tmp_path)
    assert summary["datasets"][0]["policy"] == "analytic"
    assert summary["pairs_holdout"] == 2 * 1500  # the last two episodes held out
    assert summary["holdout_rmse"] < 0.005
    seeds = [20, 21]
    clone = [m.rms_payload_error for m in evaluate(model, ENV_IDS["C"], {}, seeds)]
    teacher = [
        m.rms_payload_error for m in evaluate(builtin_factory("analytic"), ENV_IDS["C"], {}, seeds)
    ]
    assert np.mean(clone) == pytest.approx(np.mean(teacher), rel=0.10)


def test_dagger_closes_the_closed_loop_gap_of_a_clone_on_a(tmp_path: Path) -> None:
    """Scenario A's residual swing: the plain clone of analytic (fitted to well under 1 %
    action error) leaves a swing several times its teacher's on unseen seeds (measured: 10.7
    times); three DAgger iterations of ten episodes bring it within twice the teacher's
    (measured: 1.35 times; docs/training.md gives the figures of a longer DAgger)."""
    from heave_gym.rl.bc import dagger

    write_dataset("A", "analytic", "nominal", list(range(10)), tmp_path)
    demos = load_demonstrations("heave_gym/ScenarioA-analytic-nominal-v0", tmp_path)
    model = _model("sac")
    fit = clone_policy(model, demos.observations, demos.actions, demos.episode_starts)
    assert fit.holdout_rmse < 0.01
    seeds = [20, 21, 22, 23, 24]

    def swing(policy: object) -> float:
        return float(np.mean([m.residual_pendulum_angle_deg
                              for m in evaluate(policy, ENV_IDS["A"], {}, seeds)]))  # fmt: skip

    teacher = swing(builtin_factory("analytic"))
    plain = swing(model)
    assert plain > 3.0 * teacher
    iterations = dagger(model, "analytic", ENV_IDS["A"], {}, demos.observations, demos.actions,
                        iterations=3, episodes=10)  # fmt: skip
    assert [it.seeds[0] for it in iterations] == [2000, 2010, 2020]
    assert iterations[-1].pairs == len(demos.observations) + 3 * 10 * 1000
    assert swing(model) < 2.0 * teacher


def test_train_starts_from_the_cloned_policy(root: Path, tmp_path: Path) -> None:
    """``heave-gym train --bc-from``: the new model acts as the dataset's teacher before any
    RL step, and the run's metadata records the fit; a resumed run refuses it."""
    from heave_gym.rl.train import TrainOptions, build_model, plan_run

    name = "heave_gym/ScenarioA-analytic-nominal-v0"
    options = TrainOptions(algo="ppo", env_id=ENV_IDS["A"], timesteps=64, n_envs=1,
                           out=tmp_path / "run", bc_from=[name], datasets_dir=root,
                           bc_epochs=200, verbose=0)  # fmt: skip
    built = build_model(plan_run(options))
    assert built.behaviour_cloning["datasets"][0]["dataset_id"] == name
    demos = load_demonstrations(name, root)
    predicted, _ = built.model.predict(demos.observations, deterministic=True)
    assert np.sqrt(np.mean((predicted - demos.actions) ** 2)) < 0.03
    with pytest.raises(UsageError, match="--bc-from with --resume"):
        plan_run(TrainOptions(algo="ppo", env_id=ENV_IDS["A"], out=tmp_path / "run",
                              resume=True, bc_from=[name]))  # fmt: skip
