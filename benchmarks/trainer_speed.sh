#!/usr/bin/env bash
# Wall-clock figures of the trainer's heavy commands (issue targets: database < 15 s, BPN < 60 s).
# Usage: bash benchmarks/trainer_speed.sh   (builds the release binary first; run on an idle machine)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p maglev-trainer
out=$(mktemp -d)
bin=target/release/trainer
t0=$(date +%s.%N); $bin database --out "$out/database.csv" 2>&1 | tail -1; t1=$(date +%s.%N)
echo "database (2040 runs): $(awk "BEGIN{printf \"%.2f\", $t1 - $t0}") s wall"
t0=$(date +%s.%N); $bin bpn --database "$out/database.csv" --out "$out/bpn" 2>&1 | tail -3; t1=$(date +%s.%N)
echo "bpn (two protocols + final fit, 1000 epochs each): $(awk "BEGIN{printf \"%.2f\", $t1 - $t0}") s wall"
rm -rf "$out"
