# mmicrl-bench: the two commands a new user needs are `make run` and `make test`.
CARGO ?= cargo
SPEC  ?= experiments/gridworld.yaml
DB    ?= results/mmicrl.db
JOBS  ?=
BIN   := target/release/mmicrl-bench

.PHONY: run test build plan report fmt lint clean-results

## Build (release), run the main experiment into the store, render its report.
run: build
	$(BIN) --db $(DB) run $(SPEC) $(if $(JOBS),--jobs $(JOBS))
	$(BIN) --db $(DB) report $(SPEC)

build:
	$(CARGO) build --release --locked

## The whole test suite (CI runs exactly this).
test:
	$(CARGO) test --locked --all-targets

plan: build
	$(BIN) --db $(DB) plan $(SPEC)

report: build
	$(BIN) --db $(DB) report $(SPEC)

fmt:
	$(CARGO) fmt --all

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --all-targets -- -D warnings

## Removes the store and rendered reports (keeps results/README.md).
clean-results:
	find results -mindepth 1 ! -name README.md -exec rm -rf {} +
