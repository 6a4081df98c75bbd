#!/usr/bin/env bash
# The demo pair (a synthetic pair no model trained on) through each initialisation; the summaries
# are what README's demo table is generated from (python reports/tables.py).
#   bash reports/demo/run.sh [network|multistart ...]
set -euo pipefail
cd "$(dirname "$0")/../.."
MM=${MM:-.venv/bin/mmpartial}
for init in ${@:-network multistart}; do
  $MM demo --init "$init" --out "runs/demo/$init" --force --quiet
  cp "runs/demo/$init/summary.json" "reports/demo/$init.json"
done
