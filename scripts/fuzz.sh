#!/usr/bin/env bash
# Builds the readers' libFuzzer harnesses with clang (ASan + UBSan) in build-fuzz/ and runs
# each on a seed corpus generated from tests/corpus, with a dictionary of header keywords.
#   bash scripts/fuzz.sh                 # 15 s each (what CI runs)
#   bash scripts/fuzz.sh --seconds 600   # longer
#   bash scripts/fuzz.sh --runs 1000000  # a fixed number of executions each
# Exits non-zero when a harness finds a crash, a sanitizer report or a hang (> 10 s on one
# input); the reproducer is left in build-fuzz/findings/.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${HEAD_RECON_FUZZ_BUILD_DIR:-$here/build-fuzz}"
# A fixed seed: the same build explores the same inputs on every run, so CI cannot turn red by
# chance; longer runs (--seconds, --runs) draw new seeds.
limit=(-max_total_time=15 -seed=1)
case "${1:-}" in
  --seconds) limit=(-max_total_time="$2") ;;
  --runs) limit=(-runs="$2") ;;
  "") ;;
  *) echo "usage: $0 [--seconds N | --runs N]" >&2; exit 2 ;;
esac
command -v clang++ >/dev/null || { echo "fuzz: clang++ not found (apt-get install clang)" >&2; exit 1; }
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DHEAD_RECON_BUILD_FUZZERS=ON -DHEAD_RECON_BUILD_TESTS=OFF -DHEAD_RECON_BUILD_PYTHON=OFF \
  -DHEAD_RECON_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$build" -j 2 --target fuzzers
seeds="$build/fuzz_seeds"
rm -rf "$seeds"
/usr/bin/python3 "$here/tests/fuzz/make_seeds.py" "$seeds" >/dev/null
mkdir -p "$build/findings"
status=0
for harness in ply obj stl off xyz landmarks template; do
  dict="$here/tests/fuzz/$harness.dict"
  [ -f "$dict" ] || dict="$here/tests/fuzz/json.dict"
  corpus="$build/fuzz_corpus/$harness"
  mkdir -p "$corpus"
  log="$build/findings/$harness.log"
  if "$build/tests/fuzz/fuzz_$harness" "$corpus" "$seeds/$harness" -dict="$dict" "${limit[@]}" \
      -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
      -artifact_prefix="$build/findings/$harness-" > "$log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
    cov=$(grep -o 'cov: [0-9]* ft: [0-9]*' "$log" | tail -1 || true)
    seconds=$(grep -o 'Done [0-9]* runs in [0-9]* second' "$log" | grep -o '[0-9]* second' || echo "? second")
    echo "fuzz: $harness: $runs executions in ${seconds}s, $cov, no findings"
  else
    echo "fuzz: $harness: FINDING (log: $log)" >&2
    tail -30 "$log" >&2
    status=1
  fi
done
exit $status
