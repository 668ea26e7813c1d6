#!/usr/bin/env bash
# The first draws of scenarios/families/table.yaml (a wedge's sloped edge and the wave slab's
# curved edge, placed and turned where the generator put them) run within their bounds.
# Usage: family_subset.sh TRACETWIN SOURCE_DIR
set -euo pipefail
exe=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
"$exe" generate "$src/scenarios/families/table.yaml" --out "$tmp/f" --count 2 >"$tmp/g.txt" 2>&1 \
  || fail "generate: $(cat "$tmp/g.txt")"
grep -q "table_p1.yaml: .*wedge_200x120.xml top_front_edge" "$tmp/g.txt" || fail "draw 1: $(cat "$tmp/g.txt")"
grep -q "table_p2.yaml: .*freeform_wave.xml front_top_edge" "$tmp/g.txt" || fail "draw 2: $(cat "$tmp/g.txt")"
for k in 1 2; do
  rc=0
  "$exe" run "$tmp/f/table_p$k.yaml" --out "$tmp/out$k" >"$tmp/run$k.txt" 2>&1 || rc=$?
  [ "$rc" -eq 0 ] || fail "table_p$k: exit $rc: $(tail -3 "$tmp/run$k.txt")"
done
echo "family subset ok"
