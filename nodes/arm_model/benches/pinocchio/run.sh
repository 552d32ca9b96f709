#!/usr/bin/env bash
# Build pin_bench.cpp against the Pinocchio of the `pin` wheel (cmeel prefix) and run it.
#
#   run.sh URDF [--arm left|right] [--json] [--iters N] [--batches B] [--states S] [--seed K]
#
# Builds (each reported separately; BUILDS="O3 O3-native" selects some):
#   O3         g++ -O3 -DNDEBUG; Pinocchio's templates instantiated and optimised in
#              pin_bench itself; the URDF is parsed with the wheel's libpinocchio_parsers.
#   O3-native  the same plus -march=native. Links none of the wheel's Pinocchio libraries
#              (their Eigen alignment/allocator would not match, see README.md); the model
#              comes as a text archive written by the Python bindings from the same URDF.
#   wheel      -O3 -DNDEBUG -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION: the algorithms run
#              from the wheel's precompiled libpinocchio_default (what Python calls).
# Before timing, each build's results on 16 states are checked against the Python
# bindings (tests/python/pin_bench_verify.py); a mismatch stops the run.
# Environment: PYTHON (interpreter with `pin`; default <repo>/.venv/bin/python made by
# tests/setup.sh if present, else python3), CXX (default g++),
# PIN_BENCH_BUILD_DIR (default <repo>/target/pin_bench).
set -euo pipefail

die() { echo "run.sh: error: $*" >&2; exit 1; }

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../../../.." && pwd)"
# The interpreter with `pin`: $PYTHON, else the repo's .venv (tests/setup.sh), else python3.
if [[ -z "${PYTHON:-}" ]]; then
  if [[ -x "$repo/.venv/bin/python" ]]; then PYTHON="$repo/.venv/bin/python"; else PYTHON=python3; fi
fi
CXX="${CXX:-g++}"
BUILDS="${BUILDS:-O3 O3-native wheel}"

[[ $# -ge 1 ]] || die "usage: run.sh URDF [--arm left|right] [--json] [pin_bench options]"
urdf="$1"; shift
[[ -f "$urdf" ]] || die "URDF '$urdf' not found"
urdf="$(cd "$(dirname "$urdf")" && pwd)/$(basename "$urdf")"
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
[[ -f "$inc/pinocchio/parsers/urdf.hpp" ]] || die "Pinocchio headers missing under $inc (pin wheel incomplete?)"
[[ -f "$inc/eigen3/Eigen/Core" ]] || die "Eigen headers missing under $inc/eigen3 (pip install cmeel-eigen)"
[[ -f "$inc/boost/version.hpp" ]] || die "boost headers missing under $inc (pip install cmeel-boost)"
urdf_inc=""
if [[ -f "$inc/urdfdom_headers/urdf_model/model.h" ]]; then urdf_inc="$inc/urdfdom_headers"
elif [[ -f "$inc/urdf_model/model.h" ]]; then urdf_inc="$inc"
else die "urdfdom headers (urdf_model/model.h) missing under $inc (pip install cmeel-urdfdom-headers)"
fi
for l in pinocchio_default pinocchio_parsers urdfdom_model boost_filesystem boost_serialization; do
  [[ -e "$lib/lib$l.so" ]] || die "library lib$l.so missing under $lib"
done
pin_version="$("$PYTHON" -c 'import pinocchio; print(pinocchio.__version__)')"

# ---- build ----------------------------------------------------------------------------------
build_dir="${PIN_BENCH_BUILD_DIR:-$repo/target/pin_bench}"
mkdir -p "$build_dir"
# The compile definitions of the wheel's pinocchio CMake targets (lib/cmake/pinocchio).
common=(-std=c++17 -O3 -DNDEBUG
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12
  -isystem "$inc" -isystem "$inc/eigen3")
with_urdf=(-DPINOCCHIO_WITH_URDFDOM -isystem "$urdf_inc")
libs_urdf=(-L"$lib" -Wl,-rpath,"$lib" -lpinocchio_parsers -lpinocchio_default -lurdfdom_model
  -lboost_filesystem -lboost_serialization -lpthread)
libs_plain=(-L"$lib" -Wl,-rpath,"$lib" -lboost_serialization -lpthread)

flags_for() {  # the flags that tell the builds apart (shown in the report)
  case "$1" in
    O3) echo "" ;;
    O3-native) echo "-march=native" ;;
    wheel) echo "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION" ;;
    *) die "unknown build '$1' (O3, O3-native, wheel)" ;;
  esac
}

