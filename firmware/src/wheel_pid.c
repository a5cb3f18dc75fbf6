#include "wheel_pid.h"

#include "config.h"

/* A reading below this is no battery read yet (or a broken divider) [mV]. */
#define UNREAD_BATTERY_MV 2000

void wheel_pid_init(wheel_pid_t *pid) {
    pid->reference_rpm = 0.0f;
    pid->integral = 0.0f;
    pid->last_rpm = 0.0f;
    pid->duty = 0.0f;
}

float wheel_rpm_from_counts(int16_t counts_per_tick) {
    return (float)counts_per_tick * FW_RPM_PER_COUNT_PER_TICK;
}

static float clamp(float value, float limit) {
    if (value > limit) {
        return limit;
    }
    if (value < -limit) {
        return -limit;
    }
    return value;
}

float wheel_pid_step(wheel_pid_t *pid, int16_t setpoint_centi_rpm, int16_t counts_per_tick,
                     uint16_t battery_mv) {
    float rpm = wheel_rpm_from_counts(counts_per_tick);
    float derivative = rpm - pid->last_rpm;
    pid->last_rpm = rpm;
    if (setpoint_centi_rpm == 0) {
        pid->reference_rpm = 0.0f;
        pid->integral = 0.0f;
        pid->duty = 0.0f;
        return 0.0f;
    }
    float setpoint = (float)setpoint_centi_rpm * 0.01f;
    pid->reference_rpm += (setpoint - pid->reference_rpm) * FW_REFERENCE_ALPHA;
    float reference = pid->reference_rpm;
    /* RPM at full duty on this battery; an unread battery counts as the rated supply */
    float supply_mv = battery_mv >= UNREAD_BATTERY_MV ? (float)battery_mv : (float)FW_MOTOR_RATED_MV;
    float feedforward = reference * (float)FW_MOTOR_RATED_MV / (FW_MOTOR_RATED_RPM * supply_mv);
    float error = reference - rpm;
    float proportional = FW_PID_KP * error - FW_PID_KD_PER_TICK * derivative;
    float step = FW_PID_KI_PER_TICK * error;
    float before = feedforward + proportional + pid->integral;
    if (!((before >= 1.0f && step > 0.0f) || (before <= -1.0f && step < 0.0f))) {
        pid->integral = clamp(pid->integral + step, FW_PID_INTEGRAL_LIMIT);
    }
    pid->duty = clamp(feedforward + proportional + pid->integral, 1.0f);
    return pid->duty;
}
