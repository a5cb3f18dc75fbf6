#include "usart1.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "config.h"

#define RX_SIZE 128 /* powers of two; more than two commands' frames */
#define TX_SIZE 64

static volatile uint8_t rx[RX_SIZE];
static volatile uint8_t rx_head, rx_tail;
static volatile uint8_t tx[TX_SIZE];
static volatile uint8_t tx_head, tx_tail;

void usart1_init(void) {
    UBRR1 = FW_XBEE_UBRR; /* normal speed: 16 samples a bit, the most tolerant */
    UCSR1A = 0;
    UCSR1C = _BV(UCSZ11) | _BV(UCSZ10); /* 8N1 */
    UCSR1B = _BV(RXEN1) | _BV(TXEN1) | _BV(RXCIE1);
}

ISR(USART1_RX_vect) {
    uint8_t byte = UDR1;
    uint8_t next = (uint8_t)((rx_head + 1) & (RX_SIZE - 1));
    if (next == rx_tail) {
        return; /* full: the byte is lost, and the frame's checksum refuses what is left */
    }
    rx[rx_head] = byte;
    rx_head = next;
}

ISR(USART1_UDRE_vect) {
    if (tx_head == tx_tail) {
        UCSR1B &= (uint8_t)~_BV(UDRIE1);
        return;
    }
    UDR1 = tx[tx_tail];
    tx_tail = (uint8_t)((tx_tail + 1) & (TX_SIZE - 1));
}

uint8_t usart1_read(uint8_t *byte) {
    if (rx_head == rx_tail) {
        return 0;
    }
    *byte = rx[rx_tail];
    rx_tail = (uint8_t)((rx_tail + 1) & (RX_SIZE - 1));
    return 1;
}

uint8_t usart1_waiting(void) { return rx_head != rx_tail; }

void usart1_write(const uint8_t *bytes, uint16_t n) {
    for (uint16_t i = 0; i < n; i++) {
        uint8_t next = (uint8_t)((tx_head + 1) & (TX_SIZE - 1));
        while (next == tx_tail) {
        }
        tx[tx_head] = bytes[i];
        tx_head = next;
        UCSR1B |= _BV(UDRIE1);
    }
}
