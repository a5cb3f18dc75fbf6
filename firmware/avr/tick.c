#include "tick.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "config.h"

static volatile uint8_t pending;

void tick_init(void) {
    OCR3A = FW_TICK_TIMER_TOP;
    TCCR3A = 0;
    TCCR3B = _BV(WGM32) | _BV(CS31); /* CTC on OCR3A, clock / 8 */
    TIMSK3 = _BV(OCIE3A);
}

ISR(TIMER3_COMPA_vect) {
    if (pending < 255) {
        pending++;
    }
}

uint8_t tick_take(void) {
    uint8_t sreg = SREG;
    cli();
    uint8_t n = pending;
    pending = 0;
    SREG = sreg;
    return n;
}

uint8_t tick_waiting(void) { return pending != 0; }
