#!/usr/bin/env bash
# Choices that know their risk (issue 33): the graded study (`trainer graded`, the surrogate's
# conformal margin and the risk filter under every learned chooser) on a poorer track than the
# printed one (the levels 0 .. 1 and 2 and 3 x Av) on the hold-out seeds 1001-1002, and on the
# confirmation seeds 2001-2002 (never chosen on) both for the study's own levels and for the
# poorer track. The study's own levels on the hold-out seeds are `trainer reproduce`'s
# results/graded/. Writes results/risk/{poorer,confirmation,poorer-confirmation}/graded/ (the
# passage tables there are not kept in git; the sections, summaries and figures are).
# Usage: bash scripts/graded-risk.sh     (about 8 minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p maglev-trainer
trainer=target/release/trainer
POORER="0,0.01,0.03,0.1,0.3,1,2,3"
"$trainer" graded --levels "$POORER" --results results/risk/poorer --artifacts runs/risk/poorer
"$trainer" graded --seeds 2001,2002 --results results/risk/confirmation --artifacts runs/risk/confirmation
"$trainer" graded --levels "$POORER" --seeds 2001,2002 --results results/risk/poorer-confirmation \
  --artifacts runs/risk/poorer-confirmation