build() {
  local name="$1" out stamp log extra
  local -a args
  extra="$(flags_for "$name")"
  # shellcheck disable=SC2206
  args=("${common[@]}" $extra)
  if [[ "$name" == "O3-native" ]]; then
    args+=(-DPIN_BENCH_NO_URDF "$here/pin_bench.cpp" "${libs_plain[@]}")
  else
    args+=("${with_urdf[@]}" "$here/pin_bench.cpp" "${libs_urdf[@]}")
  fi
  out="$build_dir/pin_bench-$name"
  log="$out.log"
  stamp="$(printf '%s\n' "$CXX" "${args[*]}" "$pin_version" | cat - "$here/pin_bench.cpp" \
    | cksum | cut -d' ' -f1)"
  if [[ -x "$out" && -f "$out.stamp" && "$(cat "$out.stamp")" == "$stamp" ]]; then
    echo "$out"; return
  fi
  echo "run.sh: building $name: $CXX -O3 -DNDEBUG $extra (takes a minute or two)" >&2
  if ! "$CXX" "${args[@]}" -o "$out" > "$log" 2>&1; then
    grep -E "error|fatal" "$log" | head -20 >&2 || true
    die "compiling pin_bench ($name) failed; full log: $log"
  fi
  local nwarn
  nwarn="$(grep -c "warning:" "$log" || true)"
  [[ "$nwarn" -gt 0 ]] && echo "run.sh: $name: $nwarn compiler warnings from the headers (log: $log)" >&2
  echo "$stamp" > "$out.stamp"
  echo "$out"
}

# The model of the builds without the URDF parser: the wheel's own parser, via Python.
model_text="$build_dir/model-$(cksum < "$urdf" | cut -d' ' -f1).txt"
need_text=0
for b in $BUILDS; do [[ "$b" == "O3-native" ]] && need_text=1; done
if [[ $need_text -eq 1 ]]; then
  "$PYTHON" -c 'import sys, pinocchio as pin; pin.buildModelFromUrdf(sys.argv[1]).saveToText(sys.argv[2])' \
    "$urdf" "$model_text" || die "could not write the model text archive from $urdf"
fi

# ---- run ------------------------------------------------------------------------------------
# The timings are only as good as the machine is idle: measure how busy its CPUs are
# (all processes, in cores) over one second before each build's run, and warn.
busy_cores() {
  "$PYTHON" - <<'EOF'
import time
def ticks():
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:]]
    return sum(v), v[3] + v[4]          # total, idle + iowait
with open("/proc/stat") as f:
    ncpu = sum(1 for l in f if l.startswith("cpu") and l[3].isdigit())
t0, i0 = ticks(); time.sleep(1.0); t1, i1 = ticks()
print("%.2f" % (ncpu * (1.0 - (i1 - i0) / max(1, t1 - t0))))
EOF
}
warn_if_busy() {  # $1 = build name; prints the busy figure
  local busy
  busy="$(busy_cores)"
  if "$PYTHON" -c "import sys; sys.exit(0 if float(sys.argv[1]) >= 0.3 else 1)" "$busy"; then
    echo "run.sh: warning: other processes kept $busy CPU cores busy just before the $1 run; timings may be inflated" >&2
  fi
  echo "$busy"
}
outputs=()
for b in $BUILDS; do
  exe="$(build "$b")"
  if [[ "$b" == "O3-native" ]]; then input=(--model-text "$model_text"); else input=("$urdf"); fi
  # Check this build's numbers against the Python bindings before timing it.
  "$exe" "${input[@]}" --arm "$arm" --verify 16 \
    | "$PYTHON" "$verify_py" --urdf "$urdf" --arm "$arm" \
    || die "pin_bench ($b) disagrees with Pinocchio's Python bindings (or crashed); not timing it"
  busy="$(warn_if_busy "$b")"
  if [[ $json -eq 1 ]]; then
    outputs+=("$("$exe" "${input[@]}" --label "$b" "$@" | "$PYTHON" -c '
import json, sys; d = json.load(sys.stdin); d["busy_cores_before"] = float(sys.argv[1]); print(json.dumps(d))
' "$busy")") || die "pin_bench ($b) failed"
  else
    echo "## build $b (g++ -O3 -DNDEBUG $(flags_for "$b"))"
    "$exe" "${input[@]}" --label "$b" "$@" || die "pin_bench ($b) failed"
  fi
done

if [[ $json -eq 1 ]]; then
  printf '%s\n' "${outputs[@]}" | "$PYTHON" -c '
import json, os, platform, sys
runs = [json.loads(l) for l in sys.stdin if l.strip()]
cpu = ""
try:
    for line in open("/proc/cpuinfo"):
        if line.startswith("model name"):
            cpu = line.split(":", 1)[1].strip(); break
except OSError:
    pass
print(json.dumps({"urdf": sys.argv[1], "machine": platform.machine(), "cpu": cpu,
                  "cpus": os.cpu_count(), "builds": runs}, indent=1))
' "$urdf"
fi
