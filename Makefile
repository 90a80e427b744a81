# surftex: top-level entry points. Each target first installs what is missing (Debian 12),
# then configures and builds Release into build/.
BUILD ?= build
JOBS ?= $(shell nproc)

.PHONY: deps configure build demo test bench report approx-quality structure-quality fuzz sanitize clean

deps:
	@bash scripts/install-deps.sh

configure: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release >/dev/null

build: configure
	@cmake --build $(BUILD) -j$(JOBS)

demo: build
	@bash scripts/demo.sh $(BUILD)

test: build
	@cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

bench: build
	@bash scripts/bench.sh $(BUILD)

report: build
	@bash scripts/report.sh $(BUILD)

approx-quality: build
	@bash scripts/approx-quality.sh $(BUILD)

structure-quality: build
	@bash scripts/structure-quality.sh $(BUILD)

# make fuzz SECONDS=N: every fuzz target for N seconds each (scripts/fuzz.sh, docs/security.md).
SECONDS ?= 60
fuzz: deps
	@bash scripts/fuzz.sh $(SECONDS)

# make sanitize: the test suite built with AddressSanitizer + UndefinedBehaviorSanitizer in its
# own folder (build-asan/), then run (docs/security.md). A subset: SANITIZE_TARGETS="test_x ..."
# builds only those test binaries, SANITIZE_TESTS=regex runs only the tests it matches.
SANITIZE_BUILD ?= build-asan
SANITIZE_TARGETS ?=
SANITIZE_TESTS ?=
sanitize: deps
	@cmake -S . -B $(SANITIZE_BUILD) -DCMAKE_BUILD_TYPE=Release -DSURFTEX_SANITIZE=ON -DSURFTEX_BUILD_BENCH=OFF >/dev/null
	@cmake --build $(SANITIZE_BUILD) -j$(JOBS) $(if $(SANITIZE_TARGETS),--target $(SANITIZE_TARGETS))
	@cd $(SANITIZE_BUILD) && ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 \
	  LSAN_OPTIONS=suppressions=$(CURDIR)/fuzz/lsan.supp UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --output-on-failure -j$(JOBS) $(if $(SANITIZE_TESTS),-R '$(SANITIZE_TESTS)')

clean:
	@rm -rf $(BUILD)
