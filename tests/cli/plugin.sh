#!/usr/bin/env bash
# The ipopt backend is a plugin loaded on first use (synth/src/plugin_abi.hpp, docs/design.md §9):
#  - the program does not link Ipopt (the point: its start-up is not paid by the default path);
#  - --backend ipopt finds the build's plugin by itself and designs;
#  - TSOBS_PLUGIN_DIR, when set, is the only place looked in: a directory without the plugin, a
#    file that is not a shared library and a plugin of another build
#    (tests/plugin/foreign_plugin.cpp) are each a clear error ("error", not "internal error")
#    naming the file and why, exit 3, and nothing is written: an existing gains file stays as it
#    was;
#  - the barrier needs no plugin, wherever TSOBS_PLUGIN_DIR points.
source "$(dirname "$0")/lib.bash" "$@"
BUILD=$(dirname "$TSOBS")
REAL=$BUILD/lib/tsobs
FOREIGN=$BUILD/tests/foreign-plugin
MODEL=$SRC/examples/two-rule.json
lacks_needed() { ! grep -qiE 'ipopt|mumps' <<<"$1"; }

needed=$(readelf -d "$TSOBS" 2>/dev/null | grep NEEDED)
check "tsobs does not link Ipopt or MUMPS ($(grep -c NEEDED <<<"$needed") shared libraries)" \
  lacks_needed "$needed"
check "the build's plugin is in $REAL" [ -f "$REAL/libtsobs_ipopt.so" ]
check "the foreign test plugin is in $FOREIGN" [ -f "$FOREIGN/libtsobs_ipopt.so" ]

expect_exit 0 "verdict: verified" -- "$TSOBS" design "$MODEL" -c nominal --backend ipopt --output "$TMP/g.json"
check "--backend ipopt wrote its gains file" [ -f "$TMP/g.json" ]
cp "$TMP/g.json" "$TMP/keep.json"

mkdir -p "$TMP/empty" "$TMP/garbage"
echo "not a shared library" >"$TMP/garbage/libtsobs_ipopt.so"
TSOBS_PLUGIN_DIR=$TMP/empty expect_exit 3 "$TMP/empty/libtsobs_ipopt.so: not there" -- \
  "$TSOBS" design "$MODEL" -c nominal --backend ipopt --output "$TMP/keep.json"
TSOBS_PLUGIN_DIR=$TMP/empty expect_exit 3 "tsobs design: error: backend 'ipopt' is not available" -- \
  "$TSOBS" design "$MODEL" -c nominal --backend ipopt --output "$TMP/new.json"
TSOBS_PLUGIN_DIR=$TMP/garbage expect_exit 3 "$TMP/garbage/libtsobs_ipopt.so:" -- \
  "$TSOBS" design "$MODEL" -c nominal --backend ipopt --output "$TMP/keep.json"
TSOBS_PLUGIN_DIR=$FOREIGN expect_exit 3 "made by another tsobs build (build id foreign-build" -- \
  "$TSOBS" design "$MODEL" -c nominal --backend ipopt --output "$TMP/keep.json"
check "a failed plugin load writes no gains file" [ ! -e "$TMP/new.json" ]
check "... and leaves an existing one as it was" cmp -s "$TMP/g.json" "$TMP/keep.json"
check "... and no temporary file" [ -z "$(ls -A "$TMP" | grep -v -x -e g.json -e keep.json -e empty -e garbage)" ]

TSOBS_PLUGIN_DIR=$REAL expect_exit 0 "verdict: verified" -- "$TSOBS" design "$MODEL" -c nominal --backend ipopt
TSOBS_PLUGIN_DIR=$TMP/empty expect_exit 0 "verdict: verified" -- "$TSOBS" design "$MODEL" -c nominal --backend barrier
finish
