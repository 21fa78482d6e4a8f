# The C firmware for the ATmega2560 and its simavr harness (included by the top Makefile).
# make firmware: firmware/build/ballbot.hex (avr-gcc, avr-libc) and ballbot-sim (host gcc on
# libsimavr), and the flash and RAM the firmware takes.
FW_BUILD := firmware/build
FW_SRC := $(wildcard firmware/src/*.c)
FW_HEADERS := $(wildcard firmware/src/*.h) $(FW_BUILD)/ballbot_config.h
FW_CONFIG_INPUTS := firmware/generate_config.py ballbot/hal/protocol.py \
	firmware_emulator/firmware.py firmware_emulator/base_controller.py \
	firmware_emulator/uart.py firmware_emulator/mega.py
# The generator imports the protocol (numpy and pyserial come with it): the venv's Python when
# there is one, else the system's.
FW_PYTHON := $(if $(wildcard $(BIN)/python),$(BIN)/python,$(PYTHON))
AVR_CC ?= avr-gcc
AVR_OBJCOPY ?= avr-objcopy
AVR_SIZE ?= avr-size
AVR_CFLAGS := -mmcu=atmega2560 -Os -std=gnu11 -Wall -Wextra -Werror -ffunction-sections \
	-fdata-sections -I$(FW_BUILD) -Ifirmware/src
AVR_LDFLAGS := -mmcu=atmega2560 -Wl,--gc-sections -lm
SIMAVR_CFLAGS := $(shell pkg-config --cflags simavr 2>/dev/null || echo -I/usr/include/simavr)
HOST_CC ?= cc

.PHONY: firmware firmware-size

firmware: $(FW_BUILD)/ballbot.hex $(FW_BUILD)/ballbot-sim firmware-size

firmware-size: $(FW_BUILD)/ballbot.elf
	@$(AVR_SIZE) -A $< | awk '/^\.text|^\.data/ {flash += $$2} /^\.data|^\.bss|^\.noinit/ {ram += $$2} \
		END {printf "ballbot.elf: flash %d of 262144 bytes (%.1f%%), RAM %d of 8192 bytes (%.1f%%)\n", \
		flash, 100 * flash / 262144, ram, 100 * ram / 8192}'

$(FW_BUILD)/ballbot_config.h: $(FW_CONFIG_INPUTS)
	$(FW_PYTHON) firmware/generate_config.py $@

$(FW_BUILD)/ballbot.elf: $(FW_SRC) $(FW_HEADERS)
	$(AVR_CC) $(AVR_CFLAGS) $(FW_SRC) $(AVR_LDFLAGS) -o $@

$(FW_BUILD)/ballbot.hex: $(FW_BUILD)/ballbot.elf
	$(AVR_OBJCOPY) -O ihex -R .eeprom $< $@

$(FW_BUILD)/ballbot-sim: firmware/harness/harness.c $(FW_BUILD)/ballbot_config.h
	$(HOST_CC) -O2 -std=gnu11 -Wall -Wextra -Werror $(SIMAVR_CFLAGS) -I$(FW_BUILD) $< \
		-lsimavr -o $@
