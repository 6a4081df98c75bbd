#!/usr/bin/env bash
# The demo pair (a synthetic pair no model trained on) through each initialisation; the summaries
# are what README's demo table is generated from (python reports/tables.py).
#   bash reports/demo/run.sh [network|multistart|adapted|image ...]   (adapted: --init network --adapt, session 14;
#   image: --second-opinion image, session 17's option)
set -euo pipefail
cd "$(dirname "$0")/../.."
MM=${MM:-.venv/bin/mmpartial}
for mode in ${@:-network multistart adapted}; do
  case $mode in
    adapted) args=(--init network --adapt --cache none) ;;   # no cache: the wall time includes the adaptation
    image) args=(--init network --second-opinion image) ;;
    *) args=(--init "$mode") ;;
  esac
  $MM demo "${args[@]}" --out "runs/demo/$mode" --force --quiet
  cp "runs/demo/$mode/summary.json" "reports/demo/$mode.json"
done
