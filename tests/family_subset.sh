#!/usr/bin/env bash
# Draws of scenarios/families/table.yaml: draw 2 (a wedge's sloped edge) and draw 4 (a wedge's
# corner whose planned side views are beyond wrist B's limit, so a stretch of its second leg
# is scanned only by a view added on it, plan_added_views) run within their bounds; draw 17 (a
# cube's corner whose side view the tracker fits poorly, scan.max_marker_error_ratio) completes
# with that view left out and one added in its place, taken again swung until it is tracked
# well. Draw 17's corrected mean lies at its bound (0.39-0.47 mm against 0.4 as the scan noise
# falls), so its bounds are the family sweep's to count, not this test's.
# Usage: family_subset.sh TRACETWIN SOURCE_DIR
. "$(dirname "$0")/common.sh"
"$exe" generate "$src/scenarios/families/table.yaml" --out "$tmp/f" --count 17 >"$tmp/g.txt" 2>&1 \
  || fail "generate: $(cat "$tmp/g.txt")"
grep -q "table_p02.yaml: .*wedge_200x120.xml top_front_edge" "$tmp/g.txt" || fail "draw 2: $(cat "$tmp/g.txt")"
grep -q "table_p04.yaml: .*wedge_200x120.xml top_corner" "$tmp/g.txt" || fail "draw 4: $(cat "$tmp/g.txt")"
grep -q "table_p17.yaml: .*cube_100.xml top_corner" "$tmp/g.txt" || fail "draw 17: $(cat "$tmp/g.txt")"
for k in 02 04 17; do
  rc=0
  "$exe" run "$tmp/f/table_p$k.yaml" --out "$tmp/out$k" >"$tmp/run$k.txt" 2>&1 || rc=$?
  if [ "$k" = 17 ]; then
    [ "$rc" -le 1 ] || fail "table_p$k: exit $rc: $(tail -3 "$tmp/run$k.txt")"
  else
    [ "$rc" -eq 0 ] || fail "table_p$k: exit $rc: $(tail -3 "$tmp/run$k.txt")"
  fi
done
python3 - "$tmp/out04/report.json" <<'PY' || fail "table_p04: no added view"
import json, sys
views = json.load(open(sys.argv[1]))["scan_views"]
assert any(v["added"] for v in views), views
print("added views:", sum(v["added"] for v in views), "of", len(views))
PY
python3 - "$tmp/out17/report.json" <<'PY' || fail "table_p17: no view left out, or none added in its place"
import json, sys
views = json.load(open(sys.argv[1]))["scan_views"]
assert any(v["left_out"] and not v["added"] for v in views), views
assert any(v["added"] and not v["left_out"] for v in views), views
print("left out:", [i for i, v in enumerate(views) if v["left_out"]])
PY
echo "family subset ok"
