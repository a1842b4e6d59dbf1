# epimorph: common tasks. `make help` lists them by group. CI (.ci/run)
# runs `make ci`: lint, test, quickstart-check, slurm-test, clients.
CARGO ?= cargo

.PHONY: all help build ci test lint words quickstart quickstart-check doc clean

all: build

help: ## this list
	@awk 'BEGIN { FS = ":.*## " } /^## / { printf "\n%s\n", substr($$0, 4) } /^[a-zA-Z0-9_-]+:.*## / { printf "  %-28s %s\n", $$1, $$2 }' $(MAKEFILE_LIST)

## Set-up, tests and CI

build: ## the release binaries (sweep, classify)
	$(CARGO) build --release

ci: lint test quickstart-check slurm-test clients ## what CI runs

# The README's test command.
test: ## the test suite (the README's test command)
	$(CARGO) test --workspace

lint: words ## fmt, clippy -D warnings, doc, and no process words
	$(CARGO) fmt --all --check
	$(CARGO) clippy --all-targets -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --no-deps --workspace

# The product speaks of itself: no words of the work's own process (tracker
# numbers, work periods) in code, docs, plans, scripts or this file; history
# lives in git and in docs/performance-log.md, and results/ keeps its plan
# copies as they ran.
words: ## no words of the work's process in the product
	@! git grep -n -I -i -E '\b(iss[u]e|sess[i]on)s?\b' -- . ':!docs/performance-log.md' ':!results' \
	  || { echo "process words in the product (history lives in git and docs/performance-log.md)"; exit 1; }

# The README's main command.
quickstart: ## the README's main command: the built-in small plan
	$(CARGO) run --release --bin sweep -- sweeps/quickstart.toml

# The README's main command into a scratch folder: its four runs done and
# labelled, a state read back by `sweep inspect`, and every output identical
# to the committed digests (tests/quickstart/check.sh).
quickstart-check: build ## the quickstart against the committed digests
	bash tests/quickstart/run.sh target/release

# A 4-task Slurm job array on a local single-node Slurm (root; installs slurm-wlm).
.PHONY: slurm-test
slurm-test: build ## a Slurm job array on a local single-node Slurm
	bash tests/slurm/local-array.sh target/release/sweep

# The Python clients of the outputs (tests/clients/run.sh): polars and pandas
# read a fresh quickstart's tables, VTK its ParaView files; skipped, and said,
# where Python is missing.
.PHONY: clients
clients: build ## polars, pandas and VTK read a fresh quickstart
	bash tests/clients/run.sh target/release

# Regressions that run the model (crates/sweep/tests/regress.rs): σ* bracketed
# at α+β = 2 on 8 × 8, and the quickstart's solid buckling time and folds;
# about four minutes.
.PHONY: regress
regress: ## the model's regressions (σ* bracket, buckling time, folds)
	$(CARGO) test --release -p epimorph-sweep --test regress -- --ignored --nocapture

# Long stability runs, release mode, output kept in results/stability.log.
.PHONY: stability
stability: ## long stability runs (results/stability.log)
	mkdir -p results
	$(CARGO) test --release -p epimorph-core --test stability -- --ignored --nocapture 2>&1 | tee results/stability.log

# Numerical stress tests: dt scan, σ up to 1, 4 × 4 and 256 × 256 patches,
# 10⁴-time-unit runs; about 40 minutes, one test at a time.
.PHONY: stress
stress: ## numerical stress tests, about 40 minutes
	mkdir -p results
	$(CARGO) test --release -p epimorph-core --test stress -- --ignored --nocapture --test-threads=1 2>&1 | tee results/stress.log

# tick_halvings under stress (docs/performance-log.md, stress tests): a solid run at twice its
# largest stable dt recovers; strongly active runs at the model's limit still
# fail after their halvings (the sweep then exits 1, which is expected here).
.PHONY: stress-halvings
stress-halvings: build ## tick halvings under stress
	./target/release/sweep sweeps/stress_halvings_solid.toml
	-./target/release/sweep sweeps/stress_halvings_active.toml

## The paper

