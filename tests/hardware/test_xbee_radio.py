"""The XBee radio driven by digi-xbee over a pseudo-terminal to the coordinator emulator."""

from __future__ import annotations

import time

import pytest

from hardware.emulator import CoordinatorEmulator
from hardware.protocol import BatteryReply, BatteryRequest, Ping, Pong, Stop, Wheels, decode, encode
from hardware.settings import hardware_settings
from hardware.xbee_radio import RadioError, XBeeRadio
from stack.config import load_config
from stack.messages import Delivery, WheelCommand

pytestmark = pytest.mark.realtime

RADIO = load_config().radio
XBEE = hardware_settings(load_config()).xbee
ADDRESS_OF = {int(k): v for k, v in XBEE.addresses.items()}


class Robots:
    """The firmware's side, as docs/protocol.md has it: wheels, stop, battery, ping."""

    def __init__(self):
        self.wheels = {rid: (0.0, 0.0) for rid in ADDRESS_OF}
        self.received: list[tuple[int, object]] = []
        self.volts = 3.93

    def __call__(self, address: str, payload: bytes):
        rid = next(r for r, a in ADDRESS_OF.items() if a.upper() == address.upper())
        message = decode(payload)
        self.received.append((rid, message))
        if isinstance(message, Wheels):
            self.wheels[rid] = (message.left_rpm, message.right_rpm)
        elif isinstance(message, Stop):
            self.wheels[rid] = (0.0, 0.0)
        elif isinstance(message, BatteryRequest):
            return encode(BatteryReply(message.seq, self.volts))
        elif isinstance(message, Ping):
            return encode(Pong(message.seq))
        return None


@pytest.fixture(params=[False, True], ids=["api", "escaped"])
def link(request, tmp_path):
    robots = Robots()
    emulator = CoordinatorEmulator(tmp_path / "xbee", robots, escaped=request.param, delay_s=0.0005)
    yield emulator, robots
    emulator.close()


def radio_for(emulator):
    """The coordinator's settings matching the emulated module's API mode."""
    mode = "escaped" if emulator.mode.name == "ESCAPED_API_MODE" else "api"
    return XBEE.model_copy(update={"api_mode": mode})


def wait_for(condition, timeout_s=3.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.01)
    return False


def test_wheel_commands_reach_each_robot_with_a_delivery_status(link):
    emulator, robots = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        radio.send_wheels([WheelCommand(rid, 10.0 * rid, -5.0 * rid) for rid in ADDRESS_OF])
        assert wait_for(lambda: robots.wheels[4] == (40.0, -20.0))
        assert robots.wheels[1] == (10.0, -10.0 / 2)
        statuses = []  # a frame counts as sent before its status comes back: wait for the statuses
        assert wait_for(lambda: statuses.extend(radio.poll().statuses) or len(statuses) >= 4)
        assert sorted(s.robot_id for s in statuses) == [1, 2, 3, 4]
        assert all(s.status is Delivery.SUCCESS for s in statuses)
    finally:
        radio.close()


def test_a_waiting_command_is_replaced_by_a_newer_one(link):
    emulator, robots = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        for k in range(20):  # far faster than frames can go out
            radio.send_wheels([WheelCommand(2, float(k), float(k))])
        assert wait_for(lambda: robots.wheels[2] == (19.0, 19.0))
        assert radio.stats[2].sent < 20
    finally:
        radio.close()


def test_battery_replies_and_pings_come_back(link):
    emulator, robots = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        radio.request_battery(3)
        radio.ping(1)
        readings = []
        assert wait_for(lambda: readings.extend(radio.poll().batteries) or readings)
        assert readings[0].robot_id == 3 and readings[0].volts == pytest.approx(3.93)
        assert wait_for(lambda: radio.stats[1].last_pong_s is not None)
    finally:
        radio.close()


def test_stop_all_sends_every_robot_a_stop(link):
    emulator, robots = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        radio.send_wheels([WheelCommand(rid, 50.0, 50.0) for rid in ADDRESS_OF])
        assert wait_for(lambda: all(w == (50.0, 50.0) for w in robots.wheels.values()))
        radio.stop_all()
        assert wait_for(lambda: all(w == (0.0, 0.0) for w in robots.wheels.values()))
        assert {rid for rid, m in robots.received if isinstance(m, Stop)} == set(ADDRESS_OF)
    finally:
        radio.close()


