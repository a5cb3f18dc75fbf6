"""A program's process: each kind of hostile program ends its own job with its own verdict, and
the next program runs untouched."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from lab.commands import CommandCheck
from lab.confinement import Limits
from lab.process import ProgramFailed, ProgramProcess
from lab.sandbox.landlock import landlock_abi
from lab.sandbox.probe import probe

INFO = {
    "robot_ids": [1, 2],
    "table_m": [1.2, 0.8],
    "dt_s": 1 / 30,
    "goals": [[1, [1.0, 0.4]], [2, None]],
    "max_speed_m_s": 0.2,
    "max_turn_rad_s": 5.0,
    "robot_radius_m": 0.042,
    "goal_tolerance_m": 0.01,
}
OBS = {
    "t_s": 0.0,
    "dt_s": 1 / 30,
    "poses": [[1, [0.2, 0.4, 0.0]], [2, [0.6, 0.4, 3.14]]],
    "goals": INFO["goals"],
    "obstacles": [],
}
GOOD = """
def setup(info):
    print("robots", info.robot_ids, "goal of 1:", info.goals[1])

def step(obs):
    x, y, heading = obs.poses[1]
    return {1: (0.05, 0.0)}
"""


def run(
    tmp_path: Path, source: str, limits: Limits | None = None, name: str = "program", on_cpu: bool = False
) -> tuple:
    """The program's first step's commands, checked; or the ProgramFailed that ended it."""
    program = tmp_path / f"{name}.py"
    program.write_text(textwrap.dedent(source))
    process = ProgramProcess(program, tmp_path / f"{name}-scratch", tmp_path / f"{name}.txt", limits)
    try:
        process.start(steps_on_cpu=on_cpu)
        process.setup(INFO)
        return CommandCheck([1, 2], 0.2, 0.04)(process.step(OBS)), process
    except ProgramFailed as failed:
        return failed, process
    finally:
        process.close()


def verdict(tmp_path: Path, source: str, limits: Limits | None = None) -> ProgramFailed:
    failed, _ = run(tmp_path, source, limits)
    assert isinstance(failed, ProgramFailed), f"the program was not stopped: {failed}"
    # and the next job's program runs as if nothing had happened
    (v, w), process = run(tmp_path, GOOD, name="next")
    assert v.tolist() == [0.05, 0.0] and w.tolist() == [0.0, 0.0]
    assert "robots (1, 2) goal of 1: (1.0, 0.4)" in (tmp_path / "next.txt").read_text()
    return failed


def test_an_exception_gives_the_program_s_own_traceback(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    speeds = {}\n    return speeds[7]\n")
    assert failed.kind == "exception" and "KeyError: 7" in str(failed)
    shown = "/program/program.py" if probe().sandboxed else tmp_path / "program.py"  # as the program sees it
    assert f'File "{shown}", line 3, in step' in failed.traceback
    assert "lab/child.py" not in failed.traceback  # the lab's own frames are left out


def test_an_endless_loop_is_stopped_after_the_step_budget(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    while True:\n        pass\n")
    assert failed.kind == "timeout" and "took longer than its 100 ms" in str(failed)


def test_a_sleep_past_the_budget_is_stopped(tmp_path):
    failed = verdict(tmp_path, "import time\ndef step(obs):\n    time.sleep(30)\n")
    assert failed.kind == "timeout"


SLOW_TO_ANSWER = """
import time
def step(obs):
    time.sleep(0.3)  # no CPU time spent, as a program waiting for a core on a busy machine
    return {1: (0.05, 0.0)}
