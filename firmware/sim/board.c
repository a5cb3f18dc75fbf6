/* The reference robot's board around the firmware, in simavr: the ATmega32U4 runs robot.elf;
 * its USART1 is the XBee's serial line; the DRV8835's ENABLE (Timer1's compare registers)
 * and PHASE pins drive two DC motors (first order: the rated RPM at the rated voltage and
 * full duty, in proportion to the battery); each motor's shaft angle feeds quadrature edges
 * back to the encoder pins; the battery's voltage, through the divider, is on ADC7.
 *
 * Simulated time is paced by the caller, over stdin/stdout, in messages of
 * [kind: 1 byte][length: 2 bytes, little-endian][body]:
 *   in  'U' bytes      bytes the XBee hands the MCU (delivered at the UART's baud)
 *   in  'B' f64 volts  the battery's voltage from now on
 *   in  'R' f64 s      run this long, then answer 'S'
 *   out 'U' bytes      bytes the MCU sent the XBee (during a run)
 *   out 'S' state      after a run: time [s], cycles (u64), then per wheel: speed [RPM],
 *                      angle [turns], duty (-1..1) (f64 each)
 * The process ends on end of input.
 *
 * Usage: board ELF COUNTS_PER_WHEEL_REV RATED_RPM RATED_V TIME_CONSTANT_S DIVIDER AVCC_V */
#include <simavr/avr_adc.h>
#include <simavr/avr_extint.h>
#include <simavr/avr_ioport.h>
#include <simavr/avr_uart.h>
#include <simavr/sim_avr.h>
#include <simavr/sim_elf.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ATmega32U4 data addresses (datasheet, register summary) */
#define OCR1AL 0x88
#define OCR1BL 0x8A
#define TCCR1A 0x80
#define PORTC 0x28
#define PORTD 0x2B
#define COM1A1 7
#define COM1B1 5

#define MODEL_STEP_S 25e-6 /* the motors and encoders are stepped this often */

typedef struct {
    char port; /* 'B', 'D', 'E' */
    uint8_t bit;
} pin_t;

typedef struct {
    double rpm;
    double angle_counts;
    long edge_count; /* whole counts emitted as edges so far */
    double duty;
    pin_t a, b;
} wheel_t;

typedef struct {
    avr_t *avr;
    wheel_t wheels[2];
    double counts_per_rev, rated_rpm, rated_v, time_constant_s, divider;
    double battery_v;
    avr_irq_t *uart_in, *adc;
    uint8_t pending[1 << 16];
    size_t pending_head, pending_tail;
    int uart_ready; /* the UART's input fifo has room */
    uint8_t out[4096];
    size_t out_length;
} board_t;

static board_t board;

static void fail(const char *what) {
    fprintf(stderr, "board: %s\n", what);
    exit(2);
}

static void read_exact(void *to, size_t n) {
    uint8_t *p = to;
    while (n) {
        ssize_t got = read(0, p, n);
        if (got <= 0) {
            exit(0); /* the host closed the line */
        }
        p += got;
        n -= (size_t)got;
    }
}

static void write_exact(const void *from, size_t n) {
    const uint8_t *p = from;
    while (n) {
        ssize_t put = write(1, p, n);
        if (put <= 0) {
            exit(0);
        }
        p += put;
        n -= (size_t)put;
    }
}

static void send(uint8_t kind, const void *body, uint16_t length) {
    uint8_t head[3] = {kind, (uint8_t)length, (uint8_t)(length >> 8)};
    write_exact(head, sizeof head);
    write_exact(body, length);
}

static void flush_uart_out(void) {
    if (board.out_length) {
        send('U', board.out, (uint16_t)board.out_length);
        board.out_length = 0;
    }
}

static void on_uart_out(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)param;
    board.out[board.out_length++] = (uint8_t)value;
    if (board.out_length == sizeof board.out) {
        flush_uart_out();
    }
}

static void on_xon(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)value;
    (void)param;
    board.uart_ready = 1;
}

