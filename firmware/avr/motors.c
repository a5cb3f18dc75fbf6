#include "motors.h"

#include <avr/io.h>
#include <stdint.h>

#include "board.h"

void motors_init(void) {
    LEFT_PHASE_DDR |= _BV(LEFT_PHASE_BIT);
    RIGHT_PHASE_DDR |= _BV(RIGHT_PHASE_BIT);
    LEFT_ENABLE_DDR |= _BV(LEFT_ENABLE_BIT);
    RIGHT_ENABLE_DDR |= _BV(RIGHT_ENABLE_BIT);
    OCR1A = 0;
    OCR1B = 0;
    /* fast PWM, 8 bits (WGM 5), non-inverting on OC1A and OC1B, no prescaler */
    TCCR1A = _BV(COM1A1) | _BV(COM1B1) | _BV(WGM10);
    TCCR1B = _BV(WGM12) | _BV(CS10);
}

static uint8_t duty_to_compare(float duty) {
    float magnitude = duty < 0.0f ? -duty : duty;
    if (magnitude >= 1.0f) {
        return 255;
    }
    return (uint8_t)(magnitude * 255.0f + 0.5f);
}

void motors_set(float left, float right) {
    if (left < 0.0f) {
        LEFT_PHASE_PORT |= _BV(LEFT_PHASE_BIT);
    } else {
        LEFT_PHASE_PORT &= (uint8_t)~_BV(LEFT_PHASE_BIT);
    }
    if (right < 0.0f) {
        RIGHT_PHASE_PORT |= _BV(RIGHT_PHASE_BIT);
    } else {
        RIGHT_PHASE_PORT &= (uint8_t)~_BV(RIGHT_PHASE_BIT);
    }
    OCR1A = duty_to_compare(left);
    OCR1B = duty_to_compare(right);
}

void motors_brake(void) {
    OCR1A = 0;
    OCR1B = 0;
}