def test_closing_the_radio_stops_every_robot_first(link):
    emulator, robots = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    radio.send_wheels([WheelCommand(rid, 30.0, 30.0) for rid in ADDRESS_OF])
    assert wait_for(lambda: all(w == (30.0, 30.0) for w in robots.wheels.values()))
    radio.close()
    assert all(w == (0.0, 0.0) for w in robots.wheels.values())  # out before close returned
    assert {rid for rid, m in robots.received if isinstance(m, Stop)} == set(ADDRESS_OF)


def test_lost_frames_are_counted_and_a_silent_robot_is_unreachable(tmp_path):
    robots = Robots()
    emulator = CoordinatorEmulator(tmp_path / "xbee", robots, loss_prob=1.0, delay_s=0.0)
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        for k in range(1, RADIO.unreachable_after + 1):
            radio.send_wheels([WheelCommand(1, 5.0, 5.0)])
            assert wait_for(lambda k=k: radio.stats[1].failed >= k)  # each status before the next send
        assert radio.unreachable() == {1}
        assert all(s.status is Delivery.LOST for s in radio.poll().statuses)
        assert robots.wheels[1] == (0.0, 0.0)  # nothing got through
    finally:
        radio.close()
        emulator.close()


def test_garbage_on_the_line_and_bad_payloads_are_survived(link):
    emulator, robots = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        noise_then_bad_checksum = b"\x00\xff\x7e\x00\x05\x90\x01\x02\x03\x04\xee"
        emulator.inject(noise_then_bad_checksum)
        assert wait_for(lambda: radio.bad_frames == 1)  # counted on the host
        # a robot's reply that is a valid frame but a truncated payload
        emulator.handler = lambda address, payload: b"\x01\x83"
        radio.request_battery(2)
        assert wait_for(lambda: radio.bad_payloads == 1)
        emulator.handler = robots
        radio.send_wheels([WheelCommand(2, 7.0, 7.0)])
        assert wait_for(lambda: robots.wheels[2] == (7.0, 7.0))
    finally:
        radio.close()


def test_an_empty_reply_is_a_bad_payload_and_the_radio_goes_on(link):
    """One robot answering once with a 0-byte payload used to close the whole device."""
    emulator, robots = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        emulator.handler = lambda address, payload: b""
        radio.request_battery(2)
        assert wait_for(lambda: radio.bad_payloads == 1)
        emulator.handler = robots
        radio.send_wheels([WheelCommand(2, 7.0, 7.0)])
        assert wait_for(lambda: robots.wheels[2] == (7.0, 7.0))
        radio.request_battery(3)
        readings: list = []
        assert wait_for(lambda: readings.extend(radio.poll().batteries) or readings)
        assert readings[0].robot_id == 3
    finally:
        radio.close()


def test_an_api_mode_other_than_the_configs_is_refused(tmp_path):
    emulator = CoordinatorEmulator(tmp_path / "xbee", Robots(), escaped=True)
    try:
        with pytest.raises(
            RadioError, match="it runs API mode 'escaped' .*backend.hardware.xbee.api_mode = 'api'"
        ):
            XBeeRadio(str(emulator.link), RADIO, XBEE)
    finally:
        emulator.close()


def test_a_missing_port_is_a_clear_error(tmp_path):
    with pytest.raises(RadioError, match="coordinator on .*nowhere: cannot open it"):
        XBeeRadio(str(tmp_path / "nowhere"), RADIO, XBEE)


def test_a_missing_transmit_status_counts_as_a_failure(tmp_path):
    robots = Robots()
    emulator = CoordinatorEmulator(tmp_path / "xbee", robots, status_loss_prob=1.0, delay_s=0.0)
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator), status_timeout_s=0.1)
    try:
        radio.send_wheels([WheelCommand(3, 9.0, 9.0)])
        assert wait_for(lambda: radio.stats[3].failed == 1)
        assert radio.stats[3].last_status == "no transmit status"
        assert robots.wheels[3] == (9.0, 9.0)  # it did arrive; the host cannot know
    finally:
        radio.close()
        emulator.close()


def test_an_unplugged_coordinator_is_reported_and_nothing_crashes(tmp_path):
    robots = Robots()
    emulator = CoordinatorEmulator(tmp_path / "xbee", robots, delay_s=0.0)
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator), status_timeout_s=0.1)
    try:
        emulator.close()  # the module is gone
        radio.send_wheels([WheelCommand(1, 5.0, 5.0)])
        assert wait_for(lambda: radio.stats[1].failed >= 1)
        statuses = radio.poll().statuses
        assert statuses and statuses[-1].status is Delivery.LOST
        radio.send_wheels([WheelCommand(1, 6.0, 6.0)])  # the sender thread is still alive
        assert wait_for(lambda: radio.stats[1].failed >= 2)
    finally:
        radio.close()


