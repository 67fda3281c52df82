#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan) and runs each for SECONDS (default 30)
# from its corpus kept in tests/fuzz/corpus/TARGET:
#   frame_decoder    the USB frame decoder (hal/src/qflex_protocol.cpp)
#   command_request  the command socket's request parser (daemon/protocol/src/command_protocol.cpp)
#   config_loader    the YAML loaders of config/ (robot, gains, trajectory, scenario, qarmd.yaml)
# New inputs go to a scratch directory; `--keep` merges the interesting ones into the kept
# corpus. A crash leaves its input in build/fuzz/ and a non-zero exit status.
#   scripts/test/fuzz.sh [SECONDS] [TARGET|all] [--keep]
set -euo pipefail
cd "$(dirname "$0")/../.."
seconds=${1:-30}
which=${2:-all}
keep=${3:-}
targets=(frame_decoder command_request config_loader)
[[ $which == all ]] || targets=("$which")
# The whole fuzz tree is instrumented, so the libraries a target links are covered too.
# Line tables only: a crash's stack still names file and line, without full debug information's build time.
cmake -S . -B build/fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link,address,undefined -gline-tables-only" \
  -DQARM_FUZZ=ON -DQARM_BUILD_TESTS=OFF >/dev/null
for target in "${targets[@]}"; do
  cmake --build build/fuzz --target "qarm_${target}_fuzz"
done
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
for target in "${targets[@]}"; do
  corpus=tests/fuzz/corpus/$target
  mkdir -p "$scratch/$target"
  echo "== $target: ${seconds} s from $corpus"
  build/fuzz/tests/fuzz/qarm_${target}_fuzz -max_total_time="$seconds" -print_final_stats=1 \
    -artifact_prefix=build/fuzz/ "$scratch/$target" "$corpus"
  if [[ $keep == --keep ]]; then
    build/fuzz/tests/fuzz/qarm_${target}_fuzz -merge=1 "$corpus" "$scratch/$target"
  fi
done
