#include "command_state.h"

#include "config.h"

void command_state_init(command_state_t *state) {
    state->setpoint_centi_rpm[0] = 0;
    state->setpoint_centi_rpm[1] = 0;
    state->last_seq = 0;
    state->have_seq = 0;
    state->silent_ticks = 0;
    state->applied = 0;
    state->stale = 0;
    state->watchdog_stops = 0;
}

uint8_t seq_is_older(uint16_t seq, uint16_t last) {
    uint16_t behind = (uint16_t)(last - seq);
    return behind != 0 && behind < 32768u;
}

int16_t clip_centi_rpm(int16_t centi_rpm) {
    if (centi_rpm > FW_MAX_WHEEL_CENTI_RPM) {
        return FW_MAX_WHEEL_CENTI_RPM;
    }
    if (centi_rpm < -FW_MAX_WHEEL_CENTI_RPM) {
        return -FW_MAX_WHEEL_CENTI_RPM;
    }
    return centi_rpm;
}

uint8_t command_state_apply(command_state_t *state, const host_message_t *message) {
    if (state->have_seq && seq_is_older(message->seq, state->last_seq)) {
        state->stale++;
        return 0;
    }
    state->last_seq = message->seq;
    state->have_seq = 1;
    state->silent_ticks = 0;
    state->applied++;
    if (message->type == FW_MSG_WHEELS) {
        state->setpoint_centi_rpm[0] = clip_centi_rpm(message->left_centi_rpm);
        state->setpoint_centi_rpm[1] = clip_centi_rpm(message->right_centi_rpm);
    } else {
        state->setpoint_centi_rpm[0] = 0;
        state->setpoint_centi_rpm[1] = 0;
    }
    return 1;
}

uint8_t command_state_tick(command_state_t *state) {
    if (state->silent_ticks >= FW_WATCHDOG_TICKS) {
        return 0; /* fired already; nothing new */
    }
    state->silent_ticks++;
    if (state->silent_ticks < FW_WATCHDOG_TICKS) {
        return 0;
    }
    if (state->setpoint_centi_rpm[0] != 0 || state->setpoint_centi_rpm[1] != 0) {
        state->watchdog_stops++;
    }
    state->setpoint_centi_rpm[0] = 0;
    state->setpoint_centi_rpm[1] = 0;
    /* A host that restarts numbers its commands afresh: after a silence as long as the
     * watchdog, the next command is taken whatever its number. */
    state->have_seq = 0;
    return 1;
}
