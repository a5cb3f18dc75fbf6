"""Each robot's time from a wheel command's sending to its delivery, as the radio's delivery
statuses tell it.

The coordinator sends one robot's frame after another, and a frame still waiting for the air
takes the robot's newer wish: what reaches a robot is as old as the wait of the frame it went
in. A model from the robots' places in the round guesses wrong once a round takes longer than
a tick (on the twin, 16 robots' commands arrived 18-28 ms after they were sent, where their
places in a 160-ms round said up to 155 ms); the statuses measure it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from stack.messages import Delivery, DeliveryStatus

SMOOTHING = 0.1
"""Weight of each new delivery in a robot's running mean (about the last ten)."""
FORGET_S = 1.0
"""A command with no status after this long is forgotten (its frame was superseded) [s]."""


class RadioDelays:
    def __init__(self, robot_ids: Sequence[int], initial_s: float) -> None:
        self._index = {rid: k for k, rid in enumerate(robot_ids)}
        self.mean_s = np.full(len(robot_ids), float(initial_s))
        """(N,) each robot's running mean from sending to delivery [s]."""
        self._sent: dict[int, tuple[int, float]] = {}
        """seq -> (robot's index, when its newest command was sent), oldest first."""

    def sent(self, t_s: float, robot_ids: Sequence[int], seqs: Sequence[int]) -> None:
        """The commands just sent; a seq given again carries a newer command for the frame."""
        for rid, seq in zip(robot_ids, seqs, strict=True):
            self._sent.pop(seq, None)
            self._sent[seq] = (self._index[rid], t_s)
        oldest = t_s - FORGET_S
        while self._sent:
            seq, (_, sent_s) = next(iter(self._sent.items()))
            if sent_s >= oldest:
                break
            del self._sent[seq]

    def delivered(self, statuses: Iterable[DeliveryStatus]) -> None:
        """The radio's statuses since the last call: each delivered frame's delay joins its
        robot's mean (a lost frame tells nothing of the delay)."""
        for status in statuses:
            item = self._sent.pop(status.seq, None)
            if item is None or status.status is not Delivery.SUCCESS:
                continue
            k, sent_s = item
            delay = max(status.t_s - sent_s, 0.0)
            self.mean_s[k] += SMOOTHING * (delay - self.mean_s[k])
