"""Problems found in a shot, each printed as one line ``</Prim/Path>.attr: what (expected …)``."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

from .exceptions import ShotError

_MAX_LINE = 1000  # a shot's values may be megabytes of text; an error line stays readable


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a shot: where (prim path and property, or a file) and what."""

    where: str  # a prim path ("/Shot/Plate") or a file path
    prop: str | None
    message: str

    def __str__(self) -> str:
        # a prim path in <>, a file path (an absolute one starts with "/" too) as it is
        prim = self.where.startswith("/") and not os.path.splitext(self.where)[1].startswith(".usd")
        where = f"<{self.where}>" if prim else self.where
        text = f"{where}.{self.prop}: {self.message}" if self.prop else f"{where}: {self.message}"
        text = " ".join(text.split())  # one line, whatever a value's text holds
        return text if len(text) <= _MAX_LINE else text[:_MAX_LINE - 21] + " … (message shortened)"


@dataclass
class Problems:
    """Collects problems while a shot is read; ``raise_first`` turns them into a ShotError."""

    items: list[Problem] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, where, prop: str | None, message: str) -> None:
        message = str(message)
        if len(message) > _MAX_LINE:  # a value may be megabytes: keep what is ever printed
            message = message[:_MAX_LINE] + " …"
        self.items.append(Problem(str(where)[:_MAX_LINE], prop, message))

    def note(self, message: str) -> None:
        self.notes.append(message)

    def __bool__(self) -> bool:
        return bool(self.items)

    def __iter__(self):
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    def raise_first(self, when: str | None = None) -> None:
        """Raise ShotError with the first problem; ``when`` (e.g. "at frame 7") is appended."""
        if self.items:
            at = f" ({when})" if when else ""
            more = f" (and {len(self.items) - 1} more: run 'qcusd check')" if len(self.items) > 1 else ""
            raise ShotError(f"{self.items[0]}{at}{more}")
