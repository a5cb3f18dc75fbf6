/* Timer3 in CTC mode: FW_PID_RATE_HZ ticks for the wheel loop and the watchdog. */
#ifndef TICK_H
#define TICK_H

#include <stdint.h>

void tick_init(void);
/* Ticks that passed since the last call (more than one if the main loop fell behind). */
uint8_t tick_take(void);

/* Whether a tick is waiting (call with interrupts off to sleep on the answer). */
uint8_t tick_waiting(void);

#endif
