/* USART1 to the XBee at FW_XBEE_BAUD, 8N1: received bytes land in a ring buffer from the
 * receive interrupt, sent bytes leave from another one by the data-register-empty one. */
#ifndef USART1_H
#define USART1_H

#include <stdint.h>

void usart1_init(void);
/* Returns 1 and the oldest received byte, or 0 when none is waiting. */
uint8_t usart1_read(uint8_t *byte);
/* Whether a received byte is waiting (call with interrupts off to sleep on the answer). */
uint8_t usart1_waiting(void);
/* Queues n bytes; waits while the send buffer is full. */
void usart1_write(const uint8_t *bytes, uint16_t n);

#endif
