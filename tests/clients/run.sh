#!/usr/bin/env bash
# The Python clients of the outputs, on a fresh quickstart: polars and pandas
# read its tables (check_tables.py), VTK reads a run's ParaView files
# (check_vtk.py), and the notebook-style example draws its figures. The
# packages (requirements.txt) go into target/clients-venv from PyPI. Where
# Python is missing the checks are skipped, said, and not failed.
#   usage: tests/clients/run.sh BIN_DIR   (e.g. target/release)
set -euo pipefail
bin=${1:?usage: run.sh BIN_DIR}
here=$(cd "$(dirname "$0")" && pwd)
if ! command -v python3 >/dev/null || ! python3 -m venv --help >/dev/null 2>&1; then
  echo "clients: SKIPPED: no python3 with venv on this machine; the polars, pandas and VTK checks did not run"
  exit 0
fi
venv=target/clients-venv
test -x "$venv/bin/python" || python3 -m venv "$venv"
"$venv/bin/pip" install -q --disable-pip-version-check -r "$here/requirements.txt"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin/sweep" sweeps/quickstart.toml --out "$out/quickstart" > "$out/sweep.log" 2>&1 || { cat "$out/sweep.log"; exit 1; }
"$venv/bin/python" "$here/check_tables.py" "$out/quickstart"
# The villus run (σ = 0.25, β−α = 0.8) as ParaView reads it.
run=$(awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) { if ($i == "sigma") s = i; if ($i == "beta_minus_alpha") d = i } next }
               $s == 0.25 && $d == 0.8 { print $1 }' "$out/quickstart/summary.csv")
test -n "$run"
"$bin/classify" vtk "$out/quickstart/runs/$run"
"$bin/sweep" inspect "$out/quickstart/runs/$run/final.state.json" > "$out/inspect.json"
"$venv/bin/python" "$here/check_vtk.py" "$out/quickstart/runs/$run" "$out/inspect.json"
"$venv/bin/python" examples/quickstart_tables.py "$out/quickstart" --out "$out/figures" > /dev/null
test -s "$out/figures/delta_z.png" && test -s "$out/figures/diagram.png"
echo "clients: passed (tables, ParaView files and the example)"
