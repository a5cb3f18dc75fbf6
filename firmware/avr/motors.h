/* The DRV8835 in PHASE/ENABLE mode: Timer1's 8-bit fast PWM (31.25 kHz, above hearing) on
 * each ENABLE, a pin for each PHASE. ENABLE low shorts the motor through the low sides:
 * it brakes. */
#ifndef MOTORS_H
#define MOTORS_H

void motors_init(void);
/* Duty -1..1 per wheel, sign = direction (positive drives forward). */
void motors_set(float left, float right);
void motors_brake(void);

#endif
