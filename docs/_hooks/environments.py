"""MkDocs hook: the environments page, generated from the registry and the layout tables.

``docs/environments.md`` holds the marker ``<!-- generated: environments -->``; at build time
this hook replaces it with one section per registered id (its scenario, spaces, primary metric
and episode end, read from the env itself) and the observation, reward, cost and info tables of
:mod:`heave_gym.envs.layouts`, the tables the env's own docstring is made from. The page
therefore cannot drift from the code: change a layout table and the next build shows it.
"""

from __future__ import annotations

import math
from typing import Any

MARKER = "<!-- generated: environments -->"


def _space(space: Any) -> str:
    low, high = float(space.low.min()), float(space.high.max())
    return f"`Box({low:g}, {high:g}, {space.shape}, {space.dtype})`"


def environments_markdown() -> str:
    """The generated part of the environments page (Markdown)."""
    import gymnasium as gym

    import heave_gym  # noqa: F401  (registers the ids)
    from heave_gym.envs import ACTION_MODES, ENV_IDS, EnvConfig, layouts

    defaults = EnvConfig()
    lines = [
        "| id | scenario | duration (s) | steps at 50 Hz | observation | primary metric |",
        "|---|---|---|---|---|---|",
    ]
    sections: list[str] = []
    for name, env_id in ENV_IDS.items():
        env = gym.make(env_id)
        try:
            raw = env.unwrapped
            scenario = raw.task.scenario
            steps = round(scenario.duration * raw.config.control_hz)
            lines.append(
                f"| `{env_id}` | {name} | {scenario.duration:g} | {steps} | "
                f"{_space(env.observation_space)} | `{scenario.primary_metric}` |"
            )
            modes = []
            for mode in ACTION_MODES:
                with gym.make(env_id, action_mode=mode) as moded:
                    modes.append(
                        f"`{mode}`: action {_space(moded.action_space)}, "
                        f"observation {_space(moded.observation_space)}"
                    )
            sections += [
                f"### `{env_id}`",
                "",
                scenario.description,
                "",
                f"- Scenario `{name}` (`configs/scenarios/{name}.yaml`), "
                f"{scenario.duration:g} s, {steps} steps at the default "
                f"`control_hz = {raw.config.control_hz:g}`.",
                "- Spaces by action mode: " + "; ".join(modes) + ".",
                f"- Primary metric (the benchmark ranks by it): `{scenario.primary_metric}`.",
                f"- Episode end: terminated when |q4| > "
                f"{math.degrees(defaults.max_pendulum_angle):g}° or the global tool-point error "
                f"> {defaults.max_tool_point_error:g} m; truncated at {scenario.duration:g} s.",
                "",
            ]
        finally:
            env.close()
    tables = [
        "## Observation",
        "",
        "Measured values, scaled by (value − center) / scale and clipped to the box "
        "(`HeaveCraneEnv.observation_table()` prints the numbers of a configuration). "
        "The Vessel scenario appends the platform's measured surge and pitch.",
        "",
        layouts.markdown("observation"),
        "",
        "In the `residual` action mode the observation goes on with the base controller's "
        "command and internal state (`residual_base`: `analytic` or `lqr-kf`), as the base "
        "holds them after computing its command from this observation "
        "([training](training.md#residual-rl)):",
        "",
        layouts.markdown("residual"),
        "",
        "## Reward",
        "",
        "Per step, from the true state: the sum of these terms (`info['reward_terms']`), "
        "weights and scales set by `reward_weights`.",
        "",
        layouts.markdown("reward"),
        "",
        "## Cost",
        "",
        "`info['cost']` is the per-step sum of these terms (`info['cost_terms']`).",
        "",
        layouts.markdown("cost"),
        "",
        "## Info",
        "",
        "The true (noise-free) quantities of `info`:",
        "",
        layouts.markdown("truth"),
        "",
    ]
    return "\n".join(["## The ids", "", *lines, "", *sections, *tables])


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """MkDocs event: fill the marker of the page that has it."""
    if MARKER not in markdown:
        return markdown
    return markdown.replace(MARKER, environments_markdown())
