/* The cell's voltage on ADC7 through the divider, against AVCC (the regulated 3.3 V, which
 * holds over the cell's whole 3.6-4.2 V range), averaged over BATTERY_SAMPLES readings
 * taken one per PID tick. */
#ifndef BATTERY_ADC_H
#define BATTERY_ADC_H

#include <stdint.h>

void battery_init(void);
/* Called once per tick: takes the finished conversion and starts the next. */
void battery_sample(void);
/* The latest average [mV]; 0 until the first average is complete. */
uint16_t battery_mv(void);

#endif
