#include "battery_adc.h"

#include <avr/io.h>

#include "board.h"
#include "config.h"

#define BATTERY_SAMPLES 16

static uint16_t sum;
static uint8_t samples;
static uint16_t millivolts;

void battery_init(void) {
    ADMUX = _BV(REFS0) | BATTERY_ADC_CHANNEL;      /* AVCC reference, ADC7 */
    ADCSRA = _BV(ADEN) | _BV(ADPS2) | _BV(ADPS1); /* 8 MHz / 64 = 125 kHz */
    DIDR0 = _BV(BATTERY_ADC_CHANNEL);              /* no digital input buffer on the pin */
    ADCSRA |= _BV(ADSC);
}

void battery_sample(void) {
    if (ADCSRA & _BV(ADSC)) {
        return; /* not done yet (cannot happen at the loop's rate: a conversion is 0.1 ms) */
    }
    sum = (uint16_t)(sum + ADC);
    if (++samples == BATTERY_SAMPLES) {
        millivolts = (uint16_t)((uint32_t)sum * FW_BATTERY_UV_PER_COUNT / (1000UL * BATTERY_SAMPLES));
        sum = 0;
        samples = 0;
    }
    ADCSRA |= _BV(ADSC);
}

uint16_t battery_mv(void) { return millivolts; }
