# mmicrl-bench: the two commands a new user needs are `make run` and `make test`.
CARGO ?= cargo
SPEC  ?= experiments/gridworld.yaml
DB    ?= results/mmicrl.db
JOBS  ?=
BIN   := target/release/mmicrl-bench

.PHONY: run test fuzz build plan report fmt lint clean-results mujoco sweep-report slurm-up driving-data driving

# MuJoCo's C library and the standard MJCF models, from the PyPI wheels of the
# exact versions mujoco-rs pins (nothing else is downloaded, nothing installed
# system-wide). Python only downloads and unzips; it never imports them.
MUJOCO_VERSION := 3.17.0
GYMNASIUM_VERSION := 1.4.0
VENDOR := vendor
MJ_LIB := $(VENDOR)/mujoco-$(MUJOCO_VERSION)/lib/libmujoco.so
MJ_MODELS := $(VENDOR)/gymnasium-$(GYMNASIUM_VERSION)/assets/half_cheetah.xml
PYTHON ?= python3

## Build (release), run the main experiment into the store, render its report.
run: build
	$(BIN) --db $(DB) run $(SPEC) $(if $(JOBS),--jobs $(JOBS))
	$(BIN) --db $(DB) report $(SPEC)

build: mujoco
	$(CARGO) build --release --locked

## The whole test suite (CI runs exactly this).
test: mujoco
	$(CARGO) test --locked --all-targets

## A longer run of the fuzzing harness (tests/fuzz.rs): FUZZ_SECONDS per
## target from a fresh seed (printed; rerun a failure with MMICRL_FUZZ_SEED).
FUZZ_SECONDS ?= 300
fuzz: mujoco
	@seed=$$(od -An -N4 -tu4 /dev/urandom | tr -d ' '); echo "fuzz seed $$seed"; \
	MMICRL_FUZZ_SECONDS=$(FUZZ_SECONDS) MMICRL_FUZZ_SEED=$$seed \
	  $(CARGO) test --locked --test fuzz -- --nocapture

mujoco: $(MJ_LIB) $(MJ_MODELS)

$(MJ_LIB) $(MJ_MODELS) &:
	$(PYTHON) -m pip download --quiet --no-deps --only-binary=:all: --python-version 3.11 \
	  --platform manylinux_2_28_x86_64 -d $(VENDOR)/wheels \
	  mujoco==$(MUJOCO_VERSION) gymnasium==$(GYMNASIUM_VERSION)
	@echo "unpacking libmujoco $(MUJOCO_VERSION) and the gymnasium $(GYMNASIUM_VERSION) models into $(VENDOR)/"
	@$(PYTHON) -c 'import sys, zipfile, pathlib, shutil, glob; \
	  v = sys.argv[1]; mj, gy = sys.argv[2], sys.argv[3]; \
	  lib = pathlib.Path(v, "mujoco-" + mj, "lib"); assets = pathlib.Path(v, "gymnasium-" + gy, "assets"); \
	  lib.mkdir(parents=True, exist_ok=True); assets.mkdir(parents=True, exist_ok=True); \
	  z = zipfile.ZipFile(glob.glob(f"{v}/wheels/mujoco-{mj}-*.whl")[0]); \
	  (lib / f"libmujoco.so.{mj}").write_bytes(z.read(f"mujoco/libmujoco.so.{mj}")); \
	  inc = [n for n in z.namelist() if n.startswith("mujoco/include/mujoco/") and n.endswith(".h")]; \
	  [(lib.parent / n[len("mujoco/"):]).parent.mkdir(parents=True, exist_ok=True) or (lib.parent / n[len("mujoco/"):]).write_bytes(z.read(n)) for n in inc]; \
	  g = zipfile.ZipFile(glob.glob(f"{v}/wheels/gymnasium-{gy}-*.whl")[0]); \
	  [(assets / pathlib.Path(n).name).write_bytes(g.read(n)) for n in g.namelist() if n.startswith("gymnasium/envs/mujoco/assets/") and n.endswith(".xml")]' \
	  $(VENDOR) $(MUJOCO_VERSION) $(GYMNASIUM_VERSION)
	ln -sf libmujoco.so.$(MUJOCO_VERSION) $(MJ_LIB)
	rm -rf $(VENDOR)/wheels
	touch $(MJ_LIB) $(MJ_MODELS)

## The licence-free default driving data (docs/driving.md): a seeded
## leader-follower simulation written as highD recordings 01 (data seed 0) and
## 02 (data seed 1) into data/driving/.
DRIVING_DIR := data/driving
driving-data: build
	$(BIN) driving-data $(DRIVING_DIR) --seed 0 --recording 01
	$(BIN) driving-data $(DRIVING_DIR) --seed 1 --recording 02

## The driving experiment (paper §5.4) on the default data, and its report.
driving: driving-data
	$(BIN) --db $(DB) run experiments/driving.yaml $(if $(JOBS),--jobs $(JOBS))
	$(BIN) --db $(DB) report experiments/driving.yaml

## A one-node Slurm on this machine for tests/slurm.rs (root; CI's .ci/run does it).
slurm-up:
	bash scripts/slurm-up.sh

plan: build
	$(BIN) --db $(DB) plan $(SPEC)

report: build
	$(BIN) --db $(DB) report $(SPEC)

fmt:
	$(CARGO) fmt --all

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --all-targets -- -D warnings

## Removes the store and rendered reports (keeps results/README.md and the
## committed sweep parts in results/sweeps/).
clean-results:
	find results -mindepth 1 -maxdepth 1 ! -name README.md ! -name sweeps -exec rm -rf {} +

## Paper Table 2 and Figures 3-5 from the committed parts of the MuJoCo sweep
## (results/sweeps/mujoco/*.db, see its README), merged into a store of their
## own; no run is made.
SWEEP_DB := results/mujoco-sweep.db
sweep-report: build
	$(BIN) --db $(SWEEP_DB) merge $(sort $(wildcard results/sweeps/mujoco/*.db))
	$(BIN) --db $(SWEEP_DB) report experiments/mujoco.yaml --out results/mujoco-sweep
