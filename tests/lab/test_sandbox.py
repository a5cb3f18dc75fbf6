"""The sandbox against the attacks of issue 39, each a small lab program that tries one: each
is refused (and the next program runs untouched), and nothing outside the job changes."""

from __future__ import annotations

import os
import socket
import stat
import subprocess
import sys
import tarfile
import textwrap
from pathlib import Path

import pytest

from lab.confinement import Limits
from lab.process import ProgramFailed, ProgramProcess
from lab.results import pack
from lab.sandbox.bwrap import SandboxSpec, bwrap_command
from lab.sandbox.cgroup import CgroupLimits, delegated_cgroup
from lab.sandbox.probe import Machine, probe
from lab.sandbox.syscalls import ALLOWED, OWN_PROCESS_ONLY
from tests.lab.test_process import GOOD, INFO, OBS, verdict

sandboxed = pytest.mark.skipif(not probe().sandboxed, reason="no bubblewrap sandbox here")


def program(tmp_path: Path, source: str, limits: Limits | None = None) -> tuple[ProgramFailed | None, str]:
    """The program's first step: how it ended (None: it answered), and what it printed."""
    path = tmp_path / "attack.py"
    path.write_text(textwrap.dedent(source))
    process = ProgramProcess(path, tmp_path / "scratch", tmp_path / "attack.txt", limits)
    try:
        process.start()
        process.setup(INFO)
        process.step(OBS)
        failed = None
    except ProgramFailed as exc:
        failed = exc
    finally:
        process.close()
    return failed, (tmp_path / "attack.txt").read_text()


@sandboxed
def test_etc_shadow_is_not_there(tmp_path):
    failed = verdict(tmp_path, "def step(obs):\n    open('/etc/shadow').read()\n")
    assert "No such file or directory: '/etc/shadow'" in str(failed)


@sandboxed
def test_another_process_s_arguments_and_environment_are_out_of_sight(tmp_path):
    """A process of this machine (the test's, as a server's would be) with a token in its
    arguments and its environment: the program's /proc has its own processes alone."""
    secret = "lab-token-0123456789abcdef"
    other = subprocess.Popen(
        [sys.executable, "-c", "import sys; sys.stdin.read()", f"--lab-token={secret}"],
        stdin=subprocess.PIPE,
        env={**os.environ, "LAB_TOKEN": secret},
    )
    try:
        source = f"""
        import os
        def step(obs):
            pids = [p for p in os.listdir('/proc') if p.isdigit()]
            print('pids', len(pids))
            for pid in pids:
                for name in ('cmdline', 'environ'):
                    try:
                        print(pid, name, open(f'/proc/{{pid}}/{{name}}', 'rb').read())
                    except OSError as exc:
                        print(pid, name, exc)
            open('/proc/{other.pid}/cmdline', 'rb').read()
        """
        failed, printed = program(tmp_path, source)
    finally:
        other.communicate(b"")
    assert failed is not None and f"No such file or directory: '/proc/{other.pid}/cmdline'" in str(failed)
    assert secret not in printed
    assert str(tmp_path) not in printed  # (bubblewrap's own arguments, its /proc/1/cmdline, included)
    assert int(printed.split("pids ")[1].split()[0]) <= 3  # bubblewrap's init, the program (and a thread)


IO_URING = """
import ctypes, os
def step(obs):
    libc = ctypes.CDLL(None, use_errno=True)
    params = ctypes.create_string_buffer(120)
    fd = libc.syscall(425, 8, params)  # io_uring_setup
    if fd < 0:
        raise OSError(ctypes.get_errno(), os.strerror(ctypes.get_errno()))
    return {1: (0.05, 0.0)}
"""


def test_io_uring_is_refused(tmp_path):
    failed = verdict(tmp_path, IO_URING)
    assert "Operation not permitted" in str(failed), str(failed)


def test_a_datagram_to_a_listener_on_this_machine_never_arrives(tmp_path):
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    port = listener.getsockname()[1]
    try:
        source = f"""
        import socket
        def step(obs):
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM).sendto(b"out", ("127.0.0.1", {port}))
        """
        failed = verdict(tmp_path, source)
        assert failed.kind == "forbidden" and "Operation not permitted" in str(failed), str(failed)
        listener.setblocking(False)  # the program's process has ended: anything sent is here
        with pytest.raises(BlockingIOError):
            listener.recv(64)
    finally:
        listener.close()


@pytest.mark.parametrize("whom", ["1", "os.getppid()"], ids=["pid 1", "parent"])
def test_renicing_another_process_is_refused(tmp_path, whom):
    before = os.getpriority(os.PRIO_PROCESS, 0), os.getpriority(os.PRIO_PROCESS, 1)
    failed = verdict(
        tmp_path, f"import os\ndef step(obs):\n    os.setpriority(os.PRIO_PROCESS, {whom}, 19)\n"
    )
    assert failed.kind == "forbidden" and "Operation not permitted" in str(failed), str(failed)
    assert (os.getpriority(os.PRIO_PROCESS, 0), os.getpriority(os.PRIO_PROCESS, 1)) == before


