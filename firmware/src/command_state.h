/* What the robot was last told to do: the wheel setpoints (clipped to the motors' limit),
 * the sequence window that keeps an older WHEELS or STOP from undoing a newer one, and the
 * watchdog that stops the wheels when the host falls silent. Advanced by the PID tick. */
#ifndef COMMAND_STATE_H
#define COMMAND_STATE_H

#include <stdint.h>

#include "payload.h"

typedef struct {
    int16_t setpoint_centi_rpm[2]; /* left, right */
    uint16_t last_seq;
    uint8_t have_seq;              /* 0 after a reset, and again after the watchdog fired */
    uint16_t silent_ticks;         /* ticks since the last WHEELS or STOP applied */
    uint16_t applied;              /* WHEELS and STOP taken */
    uint16_t stale;                /* WHEELS and STOP older than the last applied, ignored */
    uint16_t watchdog_stops;       /* times the watchdog zeroed a moving setpoint */
} command_state_t;

void command_state_init(command_state_t *state);

/* Whether seq is older than last (modulo 2^16, a window of 32768): such a command is ignored. */
uint8_t seq_is_older(uint16_t seq, uint16_t last);

/* A decoded WHEELS or STOP: returns 1 if applied, 0 if older than the last applied. */
uint8_t command_state_apply(command_state_t *state, const host_message_t *message);

/* One PID period passed: after FW_WATCHDOG_TICKS without a command both setpoints go to
 * zero. Returns 1 on the tick the watchdog fires. */
uint8_t command_state_tick(command_state_t *state);

/* Clip a setpoint to +-FW_MAX_WHEEL_CENTI_RPM. */
int16_t clip_centi_rpm(int16_t centi_rpm);

#endif
