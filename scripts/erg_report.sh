#!/usr/bin/env bash
# Regenerate the committed results/erg/report.html (and results/erg/report/) from the committed
# results, once they are final: refuses while results/erg's tables have uncommitted changes, so
# that the page's provenance ("the tables as committed in <commit>", the commit recorded in
# table1.meta.json, the code's commit) describes exactly what it shows. Then commit the page.
#   scripts/erg_report.sh            (in the environment of the README's first line)
set -euo pipefail
cd "$(dirname "$0")/.."
tables="results/erg/table1.csv results/erg/table2.csv results/erg/outcomes.csv results/erg/table1.meta.json results/erg/hypotheses"
if ! git diff --quiet HEAD -- $tables; then
  echo "erg_report.sh: results/erg has uncommitted changes in its tables; commit them first" >&2
  exit 2
fi
python -m mjxgrasp.cli report results/erg --grasps-dir results/erg/hypotheses --force
