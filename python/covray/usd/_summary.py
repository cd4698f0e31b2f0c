"""The warning summary: everything the reader could not translate, once per kind, with prim paths.

Nothing is dropped silently and nothing is fatal unless the caller asks for strictness. Two
severities:

- ``unsupported``: a feature covray does not render (or renders approximately); the image is
  still a faithful render of what covray supports.
- ``missing``: data the stage asked for could not be used (a texture file that does not exist,
  a broken reference, an unknown shader, invalid geometry that was skipped). The image cannot be
  trusted; the CLI exits with code 2.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

UNSUPPORTED = "unsupported"
MISSING = "missing"

# How many prim paths a summary line shows before "and N more".
_SHOWN = 6


@dataclass
class Entry:
    """One kind of problem and every prim it affects."""

    kind: str
    severity: str
    paths: list[str] = field(default_factory=list)
    details: dict[str, str] = field(default_factory=dict)

    def line(self) -> str:
        shown = []
        for p in self.paths[:_SHOWN]:
            d = self.details.get(p)
            shown.append(f"{p} ({d})" if d else p)
        more = len(self.paths) - _SHOWN
        tail = f", and {more} more" if more > 0 else ""
        n = len(self.paths)
        return f"{self.severity}: {self.kind} [{n} prim{'s' if n != 1 else ''}]: {', '.join(shown)}{tail}"


class Summary:
    """Problems collected while reading a stage, grouped by kind (first-seen order)."""

    def __init__(self) -> None:
        self._entries: dict[str, Entry] = {}

    def add(self, kind: str, path: object, detail: str = "", severity: str = UNSUPPORTED) -> None:
        """Records that `kind` affects the prim at `path` (a path is listed once per kind)."""
        e = self._entries.get(kind)
        if e is None:
            e = self._entries[kind] = Entry(kind, severity)
        elif severity == MISSING:
            e.severity = MISSING
        p = str(path)
        if p not in e.details and p not in e.paths:
            e.paths.append(p)
            if detail:
                e.details[p] = detail

    def unsupported(self, kind: str, path: object, detail: str = "") -> None:
        self.add(kind, path, detail, UNSUPPORTED)

    def missing(self, kind: str, path: object, detail: str = "") -> None:
        self.add(kind, path, detail, MISSING)

    def __iter__(self) -> Iterator[Entry]:
        return iter(self._entries.values())

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, kind: object) -> bool:
        return kind in self._entries

    def __getitem__(self, kind: str) -> Entry:
        return self._entries[kind]

    @property
    def has_missing(self) -> bool:
        """True when some data could not be used: the render cannot be trusted."""
        return any(e.severity == MISSING for e in self._entries.values())

    def lines(self) -> list[str]:
        """One line per kind, missing data first."""
        es = sorted(self._entries.values(), key=lambda e: e.severity != MISSING)
        return [e.line() for e in es]

    def as_dict(self) -> dict[str, dict[str, object]]:
        return {
            e.kind: {"severity": e.severity, "paths": list(e.paths), "details": dict(e.details)}
            for e in self._entries.values()
        }


def first_line(e: BaseException) -> str:
    """The message of a USD error without its "Error in <function> at line ... : " preamble:
    the first error's own text, on one line."""
    text = str(e).strip()
    if text.startswith("Error in") and " : '" in text:
        first = text.split("Error in ")[1]
        msg = first.split(" : '", 1)[1].strip().rstrip("'").strip()
        return " ".join(msg.split()) or text
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("Error in") and not line.startswith("Warning"):
            return line
    return text
