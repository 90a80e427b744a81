# surftex: top-level entry points. Each target first installs what is missing (Debian 12),
# then configures and builds Release into build/.
BUILD ?= build
JOBS ?= $(shell nproc)

.PHONY: deps configure build demo test bench report approx-quality structure-quality fuzz clean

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

fuzz: deps
	@bash scripts/fuzz.sh

clean:
	@rm -rf $(BUILD)
