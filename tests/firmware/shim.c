/* Test-side glue for the firmware's pure C (built with it into one shared library by
 * conftest.py): runs whole byte streams through a robot link and records what it did, so
 * that Python crosses the ctypes boundary once per stream, not once per byte; and lists
 * the generated constants the code was compiled with. */
#include <stdlib.h>

#include "config.h"
#include "robot_link.h"

typedef struct {
    uint32_t at_byte;  /* index of the byte that completed the frame */
    uint8_t kind;      /* 1: WHEELS or STOP applied, 2: an answer sent */
    uint16_t seq;      /* applied: the command's */
    int16_t left_centi_rpm;
    int16_t right_centi_rpm;
    uint32_t tx_offset; /* answer: where its frame starts in tx */
    uint16_t tx_length;
} shim_event_t;

robot_link_t *shim_link_new(uint8_t escaped) {
    robot_link_t *link = malloc(sizeof *link);
    if (link != NULL) {
        robot_link_init(link, escaped);
    }
    return link;
}

void shim_link_free(robot_link_t *link) { free(link); }

/* Feed n bytes; events (at most cap) and the answers' frames (tx, at most tx_cap bytes)
 * are recorded. Returns the number of events, or -1 if a buffer was too small. */
int32_t shim_link_run(robot_link_t *link, const uint8_t *bytes, uint32_t n, uint16_t battery_mv,
                      shim_event_t *events, uint32_t cap, uint8_t *tx, uint32_t tx_cap) {
    uint32_t count = 0;
    uint32_t tx_used = 0;
    uint8_t frame[XBEE_MAX_TX_FRAME];
    for (uint32_t i = 0; i < n; i++) {
        uint16_t applied = link->commands.applied;
        uint16_t length = robot_link_feed(link, bytes[i], battery_mv, frame);
        if (applied == link->commands.applied && length == 0) {
            continue;
        }
        if (count == cap || tx_used + length > tx_cap) {
            return -1;
        }
        shim_event_t *event = &events[count++];
        event->at_byte = i;
        event->seq = link->commands.last_seq;
        event->left_centi_rpm = link->commands.setpoint_centi_rpm[0];
        event->right_centi_rpm = link->commands.setpoint_centi_rpm[1];
        event->tx_offset = 0;
        event->tx_length = 0;
        if (length) {
            event->kind = 2;
            event->tx_offset = tx_used;
            event->tx_length = length;
            for (uint16_t j = 0; j < length; j++) {
                tx[tx_used++] = frame[j];
            }
        } else {
            event->kind = 1;
        }
    }
    return (int32_t)count;
}

command_state_t *shim_link_commands(robot_link_t *link) { return &link->commands; }
xbee_parser_t *shim_link_parser(robot_link_t *link) { return &link->parser; }
uint16_t shim_link_dropped(const robot_link_t *link, uint8_t status) { return link->dropped[status]; }
uint16_t shim_link_other_frames(const robot_link_t *link) { return link->other_frames; }
uint16_t shim_link_not_coordinator(const robot_link_t *link) { return link->not_coordinator; }
uint8_t shim_link_take_brake(robot_link_t *link) {
    uint8_t brake = link->brake_now;
    link->brake_now = 0;
    return brake;
}

/* Parse a stream into its frames: their data back to back in out (at most cap bytes),
 * each one's length in lengths (at most max_frames). Returns the frame count, -1 if full. */
int32_t shim_parse(uint8_t escaped, const uint8_t *bytes, uint32_t n, uint8_t *out, uint32_t cap,
                   uint16_t *lengths, uint32_t max_frames) {
    xbee_parser_t parser;
    xbee_parser_init(&parser, escaped);
    uint32_t frames = 0;
    uint32_t used = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint16_t length = xbee_parser_feed(&parser, bytes[i]);
        if (length == 0) {
            continue;
        }
        if (frames == max_frames || used + length > cap) {
            return -1;
        }
        for (uint16_t j = 0; j < length; j++) {
            out[used++] = parser.data[j];
        }
        lengths[frames++] = length;
    }
    return (int32_t)frames;
}

/* The generated constants the library was compiled with, by name. */
#define CONSTANT(name) {#name, (double)(name)}
typedef struct {
    const char *name;
    double value;
} shim_constant_t;

static const shim_constant_t constants[] = {
    CONSTANT(FW_PROTOCOL_VERSION),   CONSTANT(FW_MSG_WHEELS),
    CONSTANT(FW_MSG_STOP),           CONSTANT(FW_MSG_BATTERY_REQUEST),
    CONSTANT(FW_MSG_BATTERY_REPLY),  CONSTANT(FW_MSG_PING),
    CONSTANT(FW_MSG_PONG),           CONSTANT(FW_MAX_WHEEL_CENTI_RPM),
    CONSTANT(FW_PID_RATE_HZ),        CONSTANT(FW_WATCHDOG_TICKS),
    CONSTANT(FW_XBEE_ESCAPED),       CONSTANT(FW_RPM_PER_COUNT_PER_TICK),
    CONSTANT(FW_PID_KP),             CONSTANT(FW_PID_KI_PER_TICK),
    CONSTANT(FW_PID_KD_PER_TICK),    CONSTANT(FW_PID_INTEGRAL_LIMIT),
    CONSTANT(FW_MOTOR_RATED_RPM),    CONSTANT(FW_MOTOR_RATED_MV),
};

uint32_t shim_constant_count(void) { return sizeof constants / sizeof constants[0]; }
const char *shim_constant_name(uint32_t i) { return constants[i].name; }
double shim_constant_value(uint32_t i) { return constants[i].value; }
