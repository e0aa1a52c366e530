"""Problems found in a shot, each printed as one line ``</Prim/Path>.attr: what (expected …)``."""

from __future__ import annotations

from dataclasses import dataclass, field

from .exceptions import ShotError


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a shot: where (prim path and property, or a file) and what."""

    where: str  # a prim path ("/Shot/Plate") or a file path
    prop: str | None
    message: str

    def __str__(self) -> str:
        where = f"<{self.where}>" if self.where.startswith("/") else self.where
        return f"{where}.{self.prop}: {self.message}" if self.prop else f"{where}: {self.message}"


@dataclass
class Problems:
    """Collects problems while a shot is read; ``raise_first`` turns them into a ShotError."""

    items: list[Problem] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def add(self, where, prop: str | None, message: str) -> None:
        self.items.append(Problem(str(where), prop, message))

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