# The paper's figures, plan by plan; resumable, each
# followed by its analyses (montages, δz_a curves, fold counts, height
# profiles, state diagram). `sweep PLAN --dry-run` lists the runs.
PAPER_PLANS := fig2a fig2b fig2c fig2c_full fig4a fig4bc fig5a fig5b fig5de fig5de_small
.PHONY: reproduce $(PAPER_PLANS)
reproduce: $(PAPER_PLANS) ## every figure's plan and its analyses (fig2a, …, fig5de)
$(PAPER_PLANS): build
	./target/release/sweep sweeps/paper/$@.toml
	./target/release/classify montage results/$@
	./target/release/classify profiles results/$@
	$(if $(ANALYSIS_$@),./target/release/classify $(ANALYSIS_$@))
	$(if $(MONTAGE_$@),./target/release/classify montage results/$@ $(MONTAGE_$@))
	$(if $(MONTAGE2_$@),./target/release/classify montage results/$@ $(MONTAGE2_$@))
ANALYSIS_fig2b = buckling results/fig2b
ANALYSIS_fig2c = folds results/fig2c
ANALYSIS_fig2c_full = folds results/fig2c_full
ANALYSIS_fig5a = diagram results/fig5a --fit results/sigma_star/fit.json
# Fig. 4b,c: the fold features and labels along the sequential strain.
ANALYSIS_fig4bc = series results/fig4bc
# Fig. 5d,e: the villi along the way.
ANALYSIS_fig5de = series results/fig5de
# Fig. 2a's 3 × 3 grid from the 24 × 24 runs of the state diagram.
MONTAGE_fig5a = --sigma 0,0.15,0.2 --beta-minus-alpha 0,0.2,0.8 --name fig2a-montage
# Its second replicas' montages, beside the first replicas' (the diagram rings
# the points where they differ).
MONTAGE2_fig5a = --replica 1

# The fidelity measurements beside the paper's claims (REPRODUCTION.md): σ* at
# β−α = 0.4 and 1, the unstrained σ = 0 tissue up to β−α = 1.8, Fig. 5a's
# corners at a second compression, the previlli's order against patch size,
# Fig. 3b's thickness measures (from fig2b's final states), crypts at negative
# β−α beside their mirror, the held-out states of the labels' validation
# (sequential compression at 64 × 64 and 40 × 40, 12 × 12, 16 × 16 and 32 × 32 patches, α+β = 1.75 and 2.5 among them), the β−α = 0 states that set
# the scale of their side, and the fold states of 24 × 24 to 64 × 64 that set
# the fold bands, and Fig. 2b's buckling time at two other initial noises.
FIDELITY_PLANS := unstrained_sigma0 second_compression second_compression_48 sigma_star_8_ba1_0 sigma_star_8_ba0_4 previlli_12 previlli_32 previlli_48 crypts heldout heldout_sequential heldout_12 heldout_32 heldout_25 heldout_175 heldout_40 heldout_16 sides folds_24 folds_32 folds_48 folds_64 buckling_noise_0_01 buckling_noise_0_1 cell_geometry cell_geometry_64 villi_penalty fold_coarsening
.PHONY: fidelity
fidelity: build ## the measurements beside the paper's claims (REPRODUCTION.md)
	for p in $(FIDELITY_PLANS); do ./target/release/sweep sweeps/fidelity/$$p.toml || exit 1; done
	./target/release/classify sigma-star results/sigma_star_8_ba1_0
	./target/release/classify sigma-star results/sigma_star_8_ba0_4
	./target/release/classify buckling results/buckling_noise_0_01
	./target/release/classify buckling results/buckling_noise_0_1
	for d in unstrained_sigma0 second_compression second_compression_48 previlli_12 previlli_32 previlli_48 crypts heldout heldout_sequential heldout_12 heldout_32 heldout_25 heldout_175 heldout_40 heldout_16 sides folds_24 folds_32 folds_48 folds_64; do \
		./target/release/classify montage results/$$d || exit 1; done
	python3 tests/bump_orientation.py results/previlli_orientation.csv previlli
	python3 tests/bump_orientation.py results/villi_orientation.csv villi
	python3 tests/cell_shape.py results/cell_shape.csv
	./target/release/sweep sweeps/paper/fig2b.toml --out results/fig2b_states
	python3 tests/thickness_metrics.py results/fig2b_states results/fig2b/thickness_metrics.csv
	for p in cell_geometry cell_geometry_64 villi_penalty; do \
		./target/release/sweep sweeps/fidelity/$$p.toml --out results/$${p}_states || exit 1; done
	python3 tests/cell_geometry.py results/cell_geometry.csv results/cell_geometry_states results/cell_geometry_64_states results/villi_penalty_states
	python3 tests/fold_coarsening.py results/fold_coarsening.csv
	python3 tests/fold_shape.py results/fold_shape.csv