static void on_xoff(struct avr_irq_t *irq, uint32_t value, void *param) {
    (void)irq;
    (void)value;
    (void)param;
    board.uart_ready = 0;
}

static void feed_uart(void) {
    while (board.uart_ready && board.pending_head != board.pending_tail) {
        uint8_t byte = board.pending[board.pending_tail];
        board.pending_tail = (board.pending_tail + 1) % sizeof board.pending;
        avr_raise_irq(board.uart_in, byte);
    }
}

static void no_sleep(avr_t *avr, avr_cycle_count_t how_long) {
    (void)avr;
    (void)how_long; /* simulated time only: never wait on the wall clock */
}

static void drive(pin_t pin, uint8_t level) {
    avr_raise_irq(avr_io_getirq(board.avr, AVR_IOCTL_IOPORT_GETIRQ(pin.port), pin.bit), level);
}

/* Quadrature state for a count: A leads B when the wheel turns forward. */
static void set_encoder(wheel_t *wheel, long count) {
    static const uint8_t A[4] = {0, 1, 1, 0};
    static const uint8_t B[4] = {0, 0, 1, 1};
    unsigned phase = (unsigned)(((count % 4) + 4) % 4);
    drive(wheel->a, A[phase]);
    drive(wheel->b, B[phase]);
}

static double duty_of(int side) {
    const uint8_t *data = board.avr->data;
    int connected = side == 0 ? (data[TCCR1A] >> COM1A1) & 1 : (data[TCCR1A] >> COM1B1) & 1;
    if (!connected) {
        return 0.0;
    }
    double magnitude = (side == 0 ? data[OCR1AL] : data[OCR1BL]) / 255.0;
    int reverse = side == 0 ? (data[PORTD] >> 4) & 1 : (data[PORTC] >> 6) & 1;
    return reverse ? -magnitude : magnitude;
}

static void step_model(double dt) {
    double decay = exp(-dt / board.time_constant_s);
    for (int side = 0; side < 2; side++) {
        wheel_t *wheel = &board.wheels[side];
        wheel->duty = duty_of(side);
        double target = wheel->duty * board.rated_rpm * board.battery_v / board.rated_v;
        wheel->rpm = target + (wheel->rpm - target) * decay;
        wheel->angle_counts += wheel->rpm / 60.0 * board.counts_per_rev * dt;
        long count = (long)floor(wheel->angle_counts);
        while (wheel->edge_count != count) {
            wheel->edge_count += count > wheel->edge_count ? 1 : -1;
            set_encoder(wheel, wheel->edge_count);
        }
    }
}

static void set_battery(double volts) {
    board.battery_v = volts;
    avr_raise_irq(board.adc, (uint32_t)lround(volts * board.divider * 1000.0));
}

static void run_for(double seconds) {
    avr_t *avr = board.avr;
    avr_cycle_count_t end = avr->cycle + (avr_cycle_count_t)llround(seconds * avr->frequency);
    avr_cycle_count_t step = (avr_cycle_count_t)llround(MODEL_STEP_S * avr->frequency);
    avr_cycle_count_t next_model = avr->cycle + step;
    while (avr->cycle < end) {
        feed_uart();
        int state = avr_run(avr);
        if (state == cpu_Done || state == cpu_Crashed) {
            flush_uart_out();
            fail(state == cpu_Crashed ? "the firmware crashed the MCU" : "the MCU stopped");
        }
        while (avr->cycle >= next_model) {
            step_model(MODEL_STEP_S);
            next_model += step;
        }
    }
    flush_uart_out();
    double state[2 + 6];
    uint64_t cycles = avr->cycle;
    state[0] = (double)avr->cycle / avr->frequency;
    memcpy(&state[1], &cycles, sizeof cycles);
    for (int side = 0; side < 2; side++) {
        state[2 + 3 * side] = board.wheels[side].rpm;
        state[3 + 3 * side] = board.wheels[side].angle_counts / board.counts_per_rev;
        state[4 + 3 * side] = board.wheels[side].duty;
    }
    send('S', state, sizeof state);
}

