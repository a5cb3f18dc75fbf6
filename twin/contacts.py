"""Ground-truth contacts, recorded from pymunk's collision callbacks."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import pymunk


@dataclass(frozen=True, slots=True)
class ContactPart:
    """One side of a contact: a robot (by id), an obstacle (by index) or the wall."""

    kind: str
    index: int

    def __str__(self) -> str:
        return "wall" if self.kind == "wall" else f"{self.kind} {self.index}"


@dataclass(slots=True)
class Contact:
    start_s: float
    robot_id: int
    other: ContactPart
    point_m: tuple[float, float]
    end_s: float | None = None
    """None while the two still touch."""

    @property
    def kind(self) -> str:
        return f"robot-{self.other.kind}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "start_s": self.start_s,
            "end_s": self.end_s,
            "kind": self.kind,
            "robot_id": self.robot_id,
            "other": str(self.other),
            "point_m": list(self.point_m),
        }


class ContactLog:
    """Every touch between a robot and anything, with when, what and where."""

    def __init__(self, clock: Callable[[], float]) -> None:
        self._clock = clock
        self._parts: dict[pymunk.Shape, ContactPart] = {}
        self._open: dict[tuple[pymunk.Shape, pymunk.Shape], Contact] = {}
        self.contacts: list[Contact] = []

    def label(self, shape: pymunk.Shape, part: ContactPart) -> None:
        self._parts[shape] = part

    def forget(self, shape: pymunk.Shape) -> None:
        """A shape left the space: its label goes (its contacts stay in the log)."""
        del self._parts[shape]

    def begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arbiter.shapes
        part_a, part_b = self._parts[a], self._parts[b]
        if part_a.kind == "robot" and part_b.kind == "robot" and part_a.index == part_b.index:
            return
        points = arbiter.contact_point_set.points
        point = points[0].point_a if points else a.body.position  # type: ignore[union-attr]
        contact = Contact(
            start_s=self._clock(),
            robot_id=part_a.index,
            other=part_b,
            point_m=(float(point.x), float(point.y)),
        )
        self._open[(a, b)] = contact
        self.contacts.append(contact)

    def separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        a, b = arbiter.shapes
        contact = self._open.pop((a, b), None)
        if contact is not None:
            contact.end_s = self._clock()

    def __len__(self) -> int:
        return len(self.contacts)
