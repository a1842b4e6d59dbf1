#!/usr/bin/env bash
# The README's main command into a scratch folder, checked: four runs done,
# one labelled row per grid point in the diagram, a state that `sweep
# inspect` reads, and every output identical to the committed digests.
#   usage: tests/quickstart/run.sh BIN_DIR   (e.g. target/release)
set -euo pipefail
bin=${1:?usage: run.sh BIN_DIR}
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin/sweep" sweeps/quickstart.toml --out "$out/quickstart"
test "$(grep -c ',done,' "$out/quickstart/summary.csv")" -eq 4
test "$(grep -c -E ',(flat|longitudinal|herringbone|labyrinth|previlli|villi|precrypts|crypts),' "$out/quickstart/diagram.csv")" -eq 4
test -s "$out/quickstart/diagram.png"
state=$(ls "$out"/quickstart/runs/*/final.state.json | head -n 1)
"$bin/sweep" inspect "$state" > "$out/inspect.json"
grep -q '"n_cells": 144' "$out/inspect.json"
bash "$here/check.sh" "$out/quickstart"
