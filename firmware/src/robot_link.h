/* The robot's end of the radio: bytes from the XBee in, commands applied, answers out as
 * 0x10 frames to the coordinator. Only the coordinator (16-bit network address 0, always,
 * in a Zigbee network) is obeyed: another node cannot drive the robot, and a false frame
 * that passed the 8-bit checksum by chance must also carry that address. Everything the firmware does with a byte from the module
 * happens here, so the host runs the same code in the tests. */
#ifndef ROBOT_LINK_H
#define ROBOT_LINK_H

#include <stdint.h>

#include "command_state.h"
#include "payload.h"
#include "xbee_frame.h"

typedef struct {
    xbee_parser_t parser;
    command_state_t commands;
    uint16_t dropped[PAYLOAD_LENGTH + 1]; /* payloads refused, by payload_status_t */
    uint16_t other_frames;                /* frames other than 0x90 (modem status, ...) */
    uint16_t not_coordinator;             /* 0x90s from another node than the coordinator */
    uint8_t brake_now;                    /* set when a STOP was applied: the motors stop now,
                                             not at the next PID tick; the caller clears it */
} robot_link_t;

void robot_link_init(robot_link_t *link, uint8_t escaped);

/* One byte from the module. battery_mv is the latest battery reading. When the byte
 * completes a request that is answered (BATTERY_REQUEST, PING), the answer's frame is
 * written to tx (XBEE_MAX_TX_FRAME bytes) and its length returned; else 0. */
uint16_t robot_link_feed(robot_link_t *link, uint8_t byte, uint16_t battery_mv, uint8_t *tx);

#endif
