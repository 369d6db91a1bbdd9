# The two commands a fresh Debian 12 machine needs (as root):
#   make demo   install, build, and run the main job on the embedded synthetic data
#   make test   install, build, and run the whole test suite through ctest
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=

.PHONY: all setup configure build test test-fast test-base test-torch2 bench fuzz demo clean

all: build

setup:
	@scripts/setup.sh

# Ninja when present (setup.sh installs it): it schedules the compilations
# better than make and starts faster; a build folder keeps the generator it
# was configured with.
GENERATOR ?= $(shell command -v ninja >/dev/null 2>&1 && echo Ninja || echo "Unix Makefiles")

$(BUILD)/CMakeCache.txt:
	@scripts/setup.sh
	cmake -S . -B $(BUILD) -G "$(GENERATOR)" -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

configure: $(BUILD)/CMakeCache.txt

build: setup configure
	cmake --build $(BUILD) -j$(JOBS)

test: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS)

# Everything but the tests labelled "slow".
test-fast: build
	cd $(BUILD) && ctest --output-on-failure -j$(JOBS) -LE slow

# The torch-free base (core, io) alone, in its own tree configured with
# LibTorch unfindable; checks that none of its objects includes a LibTorch
# header (docs/building.md).
BASE_BUILD ?= build-base
test-base: setup
	JOBS=$(JOBS) GENERATOR="$(GENERATOR)" scripts/test-base.sh $(BASE_BUILD)

# The same suite against the current PyTorch 2.x wheel (PyPI, into a venv
# under the build folder), in a second tree: docs/building.md.
TORCH2_BUILD ?= build-torch2
test-torch2:
	JOBS=$(JOBS) scripts/test-torch2.sh $(TORCH2_BUILD)

# The benchmarks are not in the default build (so not in test or demo):
# scripts/bench.sh builds them in the same build folder, then runs them.
bench: build
	JOBS=$(JOBS) scripts/bench.sh $(BUILD)

# libFuzzer targets (fuzz/, built with clang into build-fuzz/): the BVH
# reader, the cache decoder and the config reader, FUZZ_SECONDS each.
fuzz: build
	JOBS=$(JOBS) scripts/fuzz.sh $(BUILD)

demo: build
	scripts/demo.sh $(BUILD)

clean:
	rm -rf $(BUILD)
