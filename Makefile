# epimorph: common tasks. `make test` is what CI runs.
CARGO ?= cargo

.PHONY: all build test lint quickstart doc clean

all: build

build:
	$(CARGO) build --release

# The README's test command.
test:
	$(CARGO) test --workspace

lint:
	$(CARGO) fmt --all --check
	$(CARGO) clippy --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps --workspace

# The README's main command.
quickstart:
	$(CARGO) run --release --bin sweep -- sweeps/quickstart.toml

doc:
	$(CARGO) doc --no-deps --workspace

clean:
	$(CARGO) clean

# Step-cost benchmark (see README, Performance).
.PHONY: bench
bench:
	$(CARGO) bench -p epimorph-core --bench step

# Long stability runs (issue: activity), release mode, output kept in results/stability.log.
.PHONY: stability
stability:
	mkdir -p results
	$(CARGO) test --release -p epimorph-core --test stability -- --ignored --nocapture 2>&1 | tee results/stability.log

# A 4-task Slurm job array on a local single-node Slurm (root; installs slurm-wlm).
.PHONY: slurm-test
slurm-test: build
	bash tests/slurm/local-array.sh target/release/sweep
