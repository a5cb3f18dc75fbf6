#include "xbee_frame.h"

enum { WAIT_START, LENGTH_HIGH, LENGTH_LOW, DATA, CHECKSUM };

void xbee_parser_init(xbee_parser_t *parser, uint8_t escaped) {
    uint8_t *bytes = (uint8_t *)parser;
    for (uint16_t i = 0; i < sizeof *parser; i++) {
        bytes[i] = 0;
    }
    parser->escaped = escaped ? 1 : 0;
    parser->state = WAIT_START;
}

static uint8_t needs_escape(uint8_t byte) {
    return byte == XBEE_START || byte == XBEE_ESCAPE || byte == XBEE_XON || byte == XBEE_XOFF;
}

uint16_t xbee_parser_feed(xbee_parser_t *parser, uint8_t byte) {
    if (parser->escaped) {
        if (byte == XBEE_START) {
            /* In escaped mode a bare start byte is never data: whatever was being read is
             * cut short, and a new frame begins. */
            if (parser->state != WAIT_START) {
                parser->broken++;
            }
            parser->state = LENGTH_HIGH;
            parser->unescape_next = 0;
            return 0;
        }
        if (parser->state == WAIT_START) {
            return 0;
        }
        if (byte == XBEE_ESCAPE && !parser->unescape_next) {
            parser->unescape_next = 1;
            return 0;
        }
        if (parser->unescape_next) {
            byte ^= XBEE_ESCAPE_XOR;
            parser->unescape_next = 0;
        }
    }
    switch (parser->state) {
    case WAIT_START:
        if (byte == XBEE_START) {
            parser->state = LENGTH_HIGH;
        }
        return 0;
    case LENGTH_HIGH:
        parser->length = (uint16_t)byte << 8;
        parser->state = LENGTH_LOW;
        return 0;
    case LENGTH_LOW:
        parser->length |= byte;
        parser->received = 0;
        parser->sum = 0;
        if (parser->length == 0 || parser->length > XBEE_MAX_LINE_FRAME) {
            parser->broken++; /* no API id, or longer than any frame: a false start */
            parser->state = WAIT_START;
        } else {
            parser->state = DATA;
        }
        return 0;
    case DATA:
        if (parser->received < XBEE_MAX_FRAME_DATA) {
            parser->data[parser->received] = byte;
        }
        parser->received++;
        parser->sum = (uint8_t)(parser->sum + byte);
        if (parser->received == parser->length) {
            parser->state = CHECKSUM;
        }
        return 0;
    default: /* CHECKSUM */
        parser->state = WAIT_START;
        if ((uint8_t)(parser->sum + byte) != 0xFF) {
            parser->bad_checksum++;
            return 0;
        }
        if (parser->length > XBEE_MAX_FRAME_DATA) {
            parser->too_long++;
            return 0;
        }
        return parser->length;
    }
}

uint8_t xbee_decode_receive(const uint8_t *frame, uint16_t length, xbee_receive_t *out) {
    /* id, 64-bit source, 16-bit source, options, then the payload */
    if (length < 12 || frame[0] != XBEE_RECEIVE_PACKET) {
        return 0;
    }
    for (uint8_t i = 0; i < 8; i++) {
        out->source64[i] = frame[1 + i];
    }
    out->source16 = (uint16_t)((uint16_t)frame[9] << 8 | frame[10]);
    out->options = frame[11];
    out->payload = frame + 12;
    out->payload_length = (uint8_t)(length - 12);
    return 1;
}

static uint16_t put(uint8_t *out, uint16_t at, uint8_t byte, uint8_t escaped) {
    if (escaped && needs_escape(byte)) {
        out[at++] = XBEE_ESCAPE;
        byte ^= XBEE_ESCAPE_XOR;
    }
    out[at++] = byte;
    return at;
}

uint16_t xbee_encode_transmit(const uint8_t *payload, uint8_t payload_length, uint8_t escaped,
                              uint8_t *out) {
    if (payload_length > XBEE_MAX_TX_PAYLOAD) {
        return 0;
    }
    uint8_t header[14] = {
        XBEE_TRANSMIT_REQUEST, 0x00,                    /* API id, frame id 0 */
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, /* 64-bit: the coordinator */
        0xFF, 0xFE,                                     /* 16-bit: unknown */
        0x00, 0x00,                                     /* broadcast radius, options */
    };
    uint16_t length = (uint16_t)(sizeof header + payload_length);
    uint8_t sum = 0;
    uint16_t at = 0;
    out[at++] = XBEE_START;
    at = put(out, at, (uint8_t)(length >> 8), escaped);
    at = put(out, at, (uint8_t)length, escaped);
    for (uint8_t i = 0; i < sizeof header; i++) {
        sum = (uint8_t)(sum + header[i]);
        at = put(out, at, header[i], escaped);
    }
    for (uint8_t i = 0; i < payload_length; i++) {
        sum = (uint8_t)(sum + payload[i]);
        at = put(out, at, payload[i], escaped);
    }
    return put(out, at, (uint8_t)(0xFF - sum), escaped);
}
