/* Both wheels' quadrature encoders, every edge of both channels counted by interrupts
 * (four counts per encoder cycle), forward positive. */
#ifndef ENCODERS_H
#define ENCODERS_H

#include <stdint.h>

void encoders_init(void);
/* Counts of each wheel since the last call (left, right). */
void encoders_take(int16_t counts[2]);

#endif