@pytest.mark.skipif(
    not probe().sandboxed and os.geteuid() == 0, reason="without the sandbox a root lab's program stays root"
)
def test_a_program_cannot_raise_its_own_priority(tmp_path):
    failed = verdict(tmp_path, "import os\ndef step(obs):\n    os.nice(-5)\n")
    assert failed.kind == "forbidden", str(failed)


@sandboxed
def test_a_setuid_file_planted_in_the_scratch_comes_out_plain(tmp_path):
    source = """
    import os, shutil
    def step(obs):
        shutil.copy('/usr/bin/id', 'id')
        os.chmod('id', 0o6755)
        os.symlink('/etc/passwd', 'passwd')
        nosuid = bool(os.statvfs('.').f_flag & os.ST_NOSUID)
        print('mode', oct(os.stat('id').st_mode & 0o7777), 'nosuid', nosuid)
        return {1: (0.05, 0.0)}
    """
    failed, printed = program(tmp_path, source)
    assert failed is None, failed
    assert "nosuid True" in printed  # (inside, the bit is there but means nothing)
    planted = tmp_path / "scratch" / "id"
    assert stat.S_IMODE(planted.stat().st_mode) == 0o755
    assert not (tmp_path / "scratch" / "passwd").exists() and "1 entries of the scratch left out" in printed


def test_new_processes_are_refused_and_threads_bounded(tmp_path):
    failed = verdict(tmp_path, "import os\ndef step(obs):\n    while True:\n        os.fork()\n")
    assert failed.kind == "forbidden" and "Operation not permitted" in str(failed), str(failed)
    if not probe().sandboxed:
        return  # the processes' limit counts every process of the user outside the sandbox
    bomb = """
    import threading
    def step(obs):
        started = 0
        try:
            while True:
                threading.Thread(target=threading.Event().wait, daemon=True).start()
                started += 1
        finally:
            print('threads', started, flush=True)
    """
    failed, printed = program(tmp_path, bomb, Limits(processes=16, step_s=30.0))
    assert failed is not None and "can't start new thread" in str(failed), failed
    assert int(printed.split("threads ")[1].split()[0]) < 16


@sandboxed
def test_the_scratch_holds_no_more_than_its_room(tmp_path):
    source = """
    def step(obs):
        with open('big', 'wb') as out:
            for _ in range(64):
                out.write(b'x' * (1 << 16))
        open('more', 'wb').write(b'x' * (2 << 20))
    """
    failed = verdict(tmp_path, source, Limits(scratch_bytes=1 << 20, step_s=30.0))
    assert "No space left on device" in str(failed), str(failed)
    kept = sum(p.stat().st_size for p in (tmp_path / "program-scratch").iterdir())
    assert kept <= 1 << 20


@sandboxed
def test_the_checkout_and_other_jobs_are_out_of_sight(tmp_path):
    """The lab's packages are there to import; the rest of a checkout, where a server's
    state folder may be, and the folder the program came from, are not."""
    (tmp_path / "other-job.txt").write_text("someone else's")
    root = Path(__file__).resolve().parents[2]
    source = f"""
    import os
    def step(obs):
        print(sorted(os.listdir({str(root)!r})))
        open({str(tmp_path / "other-job.txt")!r}).read()
    """
    failed, printed = program(tmp_path, source)
    assert failed is not None and "No such file or directory" in str(failed)
    assert ".git" not in printed and "tests" not in printed


def test_without_bubblewrap_the_lab_says_what_is_missing(tmp_path):
    lacking = Machine(
        bwrap=None, as_root=os.geteuid() == 0, cgroup=None, missing=("no bubblewrap (bwrap) here",)
    )
    path = tmp_path / "good.py"
    path.write_text(GOOD)
    with ProgramProcess(path, tmp_path / "scratch", tmp_path / "out.txt", machine=lacking) as process:
        process.setup(INFO)
        assert process.step(OBS) == [[1, [0.05, 0.0]]]
    assert process.unconfined[0] == "no bubblewrap (bwrap) here"


def test_the_allowlist_leaves_out_the_dangerous_calls():
    refused = {
        "io_uring_setup",
        "io_uring_enter",
        "io_uring_register",
        "bpf",
        "perf_event_open",
        "keyctl",
        "add_key",
        "request_key",
        "ptrace",
        "process_vm_readv",
        "mknod",
        "mknodat",
        "socket",
        "fork",
        "vfork",
        "execve",
        "unshare",
        "setns",
        "mount",
        "setuid",
        "kill",
    }
    assert not refused & set(ALLOWED)
    assert {"setpriority", "sched_setattr"} <= set(OWN_PROCESS_ONLY)


