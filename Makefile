# kdskip: the two commands of the README, and the steps they are made of.
BUILD      ?= build
ASAN_BUILD ?= build-asan
JOBS       ?= $(shell nproc)

.PHONY: deps build demo test test-release test-asan clean

deps:
	@scripts/install-deps.sh

build: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release >/dev/null
	@cmake --build $(BUILD) -j$(JOBS)

# The main job on a built-in input: every builder on a procedural sparse volume.
demo: build
	$(BUILD)/kdskip demo

# Every test in the release build, then the unit tests again under
# AddressSanitizer + UndefinedBehaviorSanitizer (largest cases trimmed).
test: test-release test-asan

test-release: build
	ctest --test-dir $(BUILD) -j$(JOBS) --output-on-failure

test-asan: deps
	@cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKDSKIP_SANITIZE=ON -DKDSKIP_BENCH=OFF >/dev/null
	@cmake --build $(ASAN_BUILD) -j$(JOBS)
	KDSKIP_TEST_QUICK=1 ctest --test-dir $(ASAN_BUILD) -j$(JOBS) --output-on-failure

clean:
	rm -rf $(BUILD) $(ASAN_BUILD)
