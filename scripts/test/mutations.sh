#!/usr/bin/env bash
# Plants each of the known wrong laws in the source, rebuilds the controller tests (Release,
# build/release) and checks that at least one test fails; restores the source afterwards.
# Usage: scripts/test/mutations.sh   (after ./scripts/dev.sh build)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="$root/build/release"
# Every file a mutation plants in, saved once and restored after each round and at exit.
files=(controller/src/ppc_controller.cpp controller/src/envelope_start.cpp)
saved="$(mktemp -d)"
for f in "${files[@]}"; do cp "$root/$f" "$saved/$(basename "$f")"; done
restore() { for f in "${files[@]}"; do cp "$saved/$(basename "$f")" "$root/$f"; done; }
trap 'restore; rm -rf "$saved"' EXIT

# name | sed expression | file (default controller/src/ppc_controller.cpp); each must change
# its file, and a round recompiles that file alone and relinks the tests.
mutations=(
  "(24) without Omega_2, implicit Euler and exponential|s/const double drive = g.kd \* d.omega2 \* d.z2;/const double drive = g.kd * d.z2;/"
  "(24) without Omega_2, explicit Euler|s/adaptive_law_rate(g.kd, g.bd, d.omega2, d.z2/adaptive_law_rate(g.kd, g.bd, 1.0, d.z2/"
  "B_d five times too large, explicit Euler|s/adaptive_law_rate(g.kd, g.bd,/adaptive_law_rate(g.kd, 5.0 * g.bd,/"
  "B_d five times too large, implicit Euler|s/(1.0 + period \* g.bd)/(1.0 + period * 5.0 * g.bd)/"
  "B_d five times too large, exponential|s/std::exp(-g.bd \* period)/std::exp(-5.0 * g.bd * period)/"
  "consistent prediction's denominator sign|s/const double denominator = d.omega2 - a1;/const double denominator = d.omega2 + a1;/"
  "the slewed demand's rate with its sign flipped|s/rate = std::copysign(limit, change);/rate = -std::copysign(limit, change);/"
  "the start's velocity room taken as c_2 instead of rho c_2|s/velocity_room_rad_s = rho \* c2 - /velocity_room_rad_s = c2 - /|controller/src/envelope_start.cpp"
  "the start's acceleration room not used by the law until T_p|s/if (start > 0.0 \&\& t_s/if (false \&\& start > 0.0 \&\& t_s/"
  "the reference's drift at the start ignored by the planner|s/const double w = start.drift_rad_s;/const double w = 0.0;/|controller/src/envelope_start.cpp"
  "the law handed the plan's share of the room instead of the whole|s/acceleration_room_rad_s2 \/ kStartAccelerationShare/acceleration_room_rad_s2/|controller/src/envelope_start.cpp"
)

survived=0
for m in "${mutations[@]}"; do
  IFS='|' read -r name expression file <<<"$m"
  file="$root/${file:-controller/src/ppc_controller.cpp}"
  restore
  sed -i "$expression" "$file"
  if cmp -s "$file" "$saved/$(basename "$file")"; then
    echo "mutation '$name' did not apply: the source changed, update this script" >&2
    exit 2
  fi
  cmake --build "$build" --target controller_tests >/dev/null
  output=$("$build/tests/controller_tests" 2>&1 || true)
  failed=$(grep -E '^\[  FAILED  \] [A-Za-z]+\.[A-Za-z]+$' <<<"$output" | sed 's/\[  FAILED  \] //' | paste -sd' ' || true)
  if [ -n "$failed" ]; then
    echo "caught:   $name  by  $failed"
  else
    echo "SURVIVED: $name"
    survived=$((survived + 1))
  fi
done
restore
cmake --build "$build" --target controller_tests >/dev/null
exit "$survived"
