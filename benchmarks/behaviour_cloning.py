"""Demonstrations and behaviour cloning, measured (issue 31 item 3, docs/training.md).

For each scenario given: write the Minari dataset of a teacher (``analytic`` or ``lqr-kf``) on
the ``nominal`` split over the training seeds (time and size), clone it into a fresh SB3
policy with the project's hyperparameters (``configs/agents/<algo>.yaml``; fit time and the
held-out action error), and evaluate clone and teacher on the held-out seeds 1000–1004 (the
scenario's primary metric, per seed and as a ratio of means).

    python benchmarks/behaviour_cloning.py                       # A, analytic, SAC
    python benchmarks/behaviour_cloning.py --dagger 4            # then 4 DAgger iterations
    python benchmarks/behaviour_cloning.py --scenarios A C --teacher lqr-kf --algo ppo

Run it on one core (``taskset -c 0``, ``NUMBA_NUM_THREADS=1 OMP_NUM_THREADS=1``) for figures
comparable with docs/training.md's.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    from heave_gym.envs import ENV_IDS
    from heave_gym.evaluation import EVALUATION_SEEDS, builtin_factory, evaluate
    from heave_gym.rl.bc import DEFAULT_BC_EPOCHS, clone_from_datasets
    from heave_gym.rl.datasets import DATASET_POLICIES, DEFAULT_SEEDS, write_dataset
    from heave_gym.rl.hyperparameters import algorithm_kwargs, load_hyperparameters
    from heave_gym.sb3 import algorithm_class, make_vec_env

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["A"], choices=list(ENV_IDS))
    parser.add_argument("--teacher", default="analytic", choices=DATASET_POLICIES)
    parser.add_argument("--algo", default="sac", choices=("sac", "ppo", "td3", "tqc"))
    parser.add_argument("--seeds", nargs="+", type=int, default=list(DEFAULT_SEEDS))
    parser.add_argument("--epochs", type=int, default=DEFAULT_BC_EPOCHS)
    parser.add_argument("--dagger", type=int, default=0, help="DAgger iterations after cloning")
    parser.add_argument("--env-kwargs-model", default=None, help="e.g. kinematic")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    env_kwargs = {"model": args.env_kwargs_model} if args.env_kwargs_model else {}
    eval_seeds = list(EVALUATION_SEEDS)
    with tempfile.TemporaryDirectory() as root:
        for scenario in args.scenarios:
            env_id = ENV_IDS[scenario]
            summary = write_dataset(scenario, args.teacher, "nominal", args.seeds, root,
                                    env_kwargs=env_kwargs)  # fmt: skip
            print(
                f"{summary['dataset_id']}: {summary['episodes']} episodes, {summary['steps']} "
                f"steps, {summary['bytes'] / 1e6:.2f} MB on disk, written in "
                f"{summary['cpu_s']:.2f} CPU s ({summary['record_cpu_s']:.2f} recording), "
                f"{summary['wall_s']:.2f} s wall"
            )
            hyper = load_hyperparameters(args.algo, env_id)
            venv = make_vec_env(env_id, 1, monitor=False, **env_kwargs)
            model = algorithm_class(args.algo)(
                hyper["policy"], venv, seed=0, device="cpu",
                **algorithm_kwargs(args.algo, hyper, venv.action_space.shape[0]),
            )  # fmt: skip
            cloned = clone_from_datasets(model, [summary["dataset_id"]], root,
                                         epochs=args.epochs, dagger_iterations=args.dagger,
                                         env_id=env_id, env_kwargs=env_kwargs)  # fmt: skip
            print(
                f"  {args.algo} clone: {cloned['pairs_train']} pairs fitted, "
                f"{cloned['pairs_holdout']} held out, {cloned['epochs']} epochs in "
                f"{cloned['fit_cpu_s']:.1f} CPU s; action RMS error train "
                f"{cloned['train_rmse']:.4f}, held-out {cloned['holdout_rmse']:.4f} (per "
                f"action {[round(v, 4) for v in cloned['holdout_rmse_per_action']]}), "
                f"max {cloned['holdout_max_abs']:.3f}"
            )
            for index, step in enumerate(cloned["dagger"]):
                print(
                    f"  DAgger {index + 1}: seeds {step['seeds'][0]}-{step['seeds'][-1]}, "
                    f"clone {step['clone_primary']:.4f} vs teacher {step['teacher_primary']:.4f}"
                    f" before the refit; action RMS error on the clone's states "
                    f"{step['label_rmse']:.4f}; {step['pairs']} pairs; {step['cpu_s']:.1f} CPU s"
                )
            metric = summary["primary_metric"]
            start = time.process_time()
            clone = [getattr(m, metric) for m in evaluate(model, env_id, env_kwargs, eval_seeds)]
            clone_cpu = time.process_time() - start
            teacher = [
                getattr(m, metric)
                for m in evaluate(builtin_factory(args.teacher), env_id, env_kwargs, eval_seeds)
            ]
            ratio = float(np.mean(clone) / np.mean(teacher))
            print(
                f"  {metric} on seeds {eval_seeds[0]}-{eval_seeds[-1]}: teacher "
                f"{[round(v, 4) for v in teacher]} (mean {np.mean(teacher):.4f}), clone "
                f"{[round(v, 4) for v in clone]} (mean {np.mean(clone):.4f}); ratio of means "
                f"{ratio:.3f}; clone evaluated in {clone_cpu:.1f} CPU s"
            )
            venv.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
