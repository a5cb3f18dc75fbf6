#include "robot_link.h"

#include "config.h"

#define COORDINATOR_ADDRESS16 0x0000

void robot_link_init(robot_link_t *link, uint8_t escaped) {
    xbee_parser_init(&link->parser, escaped);
    command_state_init(&link->commands);
    for (uint8_t i = 0; i <= PAYLOAD_LENGTH; i++) {
        link->dropped[i] = 0;
    }
    link->other_frames = 0;
    link->not_coordinator = 0;
    link->brake_now = 0;
}

uint16_t robot_link_feed(robot_link_t *link, uint8_t byte, uint16_t battery_mv, uint8_t *tx) {
    uint16_t length = xbee_parser_feed(&link->parser, byte);
    if (length == 0) {
        return 0;
    }
    xbee_receive_t frame;
    if (!xbee_decode_receive(link->parser.data, length, &frame)) {
        link->other_frames++;
        return 0;
    }
    if (frame.source16 != COORDINATOR_ADDRESS16) {
        link->not_coordinator++;
        return 0;
    }
    host_message_t message;
    payload_status_t status = payload_decode(frame.payload, frame.payload_length, &message);
    if (status != PAYLOAD_OK) {
        link->dropped[status]++;
        return 0;
    }
    uint8_t reply[XBEE_MAX_TX_PAYLOAD];
    uint8_t reply_length;
    switch (message.type) {
    case FW_MSG_WHEELS:
        command_state_apply(&link->commands, &message);
        return 0;
    case FW_MSG_STOP:
        if (command_state_apply(&link->commands, &message)) {
            link->brake_now = 1;
        }
        return 0;
    case FW_MSG_BATTERY_REQUEST:
        reply_length = payload_encode_battery_reply(message.seq, battery_mv, reply);
        break;
    default: /* FW_MSG_PING: payload_decode lets no other type through */
        reply_length = payload_encode_pong(message.seq, reply);
        break;
    }
    return xbee_encode_transmit(reply, reply_length, link->parser.escaped, tx);
}
