/* The wheel-speed loop, one per wheel, run at FW_PID_RATE_HZ. The wheel is made to follow
 * a reference: the setpoint through a first-order lag of robot.motor_time_constant_s, the
 * twin's model of the wheel, so that the robot and the twin answer a command alike. The
 * duty is the reference's feedforward from the battery voltage (the motor turns
 * FW_MOTOR_RATED_RPM at full duty and FW_MOTOR_RATED_MV, in proportion to its supply)
 * plus PID on the reference's error, derivative on the measurement; the PID only makes up
 * what the feedforward got wrong, so a step does not wind it up. Anti-windup: the integral
 * stops growing while the output is saturated in its direction, and is bounded by
 * FW_PID_INTEGRAL_LIMIT. A zero setpoint brakes at once and clears the loop.
 * Duty is -1..1, sign = direction. */
#ifndef WHEEL_PID_H
#define WHEEL_PID_H

#include <stdint.h>

typedef struct {
    float reference_rpm; /* what the wheel should turn at now */
    float integral;      /* [duty] */
    float last_rpm;      /* the previous measurement, for the derivative */
    float duty;          /* the last output, -1..1 */
} wheel_pid_t;

void wheel_pid_init(wheel_pid_t *pid);

/* Wheel speed [RPM] from encoder counts over one PID period. */
float wheel_rpm_from_counts(int16_t counts_per_tick);

/* One PID period: the setpoint [centi-RPM], the counts the encoder moved in that period,
 * and the battery [mV]; returns the new duty. */
float wheel_pid_step(wheel_pid_t *pid, int16_t setpoint_centi_rpm, int16_t counts_per_tick,
                     uint16_t battery_mv);

#endif
