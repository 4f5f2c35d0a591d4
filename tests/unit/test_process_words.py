"""The docs, the README, the package (its comments, messages, report text and figure labels) speak
of the project — its physics, reasons and sources — never of how it was written: no "the lead",
"issue N", "as the client specified", "this branch", "the issue asks", "the brief", "closing note"."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

# what a reader of the project has none of: the people, tickets and branches it was written through
PROCESS = re.compile(
    r"\bthe lead\b(?!ing)|\bissues? ?#?\d+|\bissue\d+\w*|_issue_?\d+\w*|\bas the client specified|\bthe client's design|"
    r"\bthis branch\b|\bon the branch\b|\bthe issue (?:asks|sets|says|wants|requires)\b|\bthe issue's\b|\bthe brief\b|\bbrief's\b|"
    r"\bclosing note\b", re.I)
# the project's own history (a data file's source line may cite a public repository's commit)
OWN_COMMIT = re.compile(r"\bcommit [0-9a-f]{7,40}\b", re.I)
TEXT = {".md", ".py", ".toml", ".json", ".csv", ".txt", ".xml"}


def _files():
    yield ROOT / "README.md"
    for top in ("docs", "flyfish_mj"):
        for p in sorted((ROOT / top).rglob("*")):
            if p.is_file() and p.suffix in TEXT and "__pycache__" not in p.parts:
                yield p


def hits(text: str, data: bool = False) -> list[str]:
    """Returns each process phrase in text with its line number (data: a data file, whose source
    lines may cite a commit of the repository the data came from)."""
    pats = (PROCESS,) if data else (PROCESS, OWN_COMMIT)
    return [f"{n}: {m.group(0)!r} in {line.strip()[:120]}" for n, line in enumerate(text.splitlines(), 1)
            for pat in pats for m in pat.finditer(line)]


def test_the_pattern_finds_each_process_phrase_and_leaves_the_physics_alone():
    for phrase in ("the lead can choose", "The lead should pass", "physics/ is the lead's", "since issue 10",
                   "found in issue 10's studies", "2 % (issue 10)", "issues 2–6", "on this branch",
                   "as the client specified it", "The client's design card", "the 1 % the issue asks",
                   "issue18b's part", "the brief's 0.5", "from that closing note", "(commit c02077b)",
                   "10 % (the issue's bound)", "PREVIOUS_ISSUE18"):
        assert hits(phrase), phrase
    for physics in ("toward the leading edge", "the Dask client's futures",
                    "a client that drops", "the 2 % bound", "tissue 10 cm"):
        assert not hits(physics), physics


def test_no_process_words_in_docs_readme_or_package():
    found = {str(p.relative_to(ROOT)): h for p in _files()
             if (h := hits(p.read_text(errors="replace"), data="data" in p.relative_to(ROOT).parts))}
    assert not found, "process words (say what the physics is and why instead):\n" + "\n".join(
        f"{path}:{line}" for path, lines in found.items() for line in lines)