def test_the_emulator_never_takes_over_a_path_it_did_not_make(tmp_path, capsys):
    from arena.cli import main

    regular = tmp_path / "notes.txt"
    regular.write_text("mine")
    with pytest.raises(ValueError, match="exists and is not a link an emulator made"):
        CoordinatorEmulator(regular, Robots())
    assert regular.read_text() == "mine"
    first = CoordinatorEmulator(tmp_path / "xbee", Robots())
    try:
        with pytest.raises(ValueError, match="which is in use"):
            CoordinatorEmulator(tmp_path / "xbee", Robots())
        assert main(["hardware", "emulate", "hardware_smoke", "--link", str(tmp_path / "xbee")]) == 2
        assert "which is in use (another emulator?)" in capsys.readouterr().err
    finally:
        first.close()
    stale = tmp_path / "stale"
    stale.symlink_to("/dev/pts/no-such-terminal")
    second = CoordinatorEmulator(stale, Robots())  # a link of an emulator gone is taken over
    second.close()
    assert not stale.exists() and not stale.is_symlink()


def test_a_coordinator_gone_is_found_at_the_next_send(link):
    emulator, _ = link
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        assert radio.lost() is None
        emulator.close()  # the port hangs up; the next write fails

        def lost_after_a_send() -> bool:
            radio.send_wheels([WheelCommand(1, 10.0, 10.0)])
            return radio.lost() is not None

        assert wait_for(lost_after_a_send)
        assert radio.lost().startswith(f"coordinator on {emulator.link} lost: ")
    finally:
        radio.close()


def test_closing_over_a_lossy_link_resends_each_lost_stop_until_it_is_confirmed(tmp_path):
    robots = Robots()
    emulator = CoordinatorEmulator(tmp_path / "xbee", robots, loss_prob=0.5, delay_s=0.0, seed=4)
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        radio.close()
        assert all(stop.confirmed for stop in radio.stops.values()), radio.stops
        assert set(radio.stops) == set(ADDRESS_OF)
        assert sum(stop.attempts for stop in radio.stops.values()) > len(ADDRESS_OF), "some stops went twice"
        stops_heard = [rid for rid, m in robots.received if isinstance(m, Stop)]
        assert set(stops_heard) == set(ADDRESS_OF)
    finally:
        emulator.close()


def test_a_stop_no_robot_confirms_is_reported_and_close_still_returns(tmp_path, caplog):
    robots = Robots()
    emulator = CoordinatorEmulator(tmp_path / "xbee", robots, loss_prob=1.0, delay_s=0.0)
    radio = XBeeRadio(str(emulator.link), RADIO, radio_for(emulator))
    try:
        radio.close()
        assert not any(stop.confirmed for stop in radio.stops.values())
        assert "their firmware watchdogs stop them" in caplog.text
    finally:
        emulator.close()


def test_a_coordinator_whose_process_dies_stops_the_reader_in_one_line(tmp_path, caplog):
    """A killed emulator's pseudo-terminal reports data and gives none, for ever: the reader
    stops at once, with one line, instead of reading (and logging) again 80,000 times a
    second."""
    import subprocess
    import sys
    from pathlib import Path

    link = tmp_path / "xbee"
    script = (
        "import time\n"
        "from hardware.emulator import CoordinatorEmulator\n"
        "from tests.hardware.test_xbee_radio import Robots\n"
        f"emulator = CoordinatorEmulator({str(link)!r}, Robots(), delay_s=0.0)\n"
        "print('ready', flush=True)\n"
        "time.sleep(600)\n"
    )
    root = Path(__file__).resolve().parents[2]
    process = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, cwd=root)
    try:
        assert process.stdout is not None and process.stdout.readline().strip() == "ready"
        radio = XBeeRadio(str(link), RADIO, XBEE, status_timeout_s=0.1)
        reader = radio.device._packet_listener
        with caplog.at_level("DEBUG"):
            process.kill()
            process.wait()
            assert wait_for(lambda: radio.lost() is not None)
            assert wait_for(lambda: not reader.is_alive())
        assert "the port's device is gone" in str(radio.lost())
        said = [r for r in caplog.records if r.name.startswith(("digi.xbee.reader", "hardware"))]
        assert [r.getMessage() for r in said] == [f"{radio.lost()}; the reader stopped"]
        assert not any(r.exc_info for r in caplog.records)
    finally:
        process.kill()
        radio.close()
