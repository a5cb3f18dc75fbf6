/* The reference robot's firmware: the radio's commands into wheel setpoints, the PID loop
 * at FW_PID_RATE_HZ, answers to the host. Everything but the registers is in ../src. */
#include <avr/interrupt.h>
#include <avr/io.h>
#include <avr/power.h>
#include <avr/sleep.h>
#include <avr/wdt.h>

#include "battery_adc.h"
#include "command_state.h"
#include "config.h"
#include "encoders.h"
#include "motors.h"
#include "robot_link.h"
#include "tick.h"
#include "usart1.h"
#include "wheel_pid.h"

/* The chip's own watchdog resets a hung program; its pins then float and the DRV8835's
 * pull-downs let the motors coast. Off before main, so a reset it caused cannot repeat. */
void disable_watchdog_early(void) __attribute__((naked, used, section(".init3")));
void disable_watchdog_early(void) {
    MCUSR = 0;
    wdt_disable();
}

static robot_link_t link;
static wheel_pid_t pids[2];

static void control_tick(void) {
    command_state_tick(&link.commands);
    int16_t counts[2];
    encoders_take(counts);
    uint16_t battery = battery_mv();
    float left = wheel_pid_step(&pids[0], link.commands.setpoint_centi_rpm[0], counts[0], battery);
    float right = wheel_pid_step(&pids[1], link.commands.setpoint_centi_rpm[1], counts[1], battery);
    motors_set(left, right);
    battery_sample();
}

int main(void) {
    clock_prescale_set(clock_div_1);
    USBCON = 0; /* the bootloader's USB is not used: the robot talks by radio only */
    robot_link_init(&link, FW_XBEE_ESCAPED);
    wheel_pid_init(&pids[0]);
    wheel_pid_init(&pids[1]);
    motors_init();
    encoders_init();
    battery_init();
    usart1_init();
    tick_init();
    set_sleep_mode(SLEEP_MODE_IDLE);
    wdt_enable(WDTO_60MS);
    sei();
    uint8_t frame[XBEE_MAX_TX_FRAME];
    for (;;) {
        wdt_reset();
        uint8_t byte;
        /* a byte a pass: a flood of frames cannot hold up the wheel loop or the watchdog */
        if (usart1_read(&byte)) {
            uint16_t length = robot_link_feed(&link, byte, battery_mv(), frame);
            if (length) {
                usart1_write(frame, length);
            }
            if (link.brake_now) {
                link.brake_now = 0;
                motors_brake();
                wheel_pid_init(&pids[0]);
                wheel_pid_init(&pids[1]);
            }
        }
        for (uint8_t n = tick_take(); n; n--) {
            control_tick();
        }
        /* idle until an interrupt (a byte, a tick, an encoder edge); sei's next instruction
         * runs before any interrupt, so none slips in between the check and the sleep */
        cli();
        if (!usart1_waiting() && !tick_waiting()) {
            sleep_enable();
            sei();
            sleep_cpu();
            sleep_disable();
        }
        sei();
    }
}
