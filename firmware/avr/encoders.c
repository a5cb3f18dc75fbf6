#include "encoders.h"

#include <avr/interrupt.h>
#include <avr/io.h>

#include "board.h"

/* Gray-code step from the previous (A, B) state to the new one: +1, -1, or 0 (no change,
 * or both channels changed at once: an edge missed, its direction unknown).
 * Index: previous << 2 | new. */
static const int8_t STEP[16] = {0, -1, 1, 0, 1, 0, 0, -1, -1, 0, 0, 1, 0, 1, -1, 0};

static volatile int16_t counts_left, counts_right;
static volatile uint8_t state_left, state_right;

static uint8_t read_left(void) {
    return (uint8_t)(((LEFT_A_PIN >> LEFT_A_BIT) & 1) << 1 | ((LEFT_B_PIN >> LEFT_B_BIT) & 1));
}

static uint8_t read_right(void) {
    return (uint8_t)(((RIGHT_A_PIN >> RIGHT_A_BIT) & 1) << 1 | ((RIGHT_B_PIN >> RIGHT_B_BIT) & 1));
}

void encoders_init(void) {
    /* plain inputs (reset state): the encoder boards drive their outputs */
    state_left = read_left();
    state_right = read_right();
    EICRA = _BV(ISC00) | _BV(ISC10); /* INT0, INT1: any edge */
    EICRB = _BV(ISC60);              /* INT6: any edge */
    EIMSK = _BV(INT0) | _BV(INT1) | _BV(INT6);
    PCMSK0 = _BV(PCINT4);
    PCICR = _BV(PCIE0);
}

static void step_left(void) {
    uint8_t now = read_left();
    counts_left = (int16_t)(counts_left + STEP[state_left << 2 | now]);
    state_left = now;
}

static void step_right(void) {
    uint8_t now = read_right();
    counts_right = (int16_t)(counts_right + STEP[state_right << 2 | now]);
    state_right = now;
}

ISR(INT0_vect) { step_left(); }
ISR(INT1_vect, ISR_ALIASOF(INT0_vect));
ISR(INT6_vect) { step_right(); }
ISR(PCINT0_vect, ISR_ALIASOF(INT6_vect));

void encoders_take(int16_t counts[2]) {
    uint8_t sreg = SREG;
    cli();
    counts[0] = counts_left;
    counts[1] = counts_right;
    counts_left = 0;
    counts_right = 0;
    SREG = sreg;
}
