# The two commands of the README: `make demo` and `make test`. Both install what is missing first.
BUILD_DIR ?= build
BUILD_TYPE ?= Release
JOBS ?= $(shell nproc)
GENERATOR := $(shell command -v ninja >/dev/null 2>&1 && echo "-G Ninja")

.PHONY: deps configure build demo test deb docs docs-check bench fuzz fuzz-build clean

deps:
	bash scripts/install-deps.sh

configure: deps
	@if [ ! -f $(BUILD_DIR)/CMakeCache.txt ]; then \
	  cmake -S . -B $(BUILD_DIR) $(GENERATOR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE); fi

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

demo: build
	$(BUILD_DIR)/bin/hdmnet demo

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

# The Debian package, $(BUILD_DIR)/hdmnet_<version>_amd64.deb: sudo apt install ./$(BUILD_DIR)/hdmnet_*.deb
deb: build
	cd $(BUILD_DIR) && cpack -G DEB

# The docs' tables and pictures from the committed result files and the shipped model (scripts/update_docs.py);
# docs-check only verifies them (also part of `make test`).
docs: build
	python3 scripts/update_docs.py --hdmnet $(BUILD_DIR)/bin/hdmnet

docs-check:
	python3 scripts/update_docs.py --check
	python3 scripts/update_docs.py --check-words

bench: build
	$(BUILD_DIR)/bin/bench_core

# The readers' libFuzzer targets, built with clang into build-fuzz/ (docs/reference/data_formats.md "Fuzzing the
# readers").
fuzz-build: deps
	BUILD_ONLY=1 JOBS=$(JOBS) bash scripts/run_fuzzers.sh

fuzz: deps
	JOBS=$(JOBS) bash scripts/run_fuzzers.sh

clean:
	rm -rf $(BUILD_DIR) build-fuzz