# The uniaxial half of Fig. 5a (12 × 12) on a coarse grid, then two
# levels of `sweep refine` (the runs done are kept; each level runs only its
# new points), and the refined diagram with its boundaries.
.PHONY: refine-fig5a
refine-fig5a: build ## Fig. 5a's uniaxial half refined two levels
	./target/release/sweep sweeps/refine/fig5a_uniaxial_12.toml
	./target/release/sweep refine results/fig5a_uniaxial_12 --levels 2
	./target/release/classify montage results/fig5a_uniaxial_12

# The σ* measurement: 8 × 8, 2 replicas, 1000 + 1000 time
# units, a coarse σ grid (sigma_star_8) refined near each transition
# (sweeps/sigma_star_fine/), pooled into results/sigma_star/; the finite-size check
# at α+β = 2 on 12 × 12 (sigma_star_12_ab2). Resumable (run it again to continue).
SIGMA_FINE := $(sort $(wildcard sweeps/sigma_star_fine/*.toml))
.PHONY: sigma-star sigma-star-12
sigma-star: build ## σ* at every α+β and its law
	./target/release/sweep sweeps/sigma_star_8.toml
	for f in $(SIGMA_FINE); do ./target/release/sweep $$f || exit 1; done
	./target/release/sweep sweeps/sigma_star_12_ab2.toml
	./target/release/classify sigma-star results/sigma_star_8 \
	  $(foreach f,$(SIGMA_FINE),--with results/sigma_star_8_fine_$(basename $(notdir $(f)))) \
	  --out results/sigma_star
	./target/release/classify sigma-star results/sigma_star_12_ab2

# The whole σ* grid on 12 × 12 (about 3 CPU hours): results/sigma_star_12.
sigma-star-12: build ## the whole σ* grid on 12 × 12, about 3 CPU h
	./target/release/sweep sweeps/sigma_star.toml
	./target/release/classify sigma-star results/sigma_star_12

# Calibration states of the morphology labels (24 × 24): the paper's Fig. 2a/4a
# corners and the Fig. 4b herringbone.
.PHONY: calibration
calibration: build ## the labels' calibration states (24 × 24)
	./target/release/sweep sweeps/calibration.toml
	./target/release/sweep sweeps/herringbone_small.toml
	./target/release/classify montage results/calibration
	./target/release/classify montage results/herringbone_small
	cp results/herringbone_small/runs/*/height.png results/herringbone_small/height.png

## Performance and accuracy

# Step-cost benchmark (see docs/performance-log.md).
.PHONY: bench
bench: ## the step-cost benchmark
	$(CARGO) bench -p epimorph-core --bench step

# tyssue's step on the same sizes, the anchor of the comparison (Python; not in CI). tyssue's pip
# package leaves out its dependencies: they are named here.
TYSSUE_VENV := target/tyssue-venv
.PHONY: bench-tyssue
bench-tyssue: ## tyssue 1.1.0's step on the same sizes (Python)
	test -x $(TYSSUE_VENV)/bin/python || python3 -m venv $(TYSSUE_VENV)
	$(TYSSUE_VENV)/bin/pip install -q tyssue==1.1.0 "numpy<2" "pandas<2.2" "quantities<0.17" scipy scikit-image
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 \
		taskset -c 0 $(TYSSUE_VENV)/bin/python crates/core/benches/tyssue_anchor.py 18 34 66

# Run time against error: the dt plans; resumable.
.PHONY: dt-study
dt-study: build ## run time against error of dt
	./target/release/sweep sweeps/dt_trajectory.toml
	./target/release/sweep sweeps/dt_trajectory_heun.toml
	./target/release/sweep sweeps/dt_buckling.toml
	./target/release/sweep sweeps/dt_fluid.toml
	./target/release/sweep sweeps/dt_buckling_controlled.toml
	./target/release/sweep sweeps/dt_fluid_controlled.toml
	./target/release/sweep sweeps/dt_t1.toml
	./target/release/sweep sweeps/dt_t1_controlled.toml
	./target/release/classify dt-table results/dt_buckling
	./target/release/classify dt-table results/dt_fluid
	./target/release/classify dt-table results/dt_buckling_controlled --with results/dt_buckling
	./target/release/classify dt-table results/dt_fluid_controlled --with results/dt_fluid
	./target/release/classify dt-table results/dt_t1_controlled --with results/dt_t1

# Run time against error of the volume tolerance (docs/performance-log.md).
TOLERANCE_PLANS := tolerance_buckling tolerance_buckling_loose tolerance_fluid tolerance_fluid_loose
.PHONY: tolerance-study
tolerance-study: build ## run time against error of the volume tolerance
	for p in $(TOLERANCE_PLANS); do ./target/release/sweep sweeps/$$p.toml || exit 1; done
	python3 tests/tolerance_table.py tolerance_buckling tolerance_fluid | tee results/tolerance_table.tsv

# Rosette timing under step control (docs/performance-log.md): 32 paired 12 × 12
# runs with each timing, then ten time units of the developed fig2a villi
# (its final state, which `make fig2a` leaves; states are not kept in git)
# with each timing and at the finest fixed step.
DEVELOPED_VILLI := results/fig2a/runs/6a554378e81b1bbd/final.state.json
.PHONY: rosette-timing
rosette-timing: build ## the two rosette timings, paired
	./target/release/sweep sweeps/rosette_exact.toml
	./target/release/sweep sweeps/rosette_nearest.toml
	test -f $(DEVELOPED_VILLI) || { echo "$(DEVELOPED_VILLI) missing: run make fig2a first"; exit 1; }
	for o in "--rosette-timing exact" "--rosette-timing nearest-step-end" "--fixed-step"; do \
		$(CARGO) bench -p epimorph-core --bench step -- --state $(DEVELOPED_VILLI) --for 10 $$o; done

# σ* under step control with rosettes resolved exactly
# (the default) and at the nearest step end, at every α+β of the σ* law
# (sweeps/rosette_timing/; α+β = 2 exact is sweeps/sigma_star_8_controlled_ab2),
# each fitted, and the paired runs compared (tests/rosette_timing_table.py).
# About 3 CPU h; resumable.
ROSETTE_TAGS := ab1 ab1_5 ab2 ab2_5 ab3
.PHONY: rosette-timing-sigma-star
rosette-timing-sigma-star: build ## σ* under each rosette timing, about 3 CPU h
	./target/release/sweep sweeps/sigma_star_8_controlled_ab2.toml
	for tag in $(ROSETTE_TAGS); do \
	  for kind in controlled nearest; do \
	    f=sweeps/rosette_timing/sigma_star_8_$${kind}_$$tag.toml; \
	    test -f $$f && { ./target/release/sweep $$f || exit 1; }; \
	  done; \
	done
	./target/release/classify sigma-star results/sigma_star_8_controlled_ab2 \
	  $(foreach t,$(filter-out ab2,$(ROSETTE_TAGS)),--with results/sigma_star_8_controlled_$(t)) \
	  --out results/rosette_timing_exact
	./target/release/classify sigma-star results/sigma_star_8_nearest_ab2 \
	  $(foreach t,$(filter-out ab2,$(ROSETTE_TAGS)),--with results/sigma_star_8_nearest_$(t)) \
	  --out results/rosette_timing_nearest
	for tag in $(ROSETTE_TAGS); do \
	  python3 tests/rosette_timing_table.py results/sigma_star_8_controlled_$$tag results/sigma_star_8_nearest_$$tag; \
	done | tee results/rosette_timing_table.tsv

## Housekeeping

# The README's movie: the quickstart's villus run (σ = 0.25, β−α = 0.8) as
# an animated GIF, from its states every 10 τ (docs/quickstart-villi.gif).
.PHONY: quickstart-movie
quickstart-movie: build ## the README's movie
	./target/release/sweep sweeps/quickstart.toml
	./target/release/classify movie results/quickstart/runs/0e9f4aec4f51bc7f
	cp results/quickstart/runs/0e9f4aec4f51bc7f/movie.gif docs/quickstart-villi.gif

doc: ## the API docs
	$(CARGO) doc --no-deps --workspace

clean: ## cargo clean
	$(CARGO) clean

# Unfinished runs' checkpoints are not kept in git (.gitignore); a machine
# that loses its untracked files loses their progress. Before such a machine
# goes, this stages the checkpoints (and their wall-time records) of the runs
# still in progress, so that a fresh clone resumes them; the runner deletes a
# checkpoint when its run finishes, and the next commit drops it.
.PHONY: keep-progress
keep-progress: ## stage the checkpoints of runs in progress for git
	@files=$$(ls results/*/runs/*/checkpoint.state.json results/*/runs/*/progress.json 2>/dev/null); \
	if [ -n "$$files" ]; then git add -f $$files && echo "staged:" && echo "$$files"; else echo "no run in progress"; fi