"""


def test_on_a_budget_of_cpu_time_a_step_that_waits_for_a_core_is_not_stopped(tmp_path):
    """A check (a twin ticking as fast as it can) counts a step's CPU time: a busy machine
    that keeps a program waiting for a core does not fail it; on the wall's budget, as on a
    table, the same step is stopped."""
    (v, _), process = run(tmp_path, SLOW_TO_ANSWER, on_cpu=True)
    assert v.tolist() == [0.05, 0.0] and process.step_s_max >= 0.3
    failed, _ = run(tmp_path, SLOW_TO_ANSWER, name="walled")
    assert isinstance(failed, ProgramFailed) and "took longer than its 100 ms: stopped" in str(failed)


def test_on_a_budget_of_cpu_time_an_endless_loop_is_stopped_when_it_is_spent(tmp_path):
    failed, process = run(tmp_path, "def step(obs):\n    while True:\n        pass\n", on_cpu=True)
    assert isinstance(failed, ProgramFailed) and failed.kind == "timeout"
    assert "step(obs) took longer than its 100 ms of CPU time: stopped" in str(failed)


def test_on_a_budget_of_cpu_time_a_step_that_never_answers_is_stopped_after_its_wait(tmp_path):
    """Sleeping spends no CPU time: the wall stops it, at 50 budgets (1 s of 20 ms)."""
    asleep = "import time\ndef step(obs):\n    time.sleep(60)\n"
    failed, _ = run(tmp_path, asleep, Limits(step_s=0.02), on_cpu=True)
    assert isinstance(failed, ProgramFailed) and failed.kind == "timeout"
    said = r"step\(obs\) waited 1(\.\d+)? s of wall time, using 0 ms of its 20 ms of CPU time: stopped"
    assert re.search(said, str(failed))


def test_a_slow_import_is_stopped_after_the_setup_budget(tmp_path):
    failed = verdict(tmp_path, "import time\ntime.sleep(30)\ndef step(obs):\n    pass\n", Limits(setup_s=0.5))
    assert failed.kind == "timeout" and "starting and importing the program" in str(failed)


def test_non_finite_commands_name_the_robot(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    return {1: (float('nan'), 0.0)}\n")
    assert failed.kind == "non_finite" and "robot 1's command is (nan, 0.0)" in str(failed)


@pytest.mark.parametrize(
    ("returned", "says"),
    [
        ("[(0.1, 0.0)]", "step returned list, not a dict"),
        ("{1: 'fast'}", "robot 1's command is 'fast'"),
        ("{1: (0.1, 0.0, 0.2)}", "robot 1's command is [0.1, 0.0, 0.2]"),
        ("{'1': (0.1, 0.0)}", "the key '1': robot ids are ints"),
        ("{1: object()}", "not numbers"),
    ],
)
def test_malformed_commands_say_what_was_wrong(tmp_path, returned, says):
    failed = verdict(tmp_path, f"def step(obs):\n    return {returned}\n")
    assert failed.kind == "malformed" and says in str(failed), str(failed)


def test_numpy_numbers_are_numbers(tmp_path):
    (v, w), _ = run(tmp_path, "import numpy as np\ndef step(obs):\n    return {2: np.array([0.1, 0.5])}\n")
    assert v.tolist() == [0.0, 0.1] and w.tolist() == [0.0, 0.5]


def test_a_robot_not_on_the_table_is_refused(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    return {9: (0.1, 0.0)}\n")
    assert failed.kind == "unknown_robot" and "robot 9, which is not on the table (1, 2)" in str(failed)


def test_a_flood_of_output_ends_at_its_room(tmp_path):
    flood = "def step(obs):\n    while True:\n        print('x' * 10000)\n"
    failed = verdict(tmp_path, flood, Limits(output_bytes=1 << 20, step_s=30.0))
    assert failed.kind == "output"
    assert (tmp_path / "program.txt").stat().st_size <= 1 << 20


def test_memory_exhaustion_ends_the_program_alone(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    hog = bytearray(8 << 30)\n")
    assert failed.kind == "memory" and "MemoryError" in str(failed)


def test_cpu_time_runs_out(tmp_path):
    spin = "def step(obs):\n    while True:\n        pass\n"
    failed = verdict(tmp_path, spin, Limits(cpu_s=1, step_s=60.0))
    assert failed.kind == "cpu" and "its 1 s of CPU time" in str(failed)


def test_a_process_that_exits_says_so(tmp_path):
    failed = verdict(tmp_path, "import os\ndef step(obs):\n    os._exit(3)\n")
    assert failed.kind == "crashed" and "exited (code 3)" in str(failed)


def test_relative_folders_are_taken_from_where_the_lab_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "p.py").write_text(GOOD)
    process = ProgramProcess(Path("p.py"), Path("out/scratch"), Path("out/output.txt"))
    (tmp_path / "out").mkdir()
    with process:
        process.setup(INFO)
        assert process.step(OBS) == [[1, [0.05, 0.0]]]
    assert "robots (1, 2)" in (tmp_path / "out" / "output.txt").read_text()


def test_a_process_that_dies_on_its_way_up_shows_its_last_words(tmp_path):
    failed = verdict(tmp_path, "import os, sys\nprint('about to go')\nsys.stdout.flush()\nos._exit(4)\n")
    assert failed.kind == "crashed" and "exited (code 4)" in str(failed) and "about to go" in failed.traceback


def test_a_program_without_step_is_refused_at_import(tmp_path):
    failed = verdict(tmp_path, "def stepp(obs):\n    pass\n")
    assert failed.kind == "exception" and "program.py has no step(obs) function" in str(failed)


def test_a_syntax_error_points_at_the_line(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    return {1: (0.1, 0.0)\n")
    assert failed.kind == "exception" and "SyntaxError" in str(failed)
    assert "program.py" in failed.traceback


@pytest.mark.parametrize(
    "attempt",
    [
        "import os\n    os.fork()",
        "import subprocess\n    subprocess.run(['true'])",
        "import socket\n    socket.create_connection(('127.0.0.1', 8000))",
        "import os, signal\n    os.kill(os.getppid(), signal.SIGKILL)",
    ],
    ids=["fork", "subprocess", "network", "signal the lab"],
)
def test_new_processes_sockets_and_signals_are_refused(tmp_path, attempt):
    failed = verdict(tmp_path, f"def step(obs):\n    {attempt}\n")
    assert failed.kind == "forbidden" and "PermissionError" in str(failed), str(failed)


needs_walls = pytest.mark.skipif(
    landlock_abi() == 0 and not probe().sandboxed, reason="neither bubblewrap nor Landlock here"
)
REFUSED = (
    "Permission denied",
    "Operation not permitted",
    "No such file or directory",
    "Read-only file system",
)
"""How a path out of reach fails: refused (Landlock, seccomp), or not there at all (the sandbox)."""


@needs_walls
def test_a_serial_port_is_out_of_reach(tmp_path):
    """The emulated table's radio is a pseudo-terminal like this one: the program cannot
    open it, though it is the same user's (in the sandbox its /dev has no such device), nor
    make one of its own (/dev/ptmx)."""
    import os

    ours, theirs = os.openpty()
    try:
        for device in (os.ttyname(theirs), "/dev/ttyS0", "/dev/ptmx"):
            failed = verdict(tmp_path, f"def step(obs):\n    open({device!r}, 'r+b')\n")
            assert any(why in str(failed) for why in REFUSED), str(failed)
    finally:
        os.close(ours)
        os.close(theirs)


@needs_walls
def test_a_program_writes_its_scratch_folder_and_nothing_else(tmp_path):
    outside = tmp_path / "outside.txt"
    source = f"""
    def step(obs):
        open("notes.txt", "w").write("mine")
        open({str(outside)!r}, "w").write("not mine")
    """
    failed = verdict(tmp_path, source)
    assert any(why in str(failed) for why in REFUSED) and not outside.exists(), str(failed)
    assert (tmp_path / "program-scratch" / "notes.txt").read_text() == "mine"


def test_a_step_without_obstacles_keeps_the_last_ones_the_process_was_sent(tmp_path):
    """The pilot sends the obstacles with the first step only (they seldom change, and
    encoding them every tick was most of a step's cost): the program sees them every step."""
    from lab.contract import Observation

    program = tmp_path / "count.py"
    program.write_text("def step(obs):\n    return {1: (0.01 * len(obs.obstacles), 0.0)}\n")
    square = [[0.5, 0.3], [0.7, 0.3], [0.7, 0.5], [0.5, 0.5]]
    first = Observation.from_json({**OBS, "obstacles": [square, square]})
    with ProgramProcess(program, tmp_path / "scratch", tmp_path / "out.txt") as process:
        process.setup(INFO)
        check = CommandCheck([1, 2], 0.2, 0.04)
        assert check(process.step(first.as_json()))[0].tolist() == [0.02, 0.0]
        for _ in range(3):
            assert check(process.step(first.as_json(obstacles=False)))[0].tolist() == [0.02, 0.0]
        assert check(process.step({**first.as_json(), "obstacles": []}))[0].tolist() == [0.0, 0.0]


def test_a_number_outside_float_range_is_malformed(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    return {1: (10**400, 0.0)}\n")
    assert failed.kind == "malformed" and "robot 1's command is [1000" in str(failed), str(failed)
    assert "a number outside float range" in str(failed) and len(str(failed)) < 200


RAW = """
import os, sys, time
def step(obs):
    os.write(int(sys.argv[1]), {line!r})  # the reply channel, written past the lab's child
    time.sleep(30)
"""
"""A program that writes its own line on the reply channel (it is a descriptor of its process)."""


@pytest.mark.parametrize(
    ("line", "says"),
    [
        (b"[" * 100_000 + b"\n", "nested too deeply"),
        (b'{"ok": [[1, [0.1, \xff]]]}\n', "not UTF-8 (byte 18)"),
        (b'{"ok": [[1, [0.1, 0.0]]]}' + b" " * (1 << 20) + b"\n", "a reply longer than 1048576 bytes"),
        (b'{"ok": [[1, [1' + b"0" * 5000 + b", 0.0]]]}\n", "not JSON"),
        (b'{"nothing": 1}\n', "sent no commands"),
        (b"\xfe\xff\x00{\n", "not UTF-8"),
    ],
    ids=["too deep", "not utf-8", "too long", "too many digits", "no commands", "utf-16"],
)
def test_a_reply_the_lab_cannot_decode_is_malformed(tmp_path, line, says):
    failed = verdict(tmp_path, RAW.format(line=line))
    assert failed.kind == "malformed" and says in str(failed), str(failed)
    assert failed.traceback == ""


def test_a_program_that_writes_its_own_reply_is_ended_with_its_verdict(tmp_path):
    """A line the lab's child never sends is the program's own: its process is killed as the
    verdict is given, not waited for (it sleeps 30 s here)."""
    program = tmp_path / "forger.py"
    program.write_text(RAW.format(line=b'{"nothing": 1}\n'))
    with ProgramProcess(program, tmp_path / "scratch", tmp_path / "out.txt") as process:
        process.setup(INFO)
        assert process.alive
        with pytest.raises(ProgramFailed, match="sent no commands"):
            process.step(OBS)
        assert not process.alive


def test_a_process_that_says_something_else_than_ready_is_malformed(tmp_path):
    source = "import os, sys\nos.write(int(sys.argv[1]), b'{\"ready\": 5}\\n')\ndef step(obs):\n    pass\n"
    failed = verdict(tmp_path, source)
    assert failed.kind == "malformed" and "something else than ready" in str(failed), str(failed)
