"""The check beside the run (a twin server's way): its verdict is heard as soon as it comes,
an error of the check's own is raised with its traceback, a check still going is stopped,
and a halted pilot ends the run at its next tick."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from lab.check_beside import CheckBeside
from lab.commands import CommandCheck
from lab.pilot import Halt, ProgramPilot
from lab.program_ends import ProgramFailed

WAIT_S = 60.0
"""A safety net for waiting on an event, never a fixed delay."""


class Heard:
    def __init__(self) -> None:
        self.said: list[str] = []
        self.event = threading.Event()

    def __call__(self, said: str) -> None:
        self.said.append(said)
        self.event.set()


def failing() -> str:
    return "the check failed: episode 0: robot 1 touched robot 2 at 3.00 s"


def broken() -> str:
    raise ValueError("no such scenario file")


def endless() -> str:
    while True:
        time.sleep(1.0)


def test_a_verdict_is_heard_as_it_comes_and_given_back():
    heard = Heard()
    beside = CheckBeside(failing, heard)
    assert heard.event.wait(WAIT_S)  # while the run would still be going
    assert heard.said == [failing()]
    assert beside.verdict() == failing()
    passed = Heard()
    assert CheckBeside(lambda: "", passed).verdict() == "" and passed.said == [""]


def test_an_error_of_the_check_itself_is_raised_with_its_traceback():
    heard = Heard()
    beside = CheckBeside(broken, heard)
    with pytest.raises(
        RuntimeError, match=r"(?s)failed on the lab's side.*ValueError: no such scenario file"
    ):
        beside.verdict()
    assert heard.said == ["the check could not be run: ValueError: no such scenario file"]


def test_a_check_still_going_is_stopped_and_its_end_heard():
    heard = Heard()
    beside = CheckBeside(endless, heard)
    beside.stop()
    assert heard.said and "ended without a verdict" in heard.said[0]


class Unused:
    """A program's process a halted pilot never reaches."""

    steps = 0

    def step(self, obs: dict) -> dict:
        raise AssertionError("a halted run asked the program for a step")


def test_a_halted_pilot_ends_the_run_with_the_reason():
    halt = Halt()
    pilot = ProgramPilot(Unused(), [1], {1: (1.0, 0.4)}, CommandCheck([1], 0.2, 0.04), halt)  # type: ignore[arg-type]
    halt.reason = failing()
    with pytest.raises(ProgramFailed, match="robot 1 touched robot 2") as ended:
        pilot.step(np.array([[0.2, 0.4, 0.0]]), np.array([[1.0, 0.4]]), np.array([1 / 30]))
    assert ended.value.kind == "halted"
