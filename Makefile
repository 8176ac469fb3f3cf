# The two set-up commands: `make demo` and `make test`. Each installs missing Debian packages,
# configures (Release) and builds into build/, then runs. Plain `make` only builds.
# Xvfb runs with -noreset: by default it resets when its last client leaves and refuses
# connections meanwhile, which made VTK tests running in parallel abort.
BUILD ?= build
JOBS ?= $(shell nproc)
CMAKE_FLAGS ?=
DEMO_OUT ?= out/demo
# Looked up when a recipe runs, after `deps` has installed xvfb: a `:=` here would be resolved
# when make reads this file, before anything is installed, and the first run on a fresh machine
# would go without X (test/scripts/fresh_machine.sh checks this). Everything else the recipes
# use from the packages (cmake, ctest, clang-format) is likewise only named inside recipes.
XVFB = $(shell command -v xvfb-run >/dev/null 2>&1 && echo "xvfb-run -a -s '-screen 0 1280x1024x24 -noreset'")

.PHONY: all build deps configure demo test format check-format clean

all: build

deps:
	@bash cmake/install-deps.sh

$(BUILD)/CMakeCache.txt:
	cmake -S . -B $(BUILD) -DCMAKE_BUILD_TYPE=Release $(CMAKE_FLAGS)

configure: $(BUILD)/CMakeCache.txt

build: configure
	cmake --build $(BUILD) -j$(JOBS)

demo: deps
	@$(MAKE) --no-print-directory build
	$(XVFB) $(BUILD)/bin/mapfuse run pipelines/sim_rendezvous.yaml --out $(DEMO_OUT)
	@echo "mapfuse demo: outputs in $(DEMO_OUT)/ (map.ply, map_robot1.ply, map_robot2.ply, trajectory_robot1.txt, trajectory_robot2.txt, graph_fused.g2o, top.png, perspective.png, report.json; the rendered scene in $(DEMO_OUT)/sim/)"

# The whole suite: the tests of the Release build, then the hardening checks
# (test/scripts/hardening.sh: the unit tests of every module under ASan+UBSan and every fuzz
# target for 60 s, from one Clang build in build-hardening/; docs/hardening.md).
# `make test HARDENING=0` runs the Release build's tests only (a quicker look by hand).
HARDENING ?= 1
test: deps
	@$(MAKE) --no-print-directory build
	cd $(BUILD) && $(XVFB) ctest --output-on-failure -j$(JOBS) --timeout 900
	@if [ "$(HARDENING)" = 1 ]; then JOBS=$(JOBS) $(XVFB) test/scripts/hardening.sh; fi

format:
	git ls-files '*.cpp' '*.hpp' | xargs clang-format -i

check-format:
	git ls-files '*.cpp' '*.hpp' | xargs clang-format --dry-run --Werror

clean:
	rm -rf $(BUILD)
