/* The robot payload protocol (docs/protocol.md): decode what the host sends, encode what
 * the robot answers. The version and message types come from the generated config.h
 * (hardware/protocol.py is their source). */
#ifndef PAYLOAD_H
#define PAYLOAD_H

#include <stdint.h>

typedef enum {
    PAYLOAD_OK = 0,
    PAYLOAD_SHORT,   /* shorter than the 4-byte header */
    PAYLOAD_VERSION, /* another protocol version */
    PAYLOAD_TYPE,    /* a type the robot does not take (unknown, or robot -> host) */
    PAYLOAD_LENGTH,  /* the wrong length for its type */
} payload_status_t;

typedef struct {
    uint8_t type;
    uint16_t seq;
    int16_t left_centi_rpm;  /* WHEELS only */
    int16_t right_centi_rpm; /* WHEELS only */
} host_message_t;

payload_status_t payload_decode(const uint8_t *payload, uint8_t length, host_message_t *out);

#define PAYLOAD_HEADER_BYTES 4
#define PAYLOAD_WHEELS_BYTES 8
#define PAYLOAD_BATTERY_REPLY_BYTES 6

/* Each writes the reply into out and returns its length. */
uint8_t payload_encode_battery_reply(uint16_t seq, uint16_t millivolts, uint8_t *out);
uint8_t payload_encode_pong(uint16_t seq, uint8_t *out);

#endif
