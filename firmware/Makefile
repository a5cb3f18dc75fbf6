# The reference robot's firmware for the ATmega32U4 (Fio v3). The top-level `make firmware`
# writes $(BUILD)/config.h from the config first (python -m hardware.firmware_constants).
BUILD ?= build
MCU := atmega32u4
CC := avr-gcc
OBJCOPY := avr-objcopy
SIZE := avr-size
HOST_CC ?= gcc
CFLAGS := -mmcu=$(MCU) -Os -std=gnu11 -Wall -Wextra -Werror -ffunction-sections -fdata-sections \
	-I$(BUILD) -Isrc -Iavr
LDFLAGS := -mmcu=$(MCU) -Wl,--gc-sections
# The 32U4's 32 KiB less the Caterina bootloader's 4 KiB; 1.5 KiB of its 2.5 KiB of RAM, the
# rest for the stack.
FLASH_BUDGET := 28672
RAM_BUDGET := 1536

SOURCES := $(wildcard src/*.c) $(wildcard avr/*.c)
HEADERS := $(wildcard src/*.h) $(wildcard avr/*.h) $(BUILD)/config.h
OBJECTS := $(patsubst %.c,$(BUILD)/obj/%.o,$(SOURCES))

.PHONY: all size board
all: $(BUILD)/robot.hex size

# The board model (libsimavr, Debian's libsimavr-dev) that runs robot.elf in the loop.
board: $(BUILD)/board

$(BUILD)/board: sim/board.c
	@mkdir -p $(BUILD)
	$(HOST_CC) -std=gnu11 -O2 -Wall -Wextra -Werror $< -o $@ -lsimavr -lm

$(BUILD)/config.h:
	@echo "$@ is missing: run make firmware at the top level (it generates it)"; exit 1

$(BUILD)/obj/%.o: %.c $(HEADERS)
	@mkdir -p $(dir $@)
	$(CC) $(CFLAGS) -c $< -o $@

$(BUILD)/robot.elf: $(OBJECTS)
	$(CC) $(LDFLAGS) $^ -o $@

$(BUILD)/robot.hex: $(BUILD)/robot.elf
	$(OBJCOPY) -O ihex -R .eeprom $< $@

size: $(BUILD)/robot.elf
	@$(SIZE) $<
	@$(SIZE) $< | awk 'NR == 2 { flash = $$1 + $$2; ram = $$2 + $$3; \
		printf "flash %d of %d bytes, static RAM %d of %d bytes\n", flash, $(FLASH_BUDGET), ram, $(RAM_BUDGET); \
		if (flash > $(FLASH_BUDGET) || ram > $(RAM_BUDGET)) { print "over budget"; exit 1 } }'
