#!/usr/bin/env bash
# Fuzz brakeval's readers of hostile input with cargo fuzz (libFuzzer, AddressSanitizer).
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET]        (default 60; run by hand, CI replays the finds)
#   FUZZ_TARGETS="mcap_ingest protobuf" scripts/fuzz.sh 600     (some targets only)
#
# What it does:
#   1. installs what a fresh machine lacks: a nightly toolchain (rustup) and cargo-fuzz (pinned,
#      --locked);
#   2. builds every target of fuzz/ once (release, debug assertions and overflow checks on, ASan);
#   3. writes the seed corpus into fuzz/corpus/TARGET/ from tests/fixtures/ and short simulated
#      logs (examples/fuzz_corpus.rs); inputs found by earlier runs stay there;
#   4. runs each target for SECONDS_PER_TARGET on its corpus and on the inputs kept as regression
#      tests in tests/fixtures/fuzz/TARGET/.
#
# Targets (fuzz/src/lib.rs): mcap_ingest, mdf4_ingest, csv_ingest, vbo_ingest (whole logs read as
# `brakeval metrics` reads them, then measured; vbo_ingest also as `brakeval inspect` reads one),
# mcap_inspect (as `brakeval inspect` reads one), mapping (mapping
# files), params (simulator parameter files, then a short simulation), ros2_cdr and protobuf (a
# decoder with schema, field paths and message from the input), ros2_message and protobuf_message
# (messages decoded with the fixtures' valid schemas).
#
# Exit status: 0 when no target found anything; 1 when one crashed (a panic, an ASan report), leaked,
# timed out or ran out of memory: the input that did it is in fuzz/artifacts/TARGET/, and the
# summary at the end says how to reproduce it. A new reproducer is fixed in the library and kept in
# tests/fixtures/fuzz/TARGET/, where tests/fuzz_regressions.rs replays it in `cargo test --release`.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
if ! [[ $seconds =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: scripts/fuzz.sh [SECONDS_PER_TARGET]   (a whole number of seconds, default 60)" >&2
  exit 2
fi
toolchain=${FUZZ_TOOLCHAIN:-nightly}
cargo_fuzz_version=0.13.2

# Memory. The project's rule: peak memory on any hostile input stays under 256 MB.
# - -malloc_limit_mb=256: any single allocation over 256 MB is an OOM, reported with the stack of
#   the allocation (libFuzzer's malloc hooks, which ASan provides).
# - -rss_limit_mb: the whole process, whose RSS under ASan is more than the program's own memory:
#   the shadow memory (1/8 of what is touched: 32 MB for 256 MB), redzones around allocations, the
#   quarantine of freed memory (capped below at 64 MB instead of ASan's default 256 MB), the fuzz
#   binary with its fixtures and libFuzzer's in-memory corpus. A target idles at about 105 MB once
#   its seeds are loaded and grows to 160-200 MB as its corpus grows over 10 minutes. 512 MB thus
#   leaves about 256 MB (and its shadow) for what one input makes the program hold: past it, the
#   program holds more than the rule allows.
malloc_limit_mb=256
rss_limit_mb=512
export ASAN_OPTIONS=${ASAN_OPTIONS:-quarantine_size_mb=64:detect_leaks=1}
# A single input taking longer than this (seconds) is a hang: the logs fuzzed are a few hundred KB
# at most and are read in milliseconds.
timeout_s=10

# 1. Tools.
command -v rustup >/dev/null || { echo "rustup is required (https://rustup.rs)" >&2; exit 2; }
if ! rustup run "$toolchain" rustc --version >/dev/null 2>&1; then
  echo "== installing the $toolchain toolchain"
  rustup toolchain install "$toolchain" --profile minimal
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "== installing cargo-fuzz $cargo_fuzz_version"
  cargo install cargo-fuzz --version "$cargo_fuzz_version" --locked
fi
echo "== $(rustup run "$toolchain" rustc --version), $(cargo fuzz --version)"

targets=${FUZZ_TARGETS:-$(cargo +"$toolchain" fuzz list)}

# 2. Build once.
start=$(date +%s)
cargo +"$toolchain" fuzz build
echo "== fuzz targets built in $(( $(date +%s) - start )) s"

# 3. Seed corpus.
cargo run --release --quiet --example fuzz_corpus -- fuzz/corpus

# 4. Fuzz.
failed=()
reproducers=()
for target in $targets; do
  mkdir -p "fuzz/corpus/$target" "fuzz/artifacts/$target"
  corpora=("fuzz/corpus/$target")
  if [[ -d tests/fixtures/fuzz/$target ]]; then corpora+=("tests/fixtures/fuzz/$target"); fi
  before=$(ls "fuzz/artifacts/$target")
  echo "== $target: ${seconds} s"
  status=0
  cargo +"$toolchain" fuzz run "$target" "${corpora[@]}" -- \
    -max_total_time="$seconds" -timeout="$timeout_s" \
    -malloc_limit_mb="$malloc_limit_mb" -rss_limit_mb="$rss_limit_mb" \
    -print_final_stats=1 2>&1 | tee "fuzz/artifacts/$target.log" || status=$?
  # libFuzzer names what it found crash-, leak-, timeout- or oom-<sha1>.
  new=$(comm -13 <(echo "$before") <(ls "fuzz/artifacts/$target") | grep -E '^(crash|leak|timeout|oom)-' || true)
  if (( status != 0 )) || [[ -n $new ]]; then
    failed+=("$target")
    for file in $new; do reproducers+=("$target/$file"); done
  fi
done

echo
if (( ${#failed[@]} == 0 )); then
  echo "== fuzzing found nothing: ${seconds} s on each of:" $targets
  exit 0
fi
echo "== fuzzing FAILED on: ${failed[*]} (logs: fuzz/artifacts/TARGET.log)"
for found in "${reproducers[@]}"; do
  echo "   fuzz/artifacts/$found"
  echo "     reproduce with: cargo +$toolchain fuzz run ${found%%/*} fuzz/artifacts/$found"
done
exit 1
