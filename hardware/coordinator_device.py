"""The coordinator's digi-xbee device, with its synchronous requests freed of a lost wake-up.

digi-xbee 1.5 sends a synchronous request (every AT command, local or remote) and
only then takes the lock of the condition its reader's callback notifies when the
response comes. A response read in between (the reader thread took the interpreter
first) notifies nobody, and the caller waits out the whole sync-ops timeout, 4 s,
for a response it already holds, then returns it as if nothing had happened. On
the emulated coordinator one open in three paid those 4 s; on the table the same
race stalls opening the radio and every step of ``arena hardware radio setup``.
The sender here waits only while no response has come, under the lock the
callback takes to hand it over (:meth:`threading.Condition.wait_for`).
"""

from __future__ import annotations

from typing import Any

from digi.xbee.devices import XBeeDevice
from digi.xbee.exception import TimeoutException, XBeeException
from digi.xbee.sender import SyncRequestSender


class WakingRequestSender(SyncRequestSender):
    """digi-xbee's synchronous sender, checking for its response before it waits."""

    def send(self) -> Any:
        if not self._packet.needs_id():
            self._xbee.send_packet(self._packet, sync=False)
            return None
        self._xbee.add_packet_received_callback(self._packet_received_cb)
        try:
            self._xbee.send_packet(self._packet, sync=False)
            with self._lock:
                answered = self._lock.wait_for(
                    lambda: bool(self._response_list), None if self._timeout == -1 else self._timeout
                )
            if not answered:
                raise TimeoutException(message="Response not received in the configured timeout.")
            return self._response_list[0]
        finally:
            self._xbee.del_packet_received_callback(self._packet_received_cb)


class CoordinatorDevice(XBeeDevice):
    """An :class:`XBeeDevice` whose synchronous requests use :class:`WakingRequestSender`
    (remote devices send theirs through their local device, so through this one too)."""

    def _send_packet_sync_and_get_response(self, packet_to_send: Any, timeout: float | None = None) -> Any:
        if not self._packet_listener.is_running():
            raise XBeeException("Packet listener is not running.")
        return WakingRequestSender(self, packet_to_send, self._timeout if timeout is None else timeout).send()
