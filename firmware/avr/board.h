/* The pin map of the reference robot (a SparkFun Fio v3, docs/firmware.md): where the
 * DRV8835, the encoders, the battery divider and the XBee are wired. */
#ifndef BOARD_H
#define BOARD_H

#include <avr/io.h>

/* DRV8835 in PHASE/ENABLE mode (MODE tied to VCC): ENABLE is Timer1's PWM, PHASE the
 * direction. The right motor's leads are swapped, so PHASE low drives both forward. */
#define LEFT_ENABLE_DDR DDRB   /* OC1A, PB5, Fio D9 -> AENBL */
#define LEFT_ENABLE_BIT PB5
#define RIGHT_ENABLE_DDR DDRB  /* OC1B, PB6, Fio D10 -> BENBL */
#define RIGHT_ENABLE_BIT PB6
#define LEFT_PHASE_PORT PORTD  /* PD4, Fio D4 -> APHASE */
#define LEFT_PHASE_DDR DDRD
#define LEFT_PHASE_BIT PD4
#define RIGHT_PHASE_PORT PORTC /* PC6, Fio D5 -> BPHASE */
#define RIGHT_PHASE_DDR DDRC
#define RIGHT_PHASE_BIT PC6

/* Quadrature encoders, every edge of both channels counted: the left on INT0 / INT1, the
 * right on INT6 and pin change 4 (its channels swapped, as its motor's leads are). */
#define LEFT_A_PIN PIND        /* PD0, INT0, Fio D3 */
#define LEFT_A_BIT PD0
#define LEFT_B_PIN PIND        /* PD1, INT1, Fio D2 */
#define LEFT_B_BIT PD1
#define RIGHT_A_PIN PINE       /* PE6, INT6, Fio D7 */
#define RIGHT_A_BIT PE6
#define RIGHT_B_PIN PINB       /* PB4, PCINT4, Fio D8 */
#define RIGHT_B_BIT PB4

/* The cell through a divider (FW_BATTERY_UV_PER_COUNT) on ADC7: PF7, Fio A0. */
#define BATTERY_ADC_CHANNEL 7

/* The XBee on USART1 (PD2 RXD1, PD3 TXD1: the Fio's XBee socket). */

#endif
