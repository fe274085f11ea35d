# Builds the mdlc runtime library; `make test` builds and runs the C tests
# (a normal and an ASan+UBSan build). BUILD is the output directory.
BUILD ?= ../build/runtime
CC = gcc
CFLAGS = -std=c99 -Wall -Wextra -Werror -pedantic -O2
SANFLAGS = -g -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=all
AR = ar

SRCS = status.c newton.c linsys.c implicit.c solver.c rk4.c dopri5.c bdf.c auto.c events.c csv.c \
       simulate.c cli.c
HDRS = $(wildcard include/*.h) $(wildcard src/*.h)
OBJS = $(SRCS:%.c=$(BUILD)/obj/%.o)
SAN_OBJS = $(SRCS:%.c=$(BUILD)/san/obj/%.o)
LIB = $(BUILD)/libmdlc_runtime.a
SAN_LIB = $(BUILD)/san/libmdlc_runtime.a

all: $(LIB)

$(LIB): $(OBJS)
	rm -f $@
	$(AR) rcs $@ $^

$(SAN_LIB): $(SAN_OBJS)
	rm -f $@
	$(AR) rcs $@ $^

$(BUILD)/obj/%.o: src/%.c $(HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) -Iinclude -c $< -o $@

$(BUILD)/san/obj/%.o: src/%.c $(HDRS)
	@mkdir -p $(@D)
	$(CC) $(CFLAGS) $(SANFLAGS) -Iinclude -c $< -o $@

test: $(LIB) $(SAN_LIB)
	CC="$(CC)" CFLAGS="$(CFLAGS)" sh ../tests/runtime/run_tests.sh "$(abspath $(BUILD))" normal
	CC="$(CC)" CFLAGS="$(CFLAGS) $(SANFLAGS)" sh ../tests/runtime/run_tests.sh "$(abspath $(BUILD))/san" sanitize

clean:
	rm -rf $(BUILD)

.PHONY: all test clean
