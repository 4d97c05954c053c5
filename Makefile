# ego4o: the usual steps. `make test` is what CI runs (.ci/run).
BUILD_DIR ?= build
JOBS ?= $(shell nproc)
EGO4O := $(BUILD_DIR)/daemon/ego4o

.PHONY: all deps configure build test demo model data format clean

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

# The daemon on the simulated wearer with the shipped model, a subscriber printing poses for a few seconds.
demo: build
	bash scripts/demo.sh $(BUILD_DIR)

# Rebuilds models/default from ../shared/data (docs/RESULTS.md): three datasets (64-frame windows for the
# VQ-VAE, the same with playback-speed copies, 150-frame windows with noisy IMUs for the encoder), the cpu
# VQ-VAE and its warm-started second stage, then the cpu encoder against it on the 148- and 60-frame windows.
# About 90 min on this 2-core machine (VQ-VAE 25 + 13, encoder about 45); runs/model/ keeps the intermediate
# outputs (and their train.log).
MODEL_RUN ?= runs/model
model: build data
	$(EGO4O) dataset build --input $(BUILD_DIR)/data --out $(MODEL_RUN)/ds64 --window 64 --stride 8 --val-stride 32 --threads 2
	$(EGO4O) dataset build --input $(BUILD_DIR)/data --out $(MODEL_RUN)/ds64s --window 64 --stride 8 --val-stride 32 \
	  --speeds 0.8,1,1.25 --threads 2
	$(EGO4O) dataset build --input $(BUILD_DIR)/data --out $(MODEL_RUN)/ds150 --stride 10 --val-stride 30 --threads 2
	$(EGO4O) train vqvae --config configs/model/vqvae-cpu.yaml --data $(MODEL_RUN)/ds64 --out $(MODEL_RUN)/vqvae-stage1 --threads 1
	$(EGO4O) train vqvae --config configs/model/vqvae-cpu-continue.yaml --init $(MODEL_RUN)/vqvae-stage1 \
	  --data $(MODEL_RUN)/ds64s --out $(MODEL_RUN)/vqvae --threads 1
	$(EGO4O) train encoder --config configs/model/encoder-cpu.yaml --vqvae $(MODEL_RUN)/vqvae --data $(MODEL_RUN)/ds150 \
	  --extra-data $(MODEL_RUN)/ds64s --out $(MODEL_RUN)/default --threads 1
	rm -rf models/default && mkdir -p models && cp -r $(MODEL_RUN)/default models/default

# A developer tool, not a build dependency (so `make deps` leaves it out): Debian's clang-format package.
format:
	@command -v clang-format >/dev/null || { echo "make format: clang-format not found (apt-get install clang-format)"; exit 1; }
	find daemon drivers pipeline proto tests -name '*.h' -o -name '*.cpp' | xargs clang-format -i

clean:
	rm -rf $(BUILD_DIR)
