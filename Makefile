# kdskip: the two commands of the README, and the steps they are made of.
BUILD      ?= build
ASAN_BUILD ?= build-asan
PORTABLE_BUILD ?= build-portable
JOBS       ?= $(shell nproc)

.PHONY: deps build demo test test-release test-asan test-portable test-python clean bench

deps:
	@scripts/install-deps.sh

build: deps
	@cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release >/dev/null
	@cmake --build $(BUILD) -j$(JOBS)

# The main job on a built-in input: every builder on a procedural sparse volume.
demo: build
	$(BUILD)/kdskip demo

# Every test in the release build, then the unit tests again under
# AddressSanitizer + UndefinedBehaviorSanitizer (largest cases trimmed), and
# once more built for plain x86-64 (no AVX2), so that the scalar fallbacks of
# the SIMD kernels are tested too.
test: test-release test-asan test-portable test-python

test-release: build
	ctest --test-dir $(BUILD) -j$(JOBS) --output-on-failure

test-asan: deps
	@cmake -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKDSKIP_SANITIZE=ON -DKDSKIP_BENCH=OFF >/dev/null
	@cmake --build $(ASAN_BUILD) -j$(JOBS)
	KDSKIP_TEST_QUICK=1 ctest --test-dir $(ASAN_BUILD) -j$(JOBS) --output-on-failure

test-portable: deps
	@cmake -S . -B $(PORTABLE_BUILD) -DCMAKE_BUILD_TYPE=Release -DKDSKIP_ARCH= -DKDSKIP_BENCH=OFF >/dev/null
	@cmake --build $(PORTABLE_BUILD) -j$(JOBS)
	KDSKIP_TEST_QUICK=1 ctest --test-dir $(PORTABLE_BUILD) -j$(JOBS) --output-on-failure

# The Python package: `pip install .` into a virtual environment (made if
# missing), then pytest, comparing with the release CLI. The CMake build dir
# persists, so only changed files are rebuilt.
PYTHON   ?= python3
PY_VENV  ?= .venv-py
PY_BUILD ?= build-python
test-python: build
	@python/setup-venv.sh $(PYTHON) $(PY_VENV)
	@CMAKE_BUILD_PARALLEL_LEVEL=$(JOBS) $(PY_VENV)/bin/python -m pip install -q --disable-pip-version-check . \
		-C build-dir=$(abspath $(PY_BUILD))
	KDSKIP_CLI=$(abspath $(BUILD))/kdskip $(PY_VENV)/bin/python -m pytest -q python/tests

# The paper-style timing study on ../shared/data and synthetic large volumes:
# regenerates docs/benchmarks.md and docs/images/bench/ (about 10-20 minutes).
bench: build bench-render
	BUILD=$(BUILD) bench/run_study.sh

# The render benchmark (issue 11): VTK's CPU ray caster against every kdskip
# --skip mode, side by side in one run; installs VTK (Debian packages) if
# missing and regenerates the render-study section of docs/rendering.md and
# docs/images/render-study/ (about 5 minutes on a quiet 2-core machine).
.PHONY: bench-render
bench-render: build
	BUILD=$(BUILD) bench/render_study.sh

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(PORTABLE_BUILD) $(PY_BUILD)