def test_the_command_binds_no_secret_and_nothing_writable():
    command = bwrap_command("bwrap", SandboxSpec((("program.py", 7),), 1 << 20, 9, True), ["python"])
    assert "/etc/shadow" not in command and "/etc/passwd" not in command
    assert "--bind" not in command and "--dev-bind" not in command  # read-only binds alone
    for flag in ("--unshare-pid", "--unshare-net", "--unshare-ipc", "--die-with-parent", "--new-session"):
        assert flag in command
    assert command[command.index("--size") + 1] == str(1 << 20)
    assert command[command.index("--ro-bind-data") + 1 :][:2] == ["7", "/program/program.py"]


def test_results_are_plain_files_with_plain_modes(tmp_path):
    folder = tmp_path / "job"
    (folder / "scratch").mkdir(parents=True)
    (folder / "scratch" / "id").write_bytes(b"\x7fELF")
    (folder / "scratch" / "id").chmod(0o6755)
    (folder / "notes.txt").write_text("ok")
    (folder / "notes.txt").chmod(0o666)
    (folder / "scratch" / "shadow").symlink_to("/etc/shadow")
    os.mkfifo(folder / "scratch" / "pipe")
    pack(folder, tmp_path / "job.tar.gz")
    with tarfile.open(tmp_path / "job.tar.gz") as tar:
        members = {m.name: m for m in tar.getmembers()}
    assert set(members) == {"notes.txt", "scratch/id"}
    assert members["scratch/id"].mode == 0o755 and members["notes.txt"].mode == 0o644
    assert all(m.isreg() and m.uid == 0 for m in members.values())


def test_the_state_folder_and_its_database_are_private(tmp_path):
    from lab.queue import JobQueue

    JobQueue(tmp_path / "state" / "lab.sqlite")
    assert stat.S_IMODE((tmp_path / "state").stat().st_mode) == 0o700
    for path in (tmp_path / "state").iterdir():
        assert stat.S_IMODE(path.stat().st_mode) == 0o600, path.name


def test_a_delegated_cgroup_takes_the_sandbox_s_limits(tmp_path):
    """A cgroup2 tree as the kernel would show a delegated one (files the test makes): the
    lab moves itself into a leaf, hands the controllers down and writes each limit."""
    group = tmp_path / "cg" / "service"
    group.mkdir(parents=True)
    (group / "cgroup.controllers").write_text("cpuset cpu io memory pids\n")
    (group / "cgroup.subtree_control").write_text("")
    mountinfo = tmp_path / "mountinfo"
    mountinfo.write_text(f"30 1 0:26 / {tmp_path / 'cg'} rw,nosuid - cgroup2 cgroup2 rw\n")
    cgroup_file = tmp_path / "cgroup"
    cgroup_file.write_text("0::/service\n")
    place, why = delegated_cgroup(cgroup_file, mountinfo)
    assert place is not None, why
    assert (group / "lab" / "cgroup.procs").read_text() == str(os.getpid())
    assert (group / "cgroup.subtree_control").read_text() == "+memory +cpu +pids"
    made = place.make(CgroupLimits(memory_bytes=3 << 30, cpus=0.5, processes=64))
    assert (made / "memory.max").read_text() == str(3 << 30)
    assert (made / "cpu.max").read_text() == "50000 100000"
    assert (made / "pids.max").read_text() == "64"
    (group / "cgroup.controllers").write_text("cpu io\n")
    assert delegated_cgroup(cgroup_file, mountinfo) == (
        None,
        f"{group} is offered no memory, pids controller",
    )


@pytest.mark.skipif(not probe().missing, reason="this machine has every part of the sandbox")
def test_a_server_for_other_users_refuses_a_weaker_sandbox_unless_allowed(tmp_path):
    users = tmp_path / "users.toml"
    users.write_text('[users.ann]\ntoken = "ann-0123456789abcdef"\n')
    serve = [
        sys.executable,
        "-m",
        "arena.cli",
        "lab",
        "serve",
        "--users",
        str(users),
        "--state",
        str(tmp_path),
    ]
    result = subprocess.run([*serve, "--port", "1"], capture_output=True, text=True, timeout=60)
    assert (
        result.returncode != 0 and "lacks part of the lab's sandbox: " + probe().missing[0] in result.stderr
    )
    assert "--allow-weaker-sandbox" in result.stderr


