"""The fleet step's settings as its kernel reads them: the float settings (``params``) and the
integer ones (``flags``), by index (:meth:`envs.fleet.model.FleetModel.params`)."""

# params: the float settings, by index
P_DT, P_MAX_V, P_MAX_W, P_MAX_RPM, P_RADIUS, P_BASE, P_LAG, P_GRIP, P_DEAD = 0, 1, 2, 3, 4, 5, 6, 7, 8
P_HALF, P_ROUND, P_SLOP, P_WIDTH, P_HEIGHT, P_TOL, P_RAY_RANGE, P_RAY_RADIUS = 9, 10, 11, 12, 13, 14, 15, 16
P_RES, P_OFFSET, P_DISTANCE, P_REACH, P_GAMMA, P_WHEEL_SPEED, P_BARRIER_RADIUS = 17, 18, 19, 20, 21, 22, 23
P_BENT, P_DELAY, P_DIAGONAL, P_FRONT, P_REAR, P_MEET, P_PART, P_LANE_REACH, P_MIN_GAP = (
    24,
    25,
    26,
    27,
    28,
    29,
    30,
    31,
    32,
)
N_PARAMS = 33
# flags: the integer settings, by index
F_WHEELS, F_BARRIERS, F_RULES, F_SUBSTEPS, F_END_ON_CONTACT = 0, 1, 2, 3, 4
N_FLAGS = 5
