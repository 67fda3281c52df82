#!/usr/bin/env bash
# Builds the libFuzzer target for the USB frame decoder with clang (ASan + UBSan) and runs it
# for SECONDS (default 30) from the corpus kept in tests/fuzz/corpus/frame_decoder. New inputs
# go to a scratch directory; `--keep` merges the interesting ones into the kept corpus. A crash
# leaves its input in build/fuzz/ and a non-zero exit status.
#   scripts/fuzz.sh [SECONDS] [--keep]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-30}
corpus=tests/fuzz/corpus/frame_decoder
cmake -S . -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DQARM_FUZZ=ON -DQARM_BUILD_TESTS=OFF >/dev/null
cmake --build build/fuzz --target qarm_frame_decoder_fuzz
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
build/fuzz/tests/fuzz/qarm_frame_decoder_fuzz -max_total_time="$seconds" -print_final_stats=1 \
  -artifact_prefix=build/fuzz/ "$scratch" "$corpus"
if [[ ${2:-} == --keep ]]; then
  build/fuzz/tests/fuzz/qarm_frame_decoder_fuzz -merge=1 "$corpus" "$scratch"
fi
