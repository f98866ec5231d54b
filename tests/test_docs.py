"""The project's documentation is self-contained and every citation of it resolves.

1. No file of the repository refers to a file outside it: no design notes or paper text kept
   elsewhere, no absolute path of the machine that wrote it, no relative path that climbs out of
   the checkout.
2. Every ``docs/<file>.md §N`` (or ``docs/<file>.md, "Heading"``) cited anywhere names a file
   in ``docs/`` and a section that file has.
3. Every relative link in ``docs/*.md`` and ``README.md`` resolves to a file, and its
   ``#anchor`` to a heading of that file.

Each check is a function over text, tested on a bad input first, then run over the repository.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"

# What the scan covers: code, tests, configs (under src), scripts, docs and the project files.
SCANNED = (
    ".ci",
    "agents",
    "baselines",
    "benchmarks",
    "configs",
    "docs",
    "src",
    "tests",
    "README.md",
    "pyproject.toml",
)
TEXT_SUFFIXES = {"", ".py", ".md", ".yaml", ".yml", ".toml", ".json", ".txt", ".sh", ".cfg", ".rst"}
SKIP_PARTS = {"__pycache__", ".pytest_cache", ".ruff_cache", ".venv", ".git"}

# Names of files that live outside the repository. Spelled in two halves so that this test
# file does not match its own scan.
OUTSIDE_FILES = ("DESIGN" + ".md", "paper" + ".md", "../" + "shared")
# Absolute paths into a machine's home or work trees (a scratch folder such as /tmp in an
# example command refers to no content and is allowed). The look-behind skips URLs.
ABSOLUTE_PATH = re.compile(
    r"(?<![\w.:/~-])/(?:work|root|home|Users|mnt|srv|scratch)/[\w.-]+|\b[A-Za-z]:\\(?:Users|home)\\"
)
CLIMBING_PATH = re.compile(r"(?:\.\./)+[\w.-][\w./-]*")
CITATION = re.compile(r"docs/([\w-]+\.md)(?: §(\d+(?:\.\d+)*)|, \"([^\"]+)\")?")
HEADING = re.compile(r"^(#{1,6})\s+(.+?)\s*#*\s*$", re.MULTILINE)
SECTION_NUMBER = re.compile(r"^(\d+(?:\.\d+)*)\.?\s")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")


def scanned_files(root: Path = ROOT) -> list[Path]:
    """Text files of ``root`` under :data:`SCANNED`, skipping caches."""
    files: list[Path] = []
    for name in SCANNED:
        start = root / name
        candidates = [start] if start.is_file() else sorted(start.rglob("*"))
        for path in candidates:
            if (
                path.is_file()
                and path.suffix in TEXT_SUFFIXES
                and not SKIP_PARTS & set(path.relative_to(root).parts)
                and not any(part.endswith(".egg-info") for part in path.parts)
            ):
                files.append(path)
    return files


def _read(path: Path) -> str:
    return path.read_text(encoding="utf-8", errors="replace")


def _lines_with(text: str, start: int) -> int:
    return text.count("\n", 0, start) + 1


def outside_references(text: str, path: Path, root: Path = ROOT) -> list[str]:
    """Mentions of files outside the repository: "line: what" for ``text`` of ``path``."""
    found: list[str] = []
    for name in OUTSIDE_FILES:
        for match in re.finditer(re.escape(name), text):
            found.append(f"{_lines_with(text, match.start())}: {name}")
    for match in CLIMBING_PATH.finditer(text):
        target = (path.parent / match.group(0)).resolve()
        if not target.is_relative_to(root.resolve()):
            found.append(f"{_lines_with(text, match.start())}: {match.group(0)}")
    return found


def absolute_paths(text: str) -> list[str]:
    """Absolute paths of a machine in ``text``: "line: path"."""
    return [f"{_lines_with(text, m.start())}: {m.group(0)}" for m in ABSOLUTE_PATH.finditer(text)]


def slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces -> '-'."""
    text = re.sub(r"[`*_]", "", heading).strip().lower()
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def headings(markdown: str) -> list[str]:
    """Heading texts of a Markdown document, outside fenced code blocks."""
    return [m.group(2) for m in HEADING.finditer(_without_fences(markdown))]


def anchors(markdown: str) -> set[str]:
    """Anchors GitHub gives the headings (repeated headings get -1, -2, ...)."""
    seen: dict[str, int] = {}
    result: set[str] = set()
    for heading in headings(markdown):
        base = slug(heading)
        count = seen.get(base, 0)
        result.add(base if count == 0 else f"{base}-{count}")
        seen[base] = count + 1
    return result


def section_numbers(markdown: str) -> list[str]:
    """Section numbers of the numbered headings ("3", "9.2", ...), in document order."""
    numbers = []
    for heading in headings(markdown):
        match = SECTION_NUMBER.match(heading)
        if match:
            numbers.append(match.group(1))
    return numbers


def _without_fences(markdown: str) -> str:
    return re.sub(r"^```.*?^```", "", markdown, flags=re.MULTILINE | re.DOTALL)


def citation_problems(text: str, docs: Path = DOCS) -> list[str]:
    """Citations of docs/ in ``text`` whose file or section does not exist: "line: citation"."""
    problems: list[str] = []
    for match in CITATION.finditer(text):
        name, number, title = match.groups()
        where = f"{_lines_with(text, match.start())}: {match.group(0)}"
        target = docs / name
        if not target.is_file():
            problems.append(f"{where} (no file docs/{name})")
            continue
        markdown = _read(target)
        if number is not None and number not in section_numbers(markdown):
            problems.append(f"{where} (docs/{name} has no section {number})")
        if title is not None and not any(title in heading for heading in headings(markdown)):
            problems.append(f"{where} (docs/{name} has no heading with {title!r})")
    return problems


