#include "payload.h"

#include "config.h"

static uint16_t read_u16(const uint8_t *at) {
    return (uint16_t)(at[0] | (uint16_t)at[1] << 8);
}

static uint8_t write_header(uint8_t type, uint16_t seq, uint8_t *out) {
    out[0] = FW_PROTOCOL_VERSION;
    out[1] = type;
    out[2] = (uint8_t)seq;
    out[3] = (uint8_t)(seq >> 8);
    return PAYLOAD_HEADER_BYTES;
}

payload_status_t payload_decode(const uint8_t *payload, uint8_t length, host_message_t *out) {
    if (length < PAYLOAD_HEADER_BYTES) {
        return PAYLOAD_SHORT;
    }
    if (payload[0] != FW_PROTOCOL_VERSION) {
        return PAYLOAD_VERSION;
    }
    uint8_t type = payload[1];
    uint8_t expected;
    switch (type) {
    case FW_MSG_WHEELS:
        expected = PAYLOAD_WHEELS_BYTES;
        break;
    case FW_MSG_STOP:
    case FW_MSG_BATTERY_REQUEST:
    case FW_MSG_PING:
        expected = PAYLOAD_HEADER_BYTES;
        break;
    default:
        return PAYLOAD_TYPE;
    }
    if (length != expected) {
        return PAYLOAD_LENGTH;
    }
    out->type = type;
    out->seq = read_u16(payload + 2);
    if (type == FW_MSG_WHEELS) {
        out->left_centi_rpm = (int16_t)read_u16(payload + 4);
        out->right_centi_rpm = (int16_t)read_u16(payload + 6);
    } else {
        out->left_centi_rpm = 0;
        out->right_centi_rpm = 0;
    }
    return PAYLOAD_OK;
}

uint8_t payload_encode_battery_reply(uint16_t seq, uint16_t millivolts, uint8_t *out) {
    uint8_t at = write_header(FW_MSG_BATTERY_REPLY, seq, out);
    out[at++] = (uint8_t)millivolts;
    out[at++] = (uint8_t)(millivolts >> 8);
    return at;
}

uint8_t payload_encode_pong(uint16_t seq, uint8_t *out) {
    return write_header(FW_MSG_PONG, seq, out);
}
