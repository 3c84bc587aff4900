# SPDX-License-Identifier: Apache-2.0
# kdskip: the two commands of the README, and the steps they are made of.
BUILD      ?= build
ASAN_BUILD ?= build-asan
JOBS       ?= $(shell nproc)
# The real volumes of the data-dependent tests (C++ and Python). Without them
# those tests are skipped and counted; KDSKIP_REQUIRE_DATA=1 makes them fail.
KDSKIP_DATA_DIR ?= $(abspath ../shared/data)
export KDSKIP_DATA_DIR

# Build speed: Ninja where installed (scripts/install-deps.sh
# installs it), for a new build dir only (one keeps its generator); ccache for
# the release and Python builds, which compile the same library and CLI
# sources with the same flags, so that the Python build of `make test` reuses
# the release build's objects even on a fresh machine. The cache is .ccache/
# in the clone unless CCACHE_DIR says otherwise; CCACHE_BASEDIR makes the
# paths of both build dirs relative, so that their commands match.
CCACHE_DIR     ?= $(CURDIR)/.ccache
CCACHE_BASEDIR ?= $(CURDIR)
export CCACHE_DIR CCACHE_BASEDIR
# $(call kdskip_gen,DIR): "-G Ninja" if ninja is installed and DIR is not configured yet.
kdskip_gen = $$(command -v ninja >/dev/null && [ ! -f $(1)/CMakeCache.txt ] && echo -G Ninja)
KDSKIP_CCACHE = $$(command -v ccache >/dev/null && echo -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)

.PHONY: deps configure build demo test test-release test-asan test-baseline test-python test-fuzz fuzz clean bench

deps:
	@scripts/install-deps.sh

configure: deps
	@cmake $(call kdskip_gen,$(BUILD)) -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release -DKDSKIP_DATA_DIR=$(KDSKIP_DATA_DIR) \
		$(KDSKIP_CCACHE) >/dev/null

build: configure
	@cmake --build $(BUILD) -j$(JOBS)

# The main job on a built-in input: every builder on a procedural sparse
# volume. Builds the CLI alone (and the libraries it links), not the tests.
demo: configure
	@cmake --build $(BUILD) -j$(JOBS) --target kdskip_cli
	$(BUILD)/kdskip demo

# Every test in the release build (including the example built against the
# installed package), then the unit tests again under AddressSanitizer +
# UndefinedBehaviorSanitizer (largest cases trimmed), then the release build's
# tests once more with SIMD dispatch forced to the portable baseline, so that
# the fallbacks of the SIMD kernels are tested too, then the Python package.
test: test-release test-asan test-baseline test-python test-fuzz

test-release: build
	ctest --test-dir $(BUILD) -j$(JOBS) --output-on-failure
	@cmake/missing_data.sh $(BUILD)

# (Without MPI: the sanitizer build's tests never run kdskip-mpi, tests/CMakeLists.txt.)
test-asan: deps
	@cmake $(call kdskip_gen,$(ASAN_BUILD)) -S . -B $(ASAN_BUILD) -DCMAKE_BUILD_TYPE=RelWithDebInfo -DKDSKIP_SANITIZE=ON \
		-DKDSKIP_BENCH=OFF -DCMAKE_DISABLE_FIND_PACKAGE_MPI=ON -DKDSKIP_DATA_DIR=$(KDSKIP_DATA_DIR) >/dev/null
	@cmake --build $(ASAN_BUILD) -j$(JOBS)
	KDSKIP_TEST_QUICK=1 ctest --test-dir $(ASAN_BUILD) -j$(JOBS) --output-on-failure
	@cmake/missing_data.sh $(ASAN_BUILD)

# The same binaries as test-release (quick subset, without the package checks).
test-baseline: build
	KDSKIP_SIMD=baseline KDSKIP_TEST_QUICK=1 ctest --test-dir $(BUILD) -j$(JOBS) --output-on-failure -LE package
	@cmake/missing_data.sh $(BUILD)

# The Python package: `pip install .` into a virtual environment (made if
# missing, with the build requirements, so the install needs no network:
# --no-build-isolation), then pytest, comparing with the release CLI. The
# CMake build dir persists, so only changed files are rebuilt.
PYTHON   ?= python3
PY_VENV  ?= .venv-py
PY_BUILD ?= build-python
# CXX: the release build's compiler by the same name (pip's would be g++, the
# release build's c++: ccache tells them apart), so that ccache serves the
# Python build the release build's objects.
test-python: build
	@python/setup-venv.sh $(PYTHON) $(PY_VENV)
	@CMAKE_BUILD_PARALLEL_LEVEL=$(JOBS) CMAKE_CXX_COMPILER_LAUNCHER=$$(command -v ccache) \
		CXX=$$(sed -n 's/^CMAKE_CXX_COMPILER:FILEPATH=//p' $(BUILD)/CMakeCache.txt) \
		$(PY_VENV)/bin/python -m pip install -q --disable-pip-version-check --no-build-isolation . \
		-C build-dir=$(abspath $(PY_BUILD))
	KDSKIP_CLI=$(abspath $(BUILD))/kdskip $(PY_VENV)/bin/python -m pytest -q python/tests

# The paper-style timing study on the real volumes and synthetic large ones:
# regenerates docs/benchmarks.md and docs/images/bench/ (about 10-20 minutes).
bench: build bench-render
	BUILD=$(BUILD) bench/run_study.sh

# The render benchmark (issue 11): VTK's CPU ray caster against every kdskip
# --skip mode, side by side in one run; installs VTK (Debian packages) if
# missing and regenerates the render-study section of docs/rendering.md and
# docs/images/render-study/ (three rounds of the matrix, medians: about 4 minutes on a quiet
# 2-core machine).
.PHONY: bench-render
bench-render: build
	BUILD=$(BUILD) bench/render_study.sh

# Rebuilds and renders with 0, 1 and 2 other processes keeping cores busy
# (issue 12): rewrites the under-load section of docs/reliability.md (a few
# minutes). BASE=/path/to/kdskip also times another binary side by side.
.PHONY: bench-load
bench-load: build
	BUILD=$(BUILD) bench/under_load.sh

# libFuzzer targets (fuzz/): clang, coverage + ASan + UBSan, each target run
# FUZZ_SECONDS (default 180) from generated seeds; the report (executions,
# crashes) goes to $(FUZZ_BUILD)/fuzz-report.md (docs/reliability.md, "Fuzzing").
# test-fuzz: the same for 20 s per target, as part of `make test`.
FUZZ_BUILD   ?= build-fuzz
FUZZ_SECONDS ?= 180
fuzz: deps
	@cmake $(call kdskip_gen,$(FUZZ_BUILD)) -S . -B $(FUZZ_BUILD) -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DKDSKIP_FUZZ=ON \
		-DKDSKIP_TESTS=OFF -DKDSKIP_BENCH=OFF -DKDSKIP_INSTALL=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
	@cmake --build $(FUZZ_BUILD) -j$(JOBS) --target fuzz_all
	FUZZ_SECONDS=$(FUZZ_SECONDS) fuzz/run.sh $(FUZZ_BUILD)

test-fuzz:
	@$(MAKE) --no-print-directory fuzz FUZZ_SECONDS=20

clean:
	rm -rf $(BUILD) $(ASAN_BUILD) $(PY_BUILD) $(FUZZ_BUILD) $(CURDIR)/.ccache