int main(int argc, char **argv) {
    if (argc != 8) {
        fail("usage: board ELF COUNTS_PER_WHEEL_REV RATED_RPM RATED_V TIME_CONSTANT_S DIVIDER AVCC_V");
    }
    elf_firmware_t firmware;
    memset(&firmware, 0, sizeof firmware);
    if (elf_read_firmware(argv[1], &firmware) != 0) {
        fail("cannot read the firmware's ELF");
    }
    board.counts_per_rev = atof(argv[2]);
    board.rated_rpm = atof(argv[3]);
    board.rated_v = atof(argv[4]);
    board.time_constant_s = atof(argv[5]);
    board.divider = atof(argv[6]);
    avr_t *avr = avr_make_mcu_by_name("atmega32u4");
    if (avr == NULL) {
        fail("this simavr has no ATmega32U4");
    }
    avr_init(avr);
    avr->frequency = 8000000;
    avr->avcc = avr->vcc = (uint32_t)lround(atof(argv[7]) * 1000.0);
    avr->sleep = no_sleep;
    avr_load_firmware(avr, &firmware);
    avr->frequency = 8000000; /* the ELF carries none: the Fio v3's crystal */
    board.avr = avr;

    uint32_t flags = 0;
    avr_ioctl(avr, AVR_IOCTL_UART_GET_FLAGS('1'), &flags);
    flags &= ~(uint32_t)(AVR_UART_FLAG_STDIO | AVR_UART_FLAG_POLL_SLEEP);
    avr_ioctl(avr, AVR_IOCTL_UART_SET_FLAGS('1'), &flags);
    board.uart_in = avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('1'), UART_IRQ_INPUT);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('1'), UART_IRQ_OUTPUT), on_uart_out, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('1'), UART_IRQ_OUT_XON), on_xon, NULL);
    avr_irq_register_notify(avr_io_getirq(avr, AVR_IOCTL_UART_GETIRQ('1'), UART_IRQ_OUT_XOFF), on_xoff, NULL);
    board.uart_ready = 1;
    board.adc = avr_io_getirq(avr, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC7);
    /* the pin map of firmware/avr/board.h */
    board.wheels[0].a = (pin_t){'D', 0};
    board.wheels[0].b = (pin_t){'D', 1};
    board.wheels[1].a = (pin_t){'E', 6};
    board.wheels[1].b = (pin_t){'B', 4};
    /* simavr 1.6 keeps raising INT0, INT1 or INT6 for as long as a pin is low once it went low in
     * their reset (low-level) mode, whatever mode the firmware sets after: the encoders
     * start low, before the firmware sets "any edge". The board has no level-triggered
     * input, so that emulation is off. */
    avr_extint_set_strict_lvl_trig(avr, 0, 0);
    avr_extint_set_strict_lvl_trig(avr, 1, 0);
    avr_extint_set_strict_lvl_trig(avr, 6, 0);
    for (int side = 0; side < 2; side++) {
        set_encoder(&board.wheels[side], 0);
    }
    set_battery(3.9);

    for (;;) {
        uint8_t head[3];
        read_exact(head, sizeof head);
        uint16_t length = (uint16_t)(head[1] | head[2] << 8);
        uint8_t body[65536];
        read_exact(body, length);
        double value;
        switch (head[0]) {
        case 'U':
            for (uint16_t i = 0; i < length; i++) {
                size_t next = (board.pending_head + 1) % sizeof board.pending;
                if (next == board.pending_tail) {
                    fail("more than 64 KiB waiting for the UART");
                }
                board.pending[board.pending_head] = body[i];
                board.pending_head = next;
            }
            break;
        case 'B':
        case 'R':
            if (length != sizeof value) {
                fail("a message of the wrong length");
            }
            memcpy(&value, body, sizeof value);
            if (head[0] == 'B') {
                set_battery(value);
            } else {
                run_for(value);
            }
            break;
        default:
            fail("an unknown message");
        }
    }
}
