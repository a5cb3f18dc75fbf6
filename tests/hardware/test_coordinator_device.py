"""The coordinator's synchronous requests return a response that came before they waited."""

from __future__ import annotations

import threading

import pytest
from digi.xbee.exception import TimeoutException
from digi.xbee.models.mode import OperatingMode
from digi.xbee.packets.common import ATCommPacket, ATCommResponsePacket

from hardware.coordinator_device import WakingRequestSender


class AnswersAtOnce:
    """A local device whose response is read (and handed to the callbacks) before
    ``send_packet`` returns: the order digi-xbee's own sender loses."""

    def __init__(self, answer: bool = True) -> None:
        self.answer = answer
        self.callbacks: list = []

    def add_packet_received_callback(self, callback) -> None:
        self.callbacks.append(callback)

    def del_packet_received_callback(self, callback) -> None:
        self.callbacks.remove(callback)

    def send_packet(self, packet, sync=False) -> None:
        if self.answer:
            response = ATCommResponsePacket(
                packet.frame_id, "AP", comm_value=b"\x01", op_mode=OperatingMode.API_MODE
            )
            for callback in list(self.callbacks):
                callback(response)


def test_a_response_read_before_the_wait_is_returned_without_waiting():
    device = AnswersAtOnce()
    sender = WakingRequestSender(device, ATCommPacket(7, "AP"), -1)  # -1: wait for ever
    got: list = []
    thread = threading.Thread(target=lambda: got.append(sender.send()), daemon=True)
    thread.start()
    thread.join(timeout=30)
    assert not thread.is_alive(), "the sender waited for a response it already had"
    assert got[0].frame_id == 7 and bytes(got[0].command_value) == b"\x01"
    assert device.callbacks == []  # its callback removed


def test_no_response_is_a_timeout_and_leaves_no_callback():
    device = AnswersAtOnce(answer=False)
    with pytest.raises(TimeoutException):
        WakingRequestSender(device, ATCommPacket(8, "AP"), 0.01).send()
    assert device.callbacks == []
