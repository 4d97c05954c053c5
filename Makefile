# ego4o: the usual steps. `make test` is what CI runs (.ci/run).
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
EGO4O := $(BUILD_DIR)/daemon/ego4o

.PHONY: all deps configure build test demo data format clean

all: build

deps:
	@bash scripts/install-deps.sh

$(BUILD_DIR)/CMakeCache.txt:
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=Release

configure: $(BUILD_DIR)/CMakeCache.txt

build: deps configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	bash scripts/unpack-data.sh $(BUILD_DIR)/data
	cd $(BUILD_DIR) && ctest --output-on-failure -j $(JOBS)

# Unpacks ../shared/data's archives into build/data (verified, idempotent); no-op without the data.
data:
	bash scripts/unpack-data.sh $(BUILD_DIR)/data

demo: build
	$(EGO4O) doctor

format:
	find daemon drivers pipeline proto tests -name '*.h' -o -name '*.cpp' | xargs clang-format -i

clean:
	rm -rf $(BUILD_DIR)
