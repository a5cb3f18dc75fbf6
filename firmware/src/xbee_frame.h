/* XBee API frames on the module's serial side: a streaming parser of incoming frames
 * (start byte 0x7E, 16-bit length, frame data, checksum; escaped mode AP=2 too), the
 * decode of a 0x90 Receive Packet, and the encode of a 0x10 Transmit Request to the
 * coordinator. Pure C: no AVR headers, so the host compiles it for the tests. */
#ifndef XBEE_FRAME_H
#define XBEE_FRAME_H

#include <stdint.h>

#define XBEE_START 0x7E
#define XBEE_ESCAPE 0x7D
#define XBEE_XON 0x11
#define XBEE_XOFF 0x13
#define XBEE_ESCAPE_XOR 0x20

#define XBEE_RECEIVE_PACKET 0x90
#define XBEE_TRANSMIT_REQUEST 0x10

/* Frame data kept (API id + body). A 0x90 with the protocol's longest payload is 20
 * bytes; longer frames are read to their end and dropped. */
#define XBEE_MAX_FRAME_DATA 48
/* No frame from the module is longer (a 0x91 with the largest fragmented payload is 273
 * bytes): a longer length is a false start (a 0x7E inside data, after an error in API
 * mode), and the parser looks for the next start byte at once instead of reading it. */
#define XBEE_MAX_LINE_FRAME 300
/* 0x10 header (14 bytes) + payload; the longest reply is 6 bytes. */
#define XBEE_MAX_TX_PAYLOAD 16
/* Start, length, data and checksum, every byte but the start possibly escaped. */
#define XBEE_MAX_TX_FRAME (1 + 2 * (2 + 14 + XBEE_MAX_TX_PAYLOAD + 1))

typedef struct {
    uint8_t escaped;     /* the module's AP=2: 0x7D escapes, a bare 0x7E always starts a frame */
    uint8_t state;
    uint8_t unescape_next;
    uint16_t length;     /* frame data bytes announced */
    uint16_t received;   /* frame data bytes read so far */
    uint8_t sum;         /* of the frame data read so far */
    uint8_t data[XBEE_MAX_FRAME_DATA];
    /* counts, for a debugging host */
    uint16_t bad_checksum;
    uint16_t too_long;
    uint16_t broken;     /* cut short by a start byte (escaped mode), or a false start */
} xbee_parser_t;

void xbee_parser_init(xbee_parser_t *parser, uint8_t escaped);

/* One byte from the module. Returns the length of a complete frame whose checksum holds
 * (its frame data, API id first, are in parser->data until the next call), else 0. */
uint16_t xbee_parser_feed(xbee_parser_t *parser, uint8_t byte);

typedef struct {
    uint8_t source64[8];
    uint16_t source16;
    uint8_t options;
    const uint8_t *payload;
    uint8_t payload_length;
} xbee_receive_t;

/* A 0x90 Receive Packet's fields; returns 0 (and leaves out alone) for any other frame
 * or one too short for the 0x90 header. */
uint8_t xbee_decode_receive(const uint8_t *frame, uint16_t length, xbee_receive_t *out);

/* A 0x10 Transmit Request of payload to the coordinator (64-bit address 0, 16-bit 0xFFFE,
 * radius 0, options 0) with frame id 0 (no transmit status back), escaped when asked.
 * Writes at most XBEE_MAX_TX_FRAME bytes; returns their count, 0 if payload_length is
 * more than XBEE_MAX_TX_PAYLOAD. */
uint16_t xbee_encode_transmit(const uint8_t *payload, uint8_t payload_length, uint8_t escaped,
                              uint8_t *out);

#endif
