# Shared helpers of the package tests (sourced). Arguments of every test:
#   SRC GENERATOR CXX [LAUNCHER]   (the source tree, CMake generator, C++ compiler, compiler launcher)
# The consumer project is tests/package/consumer; it is configured with this project's compiler
# and generator and WITHOUT -march=native (each test sets CMAKE_CXX_FLAGS explicitly, so no
# environment CXXFLAGS can add it), while the tsobs libraries are compiled with it
# (TSOBS_NATIVE_ARCH, the default): the mixed build of issue 19 item 5.
SRC=$1
GENERATOR=$2
CXX=$3
LAUNCHER=${4:-}
FAILS=0
PASSES=0
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
CONSUMER_SRC=$SRC/tests/package/consumer
# The model the consumer designs: the FJRM in twist coordinates, dmvt, max-alpha (README).
MODEL=$SRC/examples/fjrm-twist.json
GAINS=$SRC/examples/fjrm-twist.gains.json  # its committed design (the regression tests' gains file)
JOBS=2
CMAKE_COMMON=(-G "$GENERATOR" -DCMAKE_CXX_COMPILER="$CXX" -DCMAKE_BUILD_TYPE=Release -DCMAKE_EXPORT_COMPILE_COMMANDS=ON)
if [ -n "$LAUNCHER" ]; then CMAKE_COMMON+=(-DCMAKE_CXX_COMPILER_LAUNCHER="$LAUNCHER"); fi

check() {
  local what=$1; shift
  if "$@"; then PASSES=$((PASSES + 1)); else echo "FAIL: $what"; FAILS=$((FAILS + 1)); fi
}

# lacks PATTERN TEXT: TEXT has no line matching the grep pattern.
lacks() { ! grep -q -- "$1" <<<"$2"; }
# lacks_file STRING FILE...: no FILE contains STRING (fixed string).
lacks_file() { local s=$1; shift; ! grep -qF -- "$s" "$@"; }

# step NAME LOG CMD...: runs CMD with its output in LOG, prints the time it took; a failure
# prints the log's end and counts.
step() {
  local name=$1 log=$2; shift 2
  local t0 t1 rc
  t0=$(date +%s%N)
  "$@" >"$log" 2>&1; rc=$?
  t1=$(date +%s%N)
  local ds=$(((t1 - t0) / 100000000))
  echo "$name: exit $rc, $((ds / 10)).$((ds % 10)) s"
  if [ "$rc" -ne 0 ]; then echo "FAIL: $name"; tail -n 40 "$log"; FAILS=$((FAILS + 1)); return 1; fi
  PASSES=$((PASSES + 1))
}

# compile_flags BUILD_DIR FILE_PATTERN: the compile command of the first source matching the
# pattern in the build's compile_commands.json.
compile_flags() {
  jq -r --arg pat "$2" '[.[] | select(.file | test($pat))][0].command // ""' "$1/compile_commands.json"
}

# run_consumer NAME BINARY [ARG...]: runs the consumer on MODEL (and ARGs); it must exit 0 and
# print its success line (CONSUMER_OK, default: the pipeline consumer's).
run_consumer() {
  local name=$1 bin=$2
  shift 2
  local ok=${CONSUMER_OK:-consumer: verified and proved}
  step "$name: run on $(basename "$MODEL")" "$TMP/$name.run.log" "$bin" "$MODEL" "$@" || return
  cat "$TMP/$name.run.log"
  check "$name: $ok" grep -qxF "$ok" "$TMP/$name.run.log"
}

finish() {
  echo "$PASSES passed, $FAILS failed"
  [ "$FAILS" -eq 0 ]
}