def broken_links(markdown: str, path: Path) -> list[str]:
    """Relative links of the Markdown file ``path`` that do not resolve: "target (reason)"."""
    prose = re.sub(r"`[^`\n]*`", "", _without_fences(markdown))
    problems: list[str] = []
    for match in LINK.finditer(prose):
        target = match.group(1)
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        resolved = (path.parent / file_part).resolve() if file_part else path
        if not resolved.exists():
            problems.append(f"{target} (no such file)")
            continue
        if anchor and resolved.suffix == ".md" and anchor not in anchors(_read(resolved)):
            problems.append(f"{target} (no heading with anchor #{anchor})")
    return problems


def _report(findings: dict[str, list[str]]) -> str:
    return "\n".join(f"{name}:{item}" for name, items in findings.items() for item in items)


# --- the checks, on inputs that must fail --------------------------------------------------


def test_outside_references_are_found(tmp_path: Path) -> None:
    (tmp_path / "pkg").mkdir()
    source = tmp_path / "pkg" / "module.py"
    climbing = "../" * 2 + "elsewhere/notes.txt"  # built, so this file does not match its scan
    text = (
        f"see {OUTSIDE_FILES[0]} §3\nthe {OUTSIDE_FILES[1]} text\n"
        f"open('{climbing}')\nfine: ../pkg/module.py\n"
    )
    found = outside_references(text, source, root=tmp_path)
    assert [item.split(":")[0] for item in found] == ["1", "2", "3"]
    assert climbing in found[-1]


def test_absolute_paths_are_found_and_urls_are_not() -> None:
    home = "/" + "home/alice"  # built, so this file does not match its scan
    text = f"cfg = '{home}/heave/sac.yaml'\nurl https://example.org/home/page\n/tmp/zoo\n"
    assert absolute_paths(text) == [f"1: {home}"]


def test_bad_citations_are_found(tmp_path: Path) -> None:
    (tmp_path / "model.md").write_text("# Model\n\n## 1. Frames\n\n### 1.2 Joints\n")
    cite = "docs" + "/model.md"  # built, so this file does not match its scan
    text = (
        f"{cite} §1\n{cite} §1.2\n{cite} §7\n{cite.replace('model', 'missing')} §1\n"
        f'{cite}, "Frames"\n{cite}, "Hydraulics"\n'
    )
    problems = citation_problems(text, docs=tmp_path)
    assert [p.split(":")[0] for p in problems] == ["3", "4", "6"]


def test_broken_links_are_found(tmp_path: Path) -> None:
    (tmp_path / "a.md").write_text("# A\n\n## 2. The plant: `model/`\n")
    page = tmp_path / "index.md"
    text = (
        "[ok](a.md) [ok](a.md#2-the-plant-model) [ok](#index) [web](https://example.org)\n"
        "[bad](b.md) [bad](a.md#3-nothing) `[code](not-a-link.md)`\n"
    )
    page.write_text("# Index\n\n" + text)
    assert broken_links(page.read_text(), page) == [
        "b.md (no such file)",
        "a.md#3-nothing (no heading with anchor #3-nothing)",
    ]


def test_slug_matches_github_anchors() -> None:
    assert slug("10. Nominal rig: values and sources") == "10-nominal-rig-values-and-sources"
    assert slug("9.2 Layer 2: pendulum LQR") == "92-layer-2-pendulum-lqr"
    assert slug("3.4 The simulator: `sim/`") == "34-the-simulator-sim"


# --- the checks, over the repository --------------------------------------------------------


def test_no_reference_to_files_outside_the_repository() -> None:
    findings = {
        path.relative_to(ROOT).as_posix(): found
        for path in scanned_files()
        if (found := outside_references(_read(path), path))
    }
    assert not findings, "references to files outside the repository:\n" + _report(findings)


def test_no_absolute_path_of_a_machine() -> None:
    findings = {
        path.relative_to(ROOT).as_posix(): found
        for path in scanned_files()
        if (found := absolute_paths(_read(path)))
    }
    assert not findings, "absolute paths of a machine:\n" + _report(findings)


def test_every_docs_citation_resolves() -> None:
    findings = {
        path.relative_to(ROOT).as_posix(): found
        for path in scanned_files()
        if (found := citation_problems(_read(path)))
    }
    assert not findings, "citations of docs/ that do not resolve:\n" + _report(findings)


@pytest.mark.parametrize("name", ["architecture.md", "model.md", "howto.md"])
def test_docs_sections_are_numbered_once(name: str) -> None:
    """Citations name sections by number: every ## section is numbered, each number once."""
    markdown = _read(DOCS / name)
    level2 = re.findall(r"^## (.+)$", _without_fences(markdown), flags=re.MULTILINE)
    unnumbered = [h for h in level2 if not SECTION_NUMBER.match(h)]
    assert not unnumbered, f"unnumbered ## sections in {name}: {unnumbered}"
    numbers = section_numbers(markdown)
    assert len(numbers) == len(set(numbers)), f"repeated section numbers in {name}: {numbers}"
    assert [n for n in numbers if "." not in n] == [str(k) for k in range(1, len(level2) + 1)]


@pytest.mark.parametrize(
    "path", [*sorted(DOCS.glob("*.md")), ROOT / "README.md"], ids=lambda p: p.name
)
def test_relative_links_resolve(path: Path) -> None:
    problems = broken_links(_read(path), path)
    assert not problems, f"{path.relative_to(ROOT)}: broken links:\n" + "\n".join(problems)
