#!/usr/bin/env bash
# Set up a Debian 12 machine for qarmd, build it (Release), and run one of its jobs.
#   scripts/dev.sh run    build, then run qarmd for 10 s in real time on the simulated plant
#   scripts/dev.sh test   build, then run the whole test suite through ctest and a 20 s run of each fuzzer
#   scripts/dev.sh sanitize  the whole suite again under ASan + UBSan, then the threaded
#                         tests under ThreadSanitizer (build/asan, build/tsan; CI runs it)
#   scripts/dev.sh lint   every C++ file against .clang-format, then clang-tidy (.clang-tidy) over
#                         every product source file; fails on any difference or finding (CI runs it)
#   scripts/dev.sh build  build only
# Installs missing Debian packages first (needs root, or sudo).
set -euo pipefail

cd "$(dirname "$0")/.."
root=$(pwd)
build_dir=${QARM_BUILD_DIR:-$root/build/release}

packages=(
  cmake g++ ninja-build pkg-config
  libeigen3-dev liborocos-kdl-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev
  libspdlog-dev libfmt-dev libusb-1.0-0-dev libsystemd-dev libboost-dev
  libgtest-dev libgmock-dev libbenchmark-dev umockdev libumockdev-dev libseccomp-dev
  clang libclang-rt-14-dev clang-format clang-tidy systemd dpkg-dev
  python3 python3-matplotlib python3-numpy
)

install_missing_packages() {
  local missing=()
  for p in "${packages[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  ((${#missing[@]} == 0)) && return 0
  echo "Installing: ${missing[*]}"
  local sudo=""
  [[ $(id -u) -ne 0 ]] && sudo=sudo
  $sudo apt-get update
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y --no-install-recommends "${missing[@]}"
}

# Runs a command and says how long it took: CI's log shows where its time goes.
timed() {
  local label=$1 start=$SECONDS
  shift
  "$@"
  echo "== $label: $((SECONDS - start)) s"
}

build() {
  cmake -S "$root" -B "$build_dir" -G Ninja -DCMAKE_BUILD_TYPE=Release
  timed "build (Release)" cmake --build "$build_dir"
}

case "${1:-run}" in
  run)
    install_missing_packages
    build
    "$build_dir/daemon/qarmd" --config "$root/config/qarmd.yaml" --duration 10 --telemetry "$root/out/qarmd"
    echo "Telemetry and summary: $root/out/qarmd/"
    ;;
  test)
    install_missing_packages
    build
    timed "test suite" ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)"
    # each libFuzzer target (frame decoder, command parser, YAML loaders), a short run
    timed "fuzzers (build and 20 s each)" "$root/scripts/test/fuzz.sh" 20
    ;;
  lint)
    install_missing_packages
    git -C "$root" ls-files '*.cpp' '*.hpp' | (cd "$root" && xargs clang-format --style=file --dry-run --Werror)
    echo "clang-format: every C++ file is formatted"
    tidy_start=$SECONDS
    # clang-tidy reads a compile database made for clang (build/lint; nothing is built).
    cmake -S "$root" -B "$root/build/lint" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
      -DQARM_BUILD_TESTS=OFF -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null
    run-clang-tidy -p "$root/build/lint" -j "$(nproc)" -quiet "^$root/(controller|hal|sim_backend|config)/src/|^$root/daemon/[a-z]+/(src/|[a-z_]+_main.cpp)" \
      2>&1 | sed 's/\x1b\[[0-9;]*m//g' >"$root/build/lint/clang-tidy.log" || {
      grep -E -A3 "(warning|error):" "$root/build/lint/clang-tidy.log" || tail -n 40 "$root/build/lint/clang-tidy.log"
      echo "clang-tidy: findings above (the whole log: build/lint/clang-tidy.log)"
      exit 1
    }
    echo "clang-tidy: no finding in $(grep -c '"file"' "$root/build/lint/compile_commands.json") product source files"
    echo "== clang-tidy: $((SECONDS - tidy_start)) s"
    ;;
  sanitize)
    install_missing_packages
    # AddressSanitizer + UndefinedBehaviorSanitizer (the checks CMakeLists.txt names): every
    # suite (the allocation counter is not built, the sanitizers replace malloc themselves).
    # The libraries at -O1, as ASan's own documentation advises, the test sources and mains at
    # -O0: the compile costs half as much and the suite still finishes; no debug information,
    # which doubles the build on two cores.
    # Left out here, and run by the README's test command: the long grid subsets and the fine
    # reproductions (minutes of the same closed-loop code that the shorter runs cover) and the
    # install and package tests (file layout, no code of ours beyond cmake's), and the sandbox
    # test and the stream examples' test, whose simulated arm runs on the real clock (a sanitized
    # plant cannot be relied on to keep the 2 ms period on a loaded 2-core machine).
    cmake -S "$root" -B "$root/build/asan" -G Ninja -DCMAKE_BUILD_TYPE=Release -DQARM_SANITIZE=address \
      -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG" -DQARM_FRONT_END_OPTIMIZATION=-O0
    timed "build (ASan + UBSan)" cmake --build "$root/build/asan"
    ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      timed "test suite (ASan + UBSan)" ctest --test-dir "$root/build/asan" --output-on-failure -j "$(nproc)" \
        -E "Grid500Hz[.](Shipped|Hardware)|FineReproduction|Install|Package|Sandbox[.]QarmdOnTheSimulatedArm|StreamExamples"
    # ThreadSanitizer: the suites whose tests run threads (the loop, telemetry writer, command
    # thread and their queues, signals, qarmctl, USB through umockdev's handler thread, the
    # loop through the fake HIL board and the fake's control from a test thread).
    # The libraries at -O1 here too (ThreadSanitizer's documentation: -O1 or -O2).
    cmake -S "$root" -B "$root/build/tsan" -G Ninja -DCMAKE_BUILD_TYPE=Release -DQARM_SANITIZE=thread \
      -DCMAKE_CXX_FLAGS_RELEASE="-O1 -DNDEBUG"
    timed "build (TSan)" cmake --build "$root/build/tsan" --target qarmd_tests usb_umockdev_tests hil_tests fake_hil_tests qarmd qarmctl
    TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:suppressions=$root/tests/tsan.supp \
      timed "threaded suites (TSan)" ctest --test-dir "$root/build/tsan" --output-on-failure -j "$(nproc)" \
        -L "qarmd_tests|usb_umockdev_tests|hil_tests|fake_hil_tests" -E "Install|Package|Sandbox|StreamExamples"
    ;;
  build)
    install_missing_packages
    build
    ;;
  *)
    echo "usage: $0 [run|test|lint|sanitize|build]" >&2
    exit 2
    ;;
esac
