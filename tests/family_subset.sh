#!/usr/bin/env bash
# Draws of scenarios/families/table.yaml run within their bounds: draw 2 (a wedge's sloped
# edge) and draw 4 (a wedge's corner whose planned side views are beyond wrist B's limit,
# so a stretch of its second leg is scanned only by a view added on it, plan_added_views).
# Usage: family_subset.sh TRACETWIN SOURCE_DIR
. "$(dirname "$0")/common.sh"
"$exe" generate "$src/scenarios/families/table.yaml" --out "$tmp/f" --count 4 >"$tmp/g.txt" 2>&1 \
  || fail "generate: $(cat "$tmp/g.txt")"
grep -q "table_p2.yaml: .*wedge_200x120.xml top_front_edge" "$tmp/g.txt" || fail "draw 2: $(cat "$tmp/g.txt")"
grep -q "table_p4.yaml: .*wedge_200x120.xml top_corner" "$tmp/g.txt" || fail "draw 4: $(cat "$tmp/g.txt")"
for k in 2 4; do
  rc=0
  "$exe" run "$tmp/f/table_p$k.yaml" --out "$tmp/out$k" >"$tmp/run$k.txt" 2>&1 || rc=$?
  [ "$rc" -eq 0 ] || fail "table_p$k: exit $rc: $(tail -3 "$tmp/run$k.txt")"
done
python3 - "$tmp/out4/report.json" <<'PY' || fail "table_p4: no added view"
import json, sys
views = json.load(open(sys.argv[1]))["scan_views"]
assert any(v["added"] for v in views), views
print("added views:", sum(v["added"] for v in views), "of", len(views))
PY
echo "family subset ok"