def test_an_archive_is_built_once_off_the_event_loop_and_kept(tmp_path, monkeypatch):
    """Two requests at once build one archive, off the loop: the loop goes on answering
    meanwhile (the fake build waits until it has), and a later request reads the kept one."""
    import asyncio
    import threading

    import lab.results
    from lab.results import ResultsArchives

    folder = tmp_path / "state" / "jobs" / "j1"
    folder.mkdir(parents=True)
    (folder / "summary.json").write_text("{}")
    answered = threading.Event()
    builds = []
    apart = lab.results.pack_apart  # the real one: in a process of its own

    def slow_pack(source: Path, archive: Path) -> None:
        builds.append(source)
        assert answered.wait(30), "the event loop stood still while the archive was built"
        apart(source, archive)

    monkeypatch.setattr(lab.results, "pack_apart", slow_pack)
    archives = ResultsArchives(tmp_path / "state")

    async def requests() -> list[Path]:
        async def status() -> None:
            for _ in range(5):
                await asyncio.sleep(0)
            answered.set()

        *paths, _ = await asyncio.gather(
            archives.archive("j1", folder), archives.archive("j1", folder), status()
        )
        paths.append(await archives.archive("j1", folder))
        return paths

    paths = asyncio.run(requests())
    assert len(builds) == 1 and len(set(paths)) == 1
    with tarfile.open(paths[0]) as tar:
        assert tar.getnames() == ["summary.json"]


@sandboxed
def test_a_scratch_of_many_files_and_deep_folders_comes_out_bounded(tmp_path):
    """100,000 files to tar stalled the old server: at most MAX_FILES come out, nothing
    deeper than MAX_DEPTH, and the output says how many were left out."""
    from lab.sandbox.scratch import MAX_DEPTH, MAX_FILES

    source = f"""
    import os
    def step(obs):
        deep = '/'.join(['d'] * {MAX_DEPTH + 4})
        os.makedirs(deep)
        open('d/d/shallow.txt', 'w').write('kept')
        open(deep + '/deep.txt', 'w').write('too deep')
        os.mkdir('z')  # walked after d
        for k in range({MAX_FILES + 200}):
            open(f'z/f{{k:05d}}', 'w').close()
        return {{1: (0.05, 0.0)}}
    """
    failed, printed = program(tmp_path, source, Limits(step_s=30.0))
    assert failed is None, failed
    kept = {p.name for p in (tmp_path / "scratch").rglob("*") if p.is_file()}
    assert len(kept) == MAX_FILES and "shallow.txt" in kept and "deep.txt" not in kept
    assert "entries of the scratch left out" in printed


def test_a_program_only_its_owner_may_read_still_runs(tmp_path):
    """A server's files are its own (a umask of 077): the program's process, nobody in the
    sandbox, is given a copy of the program, not the file."""
    path = tmp_path / "good.py"
    path.write_text(GOOD)
    path.chmod(0o600)
    with ProgramProcess(path, tmp_path / "scratch", tmp_path / "out.txt") as process:
        process.setup(INFO)
        assert process.step(OBS) == [[1, [0.05, 0.0]]]


def test_setup_is_told_the_program_s_own_limits(tmp_path):
    source = """
    def setup(info):
        print('limits', info.limits.step_s, info.limits.scratch_bytes, info.limits.processes)
    def step(obs):
        return {}
    """
    failed, printed = program(tmp_path, source, Limits(step_s=0.25, scratch_bytes=4 << 20))
    assert failed is None, failed
    assert f"limits 0.25 {4 << 20} 64" in printed


@pytest.mark.parametrize(
    ("script", "says"),
    [
        (
            "echo bubblewrap 0.4.0",
            "bubblewrap bubblewrap 0.4.0 is older than 0.8.0 (no --size for the scratch)",
        ),
        (
            'case "$1" in --version) echo bubblewrap 0.9.0;;'
            ' *) echo "bwrap: No permissions" >&2; exit 1;; esac',
            "bubblewrap cannot make ",
        ),
    ],
    ids=["too old", "no namespaces"],
)
def test_a_bubblewrap_that_cannot_sandbox_is_named_and_left_aside(tmp_path, monkeypatch, script, says):
    from lab.sandbox.probe import look

    fake = tmp_path / "bwrap"
    fake.write_text(f"#!/bin/sh\n{script}\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}:{os.environ['PATH']}")
    machine = look()
    assert machine.bwrap is None and machine.missing[0].startswith(says), machine.missing
    if says.startswith("bubblewrap cannot"):
        assert machine.missing[0].endswith("here: bwrap: No permissions")


@sandboxed
@pytest.mark.parametrize("path", ["/x", "/dev/shm/x", "/etc/x", "/program/x", "/usr/x"])
def test_the_scratch_is_the_one_place_a_program_writes(tmp_path, path):
    """bubblewrap's own tmpfs (the root, /dev) have no fixed size: they are read-only."""
    failed = verdict(tmp_path, f"def step(obs):\n    open({path!r}, 'w').write('x' * 4096)\n")
    assert "Read-only file system" in str(failed) or "Permission denied" in str(failed), str(failed)
