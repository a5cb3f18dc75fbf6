"""``arena hardware flash``: avrdude's answers told in a sentence, the bootloader's 1200-baud
reset, and the failures before avrdude runs."""

from __future__ import annotations

import os
import shutil
import subprocess
import tty

import pytest

from arena.cli import main
from hardware.flashing import FlashError, avrdude_command, explain, flash, touch_reset

# avrdude 7.1's answers: NOT_RESPONDING as it printed it here (a pseudo-terminal with no
# bootloader behind it, after 50 s); the others from its message formats (the strings in
# Debian's avrdude binary: "verification mismatch at %s page addr 0x%04x", "Yikes!  Invalid
# device signature.", "expected signature for %s is %02X %02X %02X", "%d byte%s of %s%s
# verified")
NOT_RESPONDING = """avrdude error: programmer is not responding
avrdude error: initialization failed, rc=-1
        - double check the connections and try again

avrdude done.  Thank you.
"""
MISMATCH = """avrdude: verifying flash memory against robot.hex
avrdude error: verification mismatch at flash page addr 0x0100
avrdude error: verification mismatch

avrdude done.  Thank you.
"""
SIGNATURE = """avrdude error: Yikes!  Invalid device signature.
avrdude error: expected signature for ATmega32U4 is 1E 95 87
"""
FLASHED = """avrdude: writing 5568 bytes flash ...
avrdude: 5568 bytes of flash written
avrdude: verifying flash memory against robot.hex
avrdude: 5568 bytes of flash verified

avrdude done.  Thank you.
"""


def test_what_avrdude_says_is_told_in_a_sentence():
    assert "no bootloader answered" in explain(NOT_RESPONDING, 1)
    mismatch = explain(MISMATCH, 1)
    assert "does not read back as written" in mismatch and "at flash page addr 0x0100" in mismatch
    assert explain(SIGNATURE, 1) == "the chip on the port is not an ATmega32U4"
    assert explain(FLASHED, 0) is None
    other = explain("avrdude: something new\nwent wrong\n", 1)
    assert other == "avrdude failed: avrdude: something new / went wrong"


def test_the_command_is_caterinas():
    assert avrdude_command("robot.hex", "/dev/ttyACM1") == [
        "avrdude",
        *("-p", "atmega32u4", "-c", "avr109", "-P", "/dev/ttyACM1", "-b", "57600", "-D"),
        *("-U", "flash:w:robot.hex:i"),
    ]


@pytest.mark.skipif(shutil.which("avrdude") is None, reason="no avrdude (Debian's package)")
def test_avrdudes_own_answer_for_a_port_that_is_not_there(tmp_path):
    missing = str(tmp_path / "ttyACM7")
    result = subprocess.run(avrdude_command(tmp_path / "robot.hex", missing), capture_output=True, text=True)
    assert explain(result.stdout + result.stderr, result.returncode) == (
        "avrdude cannot open the port: is the board plugged in, and is the port right?"
    )


@pytest.fixture
def pty_port():
    master, slave = os.openpty()
    tty.setraw(slave)
    yield os.ttyname(slave)
    os.close(master)
    os.close(slave)


def test_the_1200_baud_touch_waits_for_the_bootloaders_new_port(pty_port):
    seen = [{pty_port}, {pty_port}, {pty_port, "/dev/ttyACM1"}]
    calls = iter(seen + [seen[-1]] * 100)
    assert touch_reset(pty_port, ports=lambda: next(calls), poll_s=0.001) == "/dev/ttyACM1"


def test_the_same_port_back_after_it_went_away_is_the_bootloader(pty_port):
    calls = iter([{pty_port}, set(), set(), {pty_port}] + [{pty_port}] * 100)
    assert touch_reset(pty_port, ports=lambda: next(calls), poll_s=0.001) == pty_port


def test_no_bootloader_after_the_touch_says_to_press_reset(pty_port):
    with pytest.raises(FlashError, match="press its reset button and run again with --no-reset"):
        touch_reset(pty_port, ports=lambda: {pty_port}, wait_s=0.05, poll_s=0.01)


def test_failures_before_avrdude_are_named(tmp_path, pty_port):
    hex_file = tmp_path / "robot.hex"
    with pytest.raises(FlashError, match="is not built: run make firmware"):
        flash(hex_file, pty_port)
    hex_file.write_text(":00000001FF\n")
    with pytest.raises(FlashError, match="no port /nonexistent/ttyACM0: is the board plugged in"):
        flash(hex_file, "/nonexistent/ttyACM0")
    with pytest.raises(FlashError, match="not-avrdude is not installed"):
        flash(hex_file, pty_port, avrdude="not-avrdude")


def test_the_command_line_says_what_went_wrong_in_one_line(tmp_path, capsys):
    code = main(
        ["hardware", "flash", "--port", str(tmp_path / "ttyACM0"), "--hex", str(tmp_path / "robot.hex")]
    )
    assert code == 2
    assert "is not built: run make firmware" in capsys.readouterr().err
