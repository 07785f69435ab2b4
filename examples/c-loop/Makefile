# The exported controller in a real-time C loop against a C model of the paper arm.
#   make               export CONFIG's controller (fosmc export c) into build/controller and build ./c-loop
#   make run           run it for SECONDS (default 10) at the exported period, in real time
#   make run CONFIG=tuning/best.toml SECONDS=30 FOSMC=../../.venv/bin/fosmc
# SCHED_FIFO is used when permitted (root, or CAP_SYS_NICE); otherwise normal scheduling.
FOSMC ?= fosmc
CONFIG ?= hardware
CC ?= cc
CFLAGS ?= -std=c99 -O2 -Wall -Wextra -Wpedantic -Werror
SECONDS ?= 10
BUILD ?= build
LIB := $(BUILD)/controller

.PHONY: all run clean
all: c-loop

$(LIB)/fosmc_controller.h:
	$(FOSMC) export c $(CONFIG) --out $(LIB) --overwrite

c-loop: main.c arm.c arm.h $(LIB)/fosmc_controller.h
	$(CC) $(CFLAGS) -I$(LIB) -o $@ main.c arm.c $(LIB)/fosmc_controller.c $(LIB)/fosmc_params.c -lm

run: c-loop
	./c-loop $(SECONDS)

clean:
	rm -rf $(BUILD) c-loop
