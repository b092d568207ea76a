# d3p: `make demo` runs the pipeline on built-in sample data; `make test` runs the tests.
# Both install what they need first (Debian packages through apt-get, idempotently).

BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
UPLOT_VERSION := 1.6.32
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# Every Debian package d3p builds, tests or runs with (bookworm).
DEBIAN_PACKAGES := \
  cmake g++ make pkg-config git \
  libhdf5-dev hdf5-tools libzstd-dev liblz4-dev libbz2-dev libsqlite3-dev \
  libopencv-dev libpng-dev libeigen3-dev libcli11-dev libyaml-cpp-dev nlohmann-json3-dev \
  libgtest-dev libgmock-dev \
  libtorch-dev libgloo-dev libonnx-dev libprotobuf-dev protobuf-compiler \
  cyclonedds-dev cyclonedds-tools libmujoco-dev libosmesa6-dev \
  python3 python3-numpy python3-h5py python3-yaml python3-scipy python3-opencv \
  python3-rosbag python3-torch python3-torchvision python3-onnx \
  python3-dev pybind11-dev python3-pytest \
  libblosc-dev python3-zarr python3-numcodecs \
  libavformat-dev libavcodec-dev libswscale-dev libavutil-dev libsnappy-dev python3-av \
  clang clang-format libfuzzer-14-dev libclang-rt-14-dev time \
  slurm-wlm munge \
  libcpp-httplib-dev chromium chromium-driver python3-selenium

.PHONY: deps configure build build-demo python test demo clean

deps:
	@missing=$$(for p in $(DEBIAN_PACKAGES); do \
	    dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q 'install ok installed' || echo $$p; \
	  done); \
	if [ -n "$$missing" ]; then \
	  echo "make deps: installing" $$missing; \
	  $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q --no-install-recommends $$missing; \
	else echo "make deps: all Debian packages present"; fi
	@# The npm judges need node and npm; Debian's packages only where neither is installed
	@# (a machine with NodeSource's nodejs already has its npm).
	@command -v npm >/dev/null 2>&1 || { $(SUDO) apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y -q --no-install-recommends nodejs npm; }
	@# d3p view embeds uPlot (MIT licence) at build time: installed once into build-deps/view
	@# (ignored by git, kept by `make clean`); without it the page draws its own plots.
	@[ -f build-deps/view/node_modules/uplot/dist/uPlot.iife.min.js ] || { mkdir -p build-deps/view && \
	  npm install --ignore-scripts --no-audit --no-fund --silent --prefix build-deps/view uplot@$(UPLOT_VERSION); }

configure:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

# Everything: the binary, the test suites, the fuzz targets (what `make test` runs).
build: configure
	cmake --build $(BUILD) -j $(JOBS)

# Only what the demo runs: the `d3p` binary (no test executables, no fuzzers).
build-demo: configure
	cmake --build $(BUILD) -j $(JOBS) --target d3p

# The Python module (`import d3p`, docs/python.md): then PYTHONPATH=$(BUILD)/python.
python: deps configure
	cmake --build $(BUILD) -j $(JOBS) --target _d3p d3p_h5zstd
	@echo "make python: PYTHONPATH=$(BUILD)/python /usr/bin/python3 -c 'import d3p'"

test: deps build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

demo: deps build-demo
	bash tools/demo.sh $(BUILD)

clean:
	rm -rf $(BUILD)
