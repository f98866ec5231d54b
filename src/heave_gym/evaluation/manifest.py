"""The manifest of the shipped agents: the SHA-256 of every file of each agent folder of
package data ``heave_gym/pretrained/`` (an SB3 agent's ``model.zip``, ``metadata.json``,
``evaluations.json``, ``progress.csv`` when shipped; a structured policy's ``policy.json``,
``metadata.json``, ``progress.csv``), in ``pretrained/manifest.json``. An agent folder is one
holding a model file (:func:`agent_model_file`).

A shipped agent is loaded only if its folder holds exactly the files the manifest lists, each
with its listed hash (:func:`check_agent`): an agent modified after release (a replaced
``model.zip``, an edited ``metadata.json``) is refused with one line. The manifest hashes the
files themselves, so an agent that a change of the plant makes stale
(:mod:`heave_gym.evaluation.trained_env`) still verifies: staleness is computed, never written
into the agent's files.

``agents/train_pretrained.py`` rewrites the manifest after shipping an agent
(``python agents/train_pretrained.py --write-manifest`` rewrites it alone).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from heave_gym.evaluation.records import file_sha256, write_atomic

__all__ = [
    "MANIFEST_NAME",
    "ManifestError",
    "agent_folders",
    "agent_hashes",
    "agent_model_file",
    "check_agent",
    "write_manifest",
]

MANIFEST_NAME = "manifest.json"
"""The manifest's file name in the shipped agents' folder."""
_ABOUT = (
    "SHA-256 of every file of each shipped agent (heave_gym/pretrained/<name>/), checked "
    "before the agent is loaded; rewritten by agents/train_pretrained.py after shipping"
)


class ManifestError(ValueError):
    """A shipped agent that differs from the manifest, or a missing or unreadable manifest."""


def agent_model_file(folder: Path) -> Path | None:
    """The model file of an agent folder: its SB3 ``model.zip``, else a structured policy's
    ``policy.json`` (:data:`heave_gym.controllers.structured.POLICY_FILE`); None when it holds
    neither (then it is no agent folder)."""
    from heave_gym.controllers.structured import POLICY_FILE

    for name in ("model.zip", POLICY_FILE):
        path = Path(folder) / name
        if path.is_file():
            return path
    return None


def agent_folders(directory: Path) -> dict[str, Path]:
    """The agents of ``directory`` by name (the folder's name): each folder holding a model
    file (:func:`agent_model_file`), with that file; ``{}`` when ``directory`` is no folder."""
    directory = Path(directory)
    if not directory.is_dir():
        return {}
    found = {folder.name: agent_model_file(folder) for folder in sorted(directory.iterdir())
             if folder.is_dir() and not folder.name.startswith(".")}  # fmt: skip
    return {name: path for name, path in found.items() if path is not None}


def agent_hashes(folder: Path) -> dict[str, str]:
    """SHA-256 (hex) of each file in an agent folder, by file name."""
    return {
        path.name: file_sha256(path) for path in sorted(Path(folder).iterdir()) if path.is_file()
    }


def write_manifest(directory: Path) -> Path:
    """Write ``directory/manifest.json`` for every agent folder of ``directory``
    (:func:`agent_folders`); returns its path."""
    directory = Path(directory)
    agents = {name: agent_hashes(path.parent) for name, path in agent_folders(directory).items()}
    document = {"about": _ABOUT, "sha256": agents}
    target = directory / MANIFEST_NAME
    write_atomic(target, (json.dumps(document, indent=1, sort_keys=True) + "\n").encode())
    return target


def _listed(directory: Path) -> dict[str, Any]:
    path = Path(directory) / MANIFEST_NAME
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ManifestError(
            f"the shipped agents' manifest (pretrained/{MANIFEST_NAME}) is missing; "
            "reinstall heave_gym"
        ) from None
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise ManifestError(
            f"the shipped agents' manifest (pretrained/{MANIFEST_NAME}) is unreadable "
            f"({type(error).__name__}); reinstall heave_gym"
        ) from None
    listed = document.get("sha256") if isinstance(document, dict) else None
    if not isinstance(listed, dict):
        raise ManifestError(f"pretrained/{MANIFEST_NAME} has no 'sha256' table; reinstall")
    return listed


def check_agent(directory: Path, name: str) -> None:
    """Refuse the shipped agent ``name`` (folder ``directory/name``) unless its files are
    exactly those the manifest lists, each with its listed SHA-256.

    Raises
    ------
    ManifestError
        One line naming the first difference: an agent the manifest does not list, a file
        missing, added or changed.
    """
    listed = _listed(directory).get(name)
    fix = "reinstall heave_gym, or evaluate a copy of it by its path as any other model file"
    if not isinstance(listed, dict):
        raise ManifestError(f"shipped agent {name!r} is not in the package's manifest; {fix}")
    found = agent_hashes(Path(directory) / name)
    missing = sorted(set(listed) - set(found))
    added = sorted(set(found) - set(listed))
    changed = sorted(f for f in set(listed) & set(found) if listed[f] != found[f])
    if missing or added or changed:
        kinds = (("changed", changed), ("missing", missing), ("added", added))
        parts = [f"{label} {files}" for label, files in kinds if files]
        raise ManifestError(
            f"shipped agent {name!r} differs from the package's manifest ({'; '.join(parts)}); "
            f"{fix}"
        )
