"""The poses one tick works on, each part's own view: the loop's and its records' (as measured,
or moved to now), the safety filter's, and the controllers' (moved to the wheels).

``timing.pose_prediction`` chooses the controllers' (:mod:`stack.runtime.prediction`); a filter
that pushes robots aside asks for poses moved to now whatever it says (``on_predicted_poses``).
The commands sent and the radio's statuses come back here: they are what the predictions are
made of.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from stack.config.schema import ArenaConfig
from stack.messages import DeliveryStatus
from stack.runtime.poses import FleetPoses
from stack.runtime.prediction import PosePredictor
from stack.runtime.radio_delays import RadioDelays


class PoseViews:
    def __init__(self, config: ArenaConfig, robot_ids: Sequence[int], *, filter_predicts: bool) -> None:
        self.prediction = config.timing.pose_prediction
        self._filter_predicts = filter_predicts
        self._predictor = None
        if self.prediction != "none" or filter_predicts:
            self._predictor = PosePredictor(len(robot_ids), lag_s=config.robot.motor_time_constant_s)
        radio = config.radio
        self.radio_delays = None
        """How late each robot's commands reach it: the lead of the poses moved to the wheels
        (kept only for them)."""
        if self.prediction == "wheels":
            self.radio_delays = RadioDelays(robot_ids, radio.latency_s + radio.latency_jitter_s / 2)

    def take(self, known: FleetPoses, now_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(the loop's poses, the filter's, the controllers') at ``now_s``. The loop's are
        ``known.poses``, moved to now in place where the config says "now"."""
        poses = filtered = steered = known.poses
        predictor = self._predictor
        if predictor is None:
            return poses, filtered, steered
        if self.prediction == "now" or self._filter_predicts:
            predicted = predictor.predict(known.measured, known.last_seen_s, now_s)
            if self.prediction == "now":
                poses[:] = predicted
            if self._filter_predicts:
                filtered = predicted
        if self.radio_delays is not None:
            predictor.lead_s[:] = self.radio_delays.mean_s
            steered = predictor.predict(known.measured, known.last_seen_s, now_s, to_wheels=True)
        return poses, filtered, steered

    def commanded(self, t_s: float, v: np.ndarray, w: np.ndarray) -> None:
        """The (v, w) the tick sent every robot, as its wheels will drive them."""
        if self._predictor is not None:
            self._predictor.record(t_s, v, w)

    def radio_said(
        self, t_s: float, robot_ids: Sequence[int], seqs: Sequence[int], statuses: Iterable[DeliveryStatus]
    ) -> None:
        """The frames just handed to the radio, and the statuses it reported since the last tick."""
        if self.radio_delays is not None:
            self.radio_delays.sent(t_s, robot_ids, seqs)
            self.radio_delays.delivered(statuses)
