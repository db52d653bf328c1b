# lscan: the two set-up commands are `make demo` and `make test`; the rest are for developers.
# Every target installs missing Debian packages first (scripts/install-deps.sh does nothing when
# all are present), then configures and builds with CMake.

BUILD_DIR  ?= build
BUILD_TYPE ?= Release
JOBS       ?= $(shell nproc)
CMAKE_ARGS ?=
# Ninja schedules every object file of every target as soon as its inputs exist (the Makefile
# generator builds target after target, leaving a core idle behind each target's slowest file).
# An existing build tree keeps the generator it was made with.
GENERATOR  ?= Ninja
gen_arg = $(if $(wildcard $(1)/CMakeCache.txt),,-G "$(GENERATOR)")

.PHONY: all deps configure build test test-asan test-tsan fuzz fuzz-build bench demo clean format

all: build

deps:
	@./scripts/install-deps.sh

$(BUILD_DIR)/CMakeCache.txt: | deps
	cmake -S . -B $(BUILD_DIR) $(call gen_arg,$(BUILD_DIR)) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) $(CMAKE_ARGS)

configure: deps
	cmake -S . -B $(BUILD_DIR) $(call gen_arg,$(BUILD_DIR)) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE) $(CMAKE_ARGS)

build: deps $(BUILD_DIR)/CMakeCache.txt
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

# Address + undefined-behaviour sanitizers: one clang build tree (build-asan) serves both the
# sanitized test suite and the libFuzzer targets of fuzz/ (every library built once, with ASan,
# UBSan and libFuzzer's coverage instrumentation; -O1, line tables only). UBSan stops at the first
# report (-fno-sanitize-recover); ASan reports leaks at exit.
ASAN_DIR      ?= build-asan
FUZZ_SECONDS  ?= 120
FUZZ_TARGETS  ?=
FUZZ_RUNS     ?=
ASAN_CMAKE = cmake -S . -B $(ASAN_DIR) $(call gen_arg,$(ASAN_DIR)) -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -gline-tables-only" \
  -DLSCAN_FUZZ=ON -DLSCAN_BUILD_BENCH=OFF $(CMAKE_ARGS)
# ASAN_TARGETS / ASAN_TEST_DIRS: a reduced set (targets to build; test directories under
# build-asan/tests to run); empty: the whole suite. The tests labelled `asan_slow` (slow accuracy
# tests, named with their times under ASan in their directory's CMakeLists.txt) are skipped
# unless ASAN_SLOW=1. ASAN_JUNIT=FILE: ctest's JUnit report (each test's time) into FILE (with
# several ASAN_TEST_DIRS, the last one's).
ASAN_TARGETS   ?=
ASAN_TEST_DIRS ?=
ASAN_SLOW      ?=
ASAN_JUNIT     ?=
test-asan: deps
	$(ASAN_CMAKE)
	cmake --build $(ASAN_DIR) -j $(JOBS) $(if $(ASAN_TARGETS),--target $(ASAN_TARGETS))
	for d in $(if $(ASAN_TEST_DIRS),$(addprefix tests/,$(ASAN_TEST_DIRS)),.); do \
	  ASAN_OPTIONS="detect_leaks=1 abort_on_error=1" UBSAN_OPTIONS="print_stacktrace=1" \
	    ctest --test-dir $(ASAN_DIR)/$$d --output-on-failure -j $(JOBS) \
	      $(if $(ASAN_SLOW),,-LE asan_slow) $(if $(ASAN_JUNIT),--output-junit $(abspath $(ASAN_JUNIT))) \
	    || exit 1; \
	done

# libFuzzer: builds the fuzz targets (fuzz/CMakeLists.txt) and runs each for FUZZ_SECONDS on its
# seed corpus fuzz/corpus/TARGET (fuzz/run.sh; FUZZ_TARGETS="fuzz_cloud_pcd ..." for a subset).
fuzz-build: deps
	$(ASAN_CMAKE)
	cmake --build $(ASAN_DIR) -j $(JOBS) --target fuzz_targets

fuzz: fuzz-build
	FUZZ_SECONDS=$(FUZZ_SECONDS) FUZZ_RUNS=$(FUZZ_RUNS) ./fuzz/run.sh $(ASAN_DIR) $(FUZZ_TARGETS)

# Thread sanitizer, for the threaded code: builds the test executables whose tests are labelled
# `tsan` (the frame pipeline: serial vs TBB, live sources, drops; the production line `lscan run`;
# the cell's inputs: robot line stream, RTDE, GigE Vision; its outputs: part log, MQTT, Modbus;
# the web server) and the lscan they start, in a build tree of their own (GCC, -O2), and runs them.
# TSAN_OPTIONS: halt on the first report, so that a race fails the run; the suppressions
# (tests/tsan.supp) cover only code inside uninstrumented libraries, each with its reason.
TSAN_DIR   ?= build-tsan
TSAN_TESTS ?= test_frame_pipeline test_line test_cell_io test_genicam test_line_outputs test_web
test-tsan: deps
	cmake -S . -B $(TSAN_DIR) $(call gen_arg,$(TSAN_DIR)) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLSCAN_SANITIZE=thread \
	  -DLSCAN_BUILD_BENCH=OFF $(CMAKE_ARGS)
	cmake --build $(TSAN_DIR) -j $(JOBS) --target $(TSAN_TESTS)
	TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 history_size=7 suppressions=$(CURDIR)/tests/tsan.supp" \
	  ctest --test-dir $(TSAN_DIR) --output-on-failure -j $(JOBS) -L tsan

bench: build
	./scripts/bench.sh $(BUILD_DIR)

demo: build
	./scripts/demo.sh $(BUILD_DIR)

format:
	find calib pipeline registration sim apps tests bench -name '*.[ch]pp' | xargs clang-format -i

clean:
	rm -rf $(BUILD_DIR) $(ASAN_DIR) $(TSAN_DIR)
