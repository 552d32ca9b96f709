#!/usr/bin/env bash
# Build pin_bench.cpp against the Pinocchio of the `pin` wheel (cmeel prefix) and run it.
#
#   run.sh URDF [--arm left|right] [--json] [--iters N] [--batches B] [--states S] [--seed K]
#
# Builds (each reported separately):
#   O3         g++ -O3 -DNDEBUG: Pinocchio's templates instantiated in pin_bench itself
#   O3-native  the same plus -march=native (and -DEIGEN_MAX_ALIGN_BYTES=16, see README)
#   wheel      -O3 -DNDEBUG with PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION: the algorithms
#              run from the wheel's precompiled libpinocchio_default (what Python calls)
# BUILDS="O3 O3-native" selects builds. PYTHON selects the interpreter that has `pin`.
# Before timing, each build's results on 16 states are checked against the Python
# bindings (tests/python/pin_bench_verify.py); a mismatch stops the run.
# Binaries go to $PIN_BENCH_BUILD_DIR, default <repo>/target/pin_bench.
set -euo pipefail

die() { echo "run.sh: error: $*" >&2; exit 1; }

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../../../.." && pwd)"
PYTHON="${PYTHON:-python3}"
CXX="${CXX:-g++}"
BUILDS="${BUILDS:-O3 O3-native wheel}"

[[ $# -ge 1 ]] || die "usage: run.sh URDF [--arm left|right] [--json] [pin_bench options]"
urdf="$1"; shift
[[ -f "$urdf" ]] || die "URDF '$urdf' not found"
json=0
arm=left
prev=""
for a in "$@"; do
  [[ "$a" == "--json" ]] && json=1
  [[ "$prev" == "--arm" ]] && arm="$a"
  prev="$a"
done
verify_py="$repo/tests/python/pin_bench_verify.py"
[[ -f "$verify_py" ]] || die "$verify_py missing"

command -v "$PYTHON" >/dev/null || die "'$PYTHON' not found (set PYTHON)"
command -v "$CXX" >/dev/null || die "'$CXX' not found (set CXX)"

# ---- locate the cmeel prefix of the pin wheel ---------------------------------------------
prefix="$("$PYTHON" - <<'EOF'
import os, sys, sysconfig
cands = []
try:
    import pinocchio
    d = os.path.dirname(os.path.abspath(pinocchio.__file__))
    while d != os.path.dirname(d):          # walk up to .../cmeel.prefix
        cands.append(d)
        d = os.path.dirname(d)
except ImportError as e:
    print(f"cannot import pinocchio: {e}", file=sys.stderr)
try:
    import cmeel.consts
    cands.append(os.path.join(sysconfig.get_paths()["purelib"], cmeel.consts.CMEEL_PREFIX))
except ImportError:
    pass
for c in cands:
    if os.path.isfile(os.path.join(c, "include", "pinocchio", "config.hpp")):
        print(c)
        sys.exit(0)
sys.exit(1)
EOF
)" || die "no Pinocchio C++ headers found via $PYTHON (pip install -r tests/python/requirements.txt)"

inc="$prefix/include"
lib="$prefix/lib"
[[ -f "$inc/pinocchio/parsers/urdf.hpp" ]] || die "pinocchio headers missing under $inc (pin wheel incomplete?)"
[[ -f "$inc/eigen3/Eigen/Core" ]] || die "Eigen headers missing under $inc/eigen3 (pip install cmeel-eigen)"
[[ -f "$inc/boost/version.hpp" ]] || die "boost headers missing under $inc (pip install cmeel-boost)"
[[ -f "$inc/urdf_model/model.h" || -f "$inc/urdfdom_headers/urdf_model/model.h" ]] \
  || die "urdfdom headers missing under $inc (pip install cmeel-urdfdom)"
for l in pinocchio_default pinocchio_parsers urdfdom_model boost_filesystem boost_serialization; do
  [[ -e "$lib/lib$l.so" ]] || die "library lib$l.so missing under $lib"
done
pin_version="$("$PYTHON" -c 'import pinocchio; print(pinocchio.__version__)')"

# ---- build ----------------------------------------------------------------------------------
build_dir="${PIN_BENCH_BUILD_DIR:-$repo/target/pin_bench}"
mkdir -p "$build_dir"
common=(-std=c++17 -O3 -DNDEBUG
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12
  -DPINOCCHIO_WITH_URDFDOM
  -isystem "$inc" -isystem "$inc/eigen3" -isystem "$inc/pinocchio/deprecated")
[[ -d "$inc/urdfdom_headers" ]] && common+=(-isystem "$inc/urdfdom_headers")
libs=(-L"$lib" -Wl,-rpath,"$lib"
  -lpinocchio_parsers -lpinocchio_default -lurdfdom_model
  -lboost_filesystem -lboost_serialization -lpthread)

flags_for() {
  case "$1" in
    O3) echo "" ;;
    # -march=native on a wider-SIMD CPU would raise Eigen's alignment to 32/64 bytes and
    # change the layout of Model/Data relative to the wheel's libraries, which build
    # the model from the URDF; cap it at 16 bytes (the wheel's) to keep the ABI.
    O3-native) echo "-march=native -DEIGEN_MAX_ALIGN_BYTES=16" ;;
    wheel) echo "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION" ;;
    *) die "unknown build '$1' (O3, O3-native, wheel)" ;;
  esac
}

build() {
  local name="$1" extra out stamp
  extra="$(flags_for "$name")"
  out="$build_dir/pin_bench-$name"
  stamp="$(printf '%s\n' "$CXX" "${common[*]}" "$extra" "${libs[*]}" "$pin_version" \
    | cat - "$here/pin_bench.cpp" | cksum | cut -d' ' -f1)"
  if [[ -x "$out" && -f "$out.stamp" && "$(cat "$out.stamp")" == "$stamp" ]]; then
    echo "$out"; return
  fi
  echo "run.sh: building $name: $CXX -O3 -DNDEBUG $extra" >&2
  # shellcheck disable=SC2086
  "$CXX" "${common[@]}" $extra "$here/pin_bench.cpp" -o "$out" "${libs[@]}" \
    || die "compiling pin_bench ($name) failed"
  echo "$stamp" > "$out.stamp"
  echo "$out"
}

# ---- run ------------------------------------------------------------------------------------
# The timings are only as good as the machine is idle: say so when it is not.
load="$("$PYTHON" -c 'import os; print("%.2f" % os.getloadavg()[0])')"
if "$PYTHON" -c "import sys; sys.exit(0 if float('$load') >= 0.5 else 1)"; then
  echo "run.sh: warning: 1-minute load average is $load; timings may be inflated" >&2
fi
outputs=()
for b in $BUILDS; do
  exe="$(build "$b")"
  # Check this build's numbers against the Python bindings before timing it.
  "$exe" "$urdf" --arm "$arm" --verify 16 | "$PYTHON" "$verify_py" --urdf "$urdf" --arm "$arm" \
    || die "pin_bench ($b) disagrees with Pinocchio's Python bindings; not timing it"
  if [[ $json -eq 1 ]]; then
    outputs+=("$("$exe" "$urdf" --label "$b" "$@")") || die "pin_bench ($b) failed"
  else
    echo "## build $b (g++ -O3 -DNDEBUG $(flags_for "$b"))"
    "$exe" "$urdf" --label "$b" "$@" || die "pin_bench ($b) failed"
  fi
done

if [[ $json -eq 1 ]]; then
  printf '%s\n' "${outputs[@]}" | "$PYTHON" -c '
import json, platform, sys
runs = [json.loads(l) for l in sys.stdin if l.strip()]
cpu = ""
try:
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip(); break
except OSError:
    pass
print(json.dumps({"machine": platform.machine(), "cpu": cpu,
                  "load_average_1min": float(sys.argv[1]), "builds": runs}, indent=1))
' "$load"
fi
