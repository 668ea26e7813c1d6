#!/usr/bin/env bash
# tracetwin generate: a family of placements (and sizes) from one scenario. Every file loads
# (`check`), its work pose lies within the ranges asked for, a move after programming keeps its
# place on the platform, a resized box stays within its range on the platform, the same seed
# writes the same files byte for byte, and bad requests are refused naming the option or file.
# Usage: generate.sh TRACETWIN SOURCE_DIR
. "$(dirname "$0")/common.sh"
base=$src/scenarios/moved_workpiece.yaml
"$exe" generate "$base" --out "$tmp/a" --count 6 --seed 7 --dx-mm -50,80 --dy-mm -120,-20 \
  --yaw-deg 10,170 >"$tmp/a.txt" 2>&1 || fail "generate: $(cat "$tmp/a.txt")"
n=$(ls "$tmp/a"/*.yaml | wc -l)
[ "$n" -eq 6 ] || fail "expected 6 files, got $n"
for f in "$tmp/a"/*.yaml; do
  out=$("$exe" check "$f" 2>&1) || fail "check $f: $out"
done
# Placements within the ranges about the base's work pose [650, 0, 300] mm, turn 0 (its
# after-programming pose [630, 80, 300] mm, turned 12°), the move kept relative to the platform.
python3 - "$tmp/a" <<'PY' || fail "placements"
import glob, math, re, sys
def pose(text, key):
    m = re.search(key + r":\s*\n\s*xyz_mm: \[([^\]]*)\]\s*\n\s*rpy_deg: \[([^\]]*)\]", text)
    return [float(v) for v in m.group(1).split(",")], [float(v) for v in m.group(2).split(",")]
for f in sorted(glob.glob(sys.argv[1] + "/*.yaml")):
    t = open(f).read()
    (x, y, z), (r, p, yaw) = pose(t, "work_pose")
    (mx, my, mz), (_, _, myaw) = pose(t, "work_pose_after_programming")
    assert -50 <= x - 650 <= 80 and -120 <= y <= -20 and z == 300, (f, x, y, z)
    assert 10 <= yaw <= 170 and r == 0 and p == 0, (f, yaw)
    # The move after programming, in the platform's frame, as in the base file.
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    dx, dy = c * (mx - x) + s * (my - y), -s * (mx - x) + c * (my - y)
    turn = (myaw - yaw + 180) % 360 - 180
    assert abs(dx + 20) < 0.01 and abs(dy - 80) < 0.01 and abs(turn - 12) < 0.01, (f, dx, dy, turn)
print("placements ok")
PY
"$exe" generate "$base" --out "$tmp/b" --count 6 --seed 7 --dx-mm -50,80 --dy-mm -120,-20 \
  --yaw-deg 10,170 >/dev/null 2>&1 || fail "second generate"
diff -r "$tmp/a" "$tmp/b" >/dev/null || fail "the same seed wrote different files"
"$exe" generate "$base" --out "$tmp/c" --count 6 --seed 8 >/dev/null 2>&1 || fail "seed 8"
if diff -r "$tmp/a" "$tmp/c" >/dev/null; then fail "another seed wrote the same files"; fi
# Resized workpieces: each file's box within 70-140 % of the base's 250 x 120 x 80 mm, standing
# on the platform (its centre at half its height), and loadable.
"$exe" generate "$src/scenarios/default.yaml" --out "$tmp/s" --count 4 --seed 3 --size-pct 70,140 \
  >"$tmp/s.txt" 2>&1 || fail "generate --size-pct: $(cat "$tmp/s.txt")"
for f in "$tmp/s"/*.yaml; do
  out=$("$exe" check "$f" 2>&1) || fail "check $f: $out"
done
python3 - "$tmp/s" <<'PY' || fail "resized workpieces"
import glob, re, sys
files = sorted(glob.glob(sys.argv[1] + "/*_workpiece.xml"))
assert len(files) == 4, files
sizes = set()
for f in files:
    g = re.search(r'<geom[^>]*name="wp_body"[^>]*>', open(f).read()).group(0)
    hx, hy, hz = (float(v) for v in re.search(r'size="([^"]*)"', g).group(1).split())
    z = float(re.search(r'pos="([^"]*)"', g).group(1).split()[2])
    for h, base in ((hx, 0.125), (hy, 0.06), (hz, 0.04)):
        assert 0.7 - 1e-9 <= h / base <= 1.4 + 1e-9, (f, h, base)
    assert abs(z - hz) < 1e-12, (f, z, hz)
    sizes.add((hx, hy, hz))
assert len(sizes) == 4, sizes
print("sizes ok")
PY
# A cylinder has one diameter: its x and y shares are the same.
out=$("$exe" generate "$src/scenarios/cylinder_arc.yaml" --out "$tmp/c2" --count 3 --size-pct 70,140 2>&1) \
  || fail "generate a cylinder: $out"
python3 - <<PY || fail "cylinder shares: $out"
import re
rows = re.findall(r"workpiece ([0-9.]+) / ([0-9.]+) / ([0-9.]+) %", """$out""")
assert len(rows) == 3 and all(a == b for a, b, _ in rows), rows
PY
# A family file: each scenario's workpiece and task drawn from its list (a box resized within its
# own range), the operator's pace and steadiness within theirs, named after the family, and
# --count over the file's count.
cat >"$tmp/fam.yaml" <<EOF
family: mix
base: $src/scenarios/default.yaml
count: 40
seed: 5
yaw_deg: [0, 360]
workpieces:
  - {file: $src/models/workpieces/box_250x120.xml, tasks: [top_front_edge, top_corner], size_pct: [90, 110]}
  - {file: $src/models/workpieces/wedge_200x120.xml, tasks: [top_front_edge]}
  - {file: $src/models/workpieces/l_part_200x160.xml, tasks: [inner_corner]}
operator: {speed_mm_s: [30, 50], lateral_rms_mm: [0.5, 1.0]}
EOF
"$exe" generate "$tmp/fam.yaml" --out "$tmp/f" --count 12 >"$tmp/f.txt" 2>&1 || fail "generate a family file: $(cat "$tmp/f.txt")"
n=$(ls "$tmp/f"/mix_p*.yaml | wc -l)
[ "$n" -eq 12 ] || fail "family file: expected 12 files named mix_pK, got $n"
for f in "$tmp/f"/mix_p*.yaml; do
  out=$("$exe" check "$f" 2>&1) || fail "check $f: $out"
done
python3 - "$tmp/f" <<'PY' || fail "family draws"
import glob, re, sys
tasks = {"box_250x120": {"top_front_edge", "top_corner"}, "wedge_200x120": {"top_front_edge"},
         "l_part_200x160": {"inner_corner"}}
seen = set()
for f in sorted(glob.glob(sys.argv[1] + "/mix_p*.yaml")):
    t = open(f).read()
    wp = re.search(r"workpiece: (\S+)", t).group(1)
    task = re.search(r"task: (\S+)", t).group(1)
    kind = "box_250x120" if wp.endswith("_workpiece.xml") else re.sub(r".*/|\.xml$", "", wp)
    assert task in tasks[kind], (f, wp, task)
    seen.add(kind)
    speed = float(re.search(r"speed_mm_s: ([0-9.]+)", t).group(1))
    lateral = float(re.search(r"lateral_rms_mm: ([0-9.]+)", t).group(1))
    assert 30 <= speed <= 50 and 0.5 <= lateral <= 1.0, (f, speed, lateral)
assert seen == set(tasks), seen
print("family draws ok")
PY
expect_error() {
  local want=$1; shift
  local out rc=0
  out=$("$exe" generate "$@" 2>&1) || rc=$?
  [ "$rc" -eq 2 ] || fail "generate $*: exit $rc, expected 2"
  grep -qF -- "$want" <<<"$out" || fail "generate $*: '$out' does not say '$want'"
}
expect_error "--dx-mm: expected LOW,HIGH" "$base" --out "$tmp/d" --dx-mm 5
expect_error "--yaw-deg: expected LOW,HIGH with LOW <= HIGH" "$base" --out "$tmp/d" --yaw-deg 10,-10
expect_error "--out is required" "$base"
expect_error "is not a twin scenario" "$src/scenarios/hardware/real_cell.yaml" --out "$tmp/d"
expect_error "--count: 0 is outside" "$base" --out "$tmp/d" --count 0
expect_error "is a mesh: only a box or a cylinder" "$src/scenarios/freeform_edge.yaml" --out "$tmp/d" --size-pct 80,120
expect_error "--size-pct: expected LOW,HIGH" "$base" --out "$tmp/d" --size-pct 120
# Placed where the arm reaches the task: 0.9-1.0 m beyond the default platform it never does,
# and the generator says so rather than writing a family no run can program.
printf 'family: far\nbase: %s\ndx_mm: [900, 1000]\nreach_margin_deg: 5\n' \
  "$src/scenarios/default.yaml" >"$tmp/far.yaml"
expect_error "no placement in 100 draws within the ranges lets the arm reach its task" \
  "$tmp/far.yaml" --out "$tmp/d" --count 1
# ... and clear of the cell's calibration moves: a cube beside the tool calibration's cone
# (0.50, -0.32 m) is in the scanner's way when the tool tilts in the cone.
printf 'family: near\nbase: %s\ndx_mm: [-76, -76]\ndy_mm: [-101.5, -101.5]\nyaw_deg: [-63.6, -63.6]\nreach_margin_deg: 5\nmax_draws: 2\nworkpieces:\n  - {file: %s, tasks: [top_corner]}\n' \
  "$src/scenarios/default.yaml" "$src/models/workpieces/cube_100.xml" >"$tmp/near.yaml"
expect_error "the tool calibration: robot: did not settle" "$tmp/near.yaml" --out "$tmp/d" --count 1
# ... and, with scan_reach, where a scanner pose sees the face beyond the task's edge: the
# default box turned 90 deg has its front face (below the edge) looking away from the robot at
# 0.71 m, where a view from beyond it is out of the arm's reach; turned 0 or 180 deg the face
# looks along y and a side view reaches it.
for yaw in 90 0 180; do
  printf 'family: away\nbase: %s\ndx_mm: [0, 0]\ndy_mm: [0, 0]\nyaw_deg: [%s, %s]\nreach_margin_deg: 5\nmax_draws: 1\n' \
    "$src/scenarios/default.yaml" "$yaw" "$yaw" >"$tmp/away$yaw.yaml"
  out=$("$exe" generate "$tmp/away$yaw.yaml" --out "$tmp/w$yaw" --count 1 2>&1) \
    || fail "turned $yaw deg without scan_reach: $out"
  echo "scan_reach: true" >>"$tmp/away$yaw.yaml"
done
expect_error "see it (the last: the face beyond the edge at task point" "$tmp/away90.yaml" --out "$tmp/d" --count 1
for yaw in 0 180; do
  out=$("$exe" generate "$tmp/away$yaw.yaml" --out "$tmp/w$yaw" --count 1 2>&1) \
    || fail "turned $yaw deg with scan_reach: $out"
done
printf 'family: bad\nbase: %s\nworkpieces:\n  - {file: %s, size_pct: [50]}\n' \
  "$src/scenarios/default.yaml" "$src/models/workpieces/cube_100.xml" >"$tmp/bad.yaml"
expect_error "workpieces[0].tasks" "$tmp/bad.yaml" --out "$tmp/d"
expect_error "expected [LOW, HIGH]" "$tmp/bad.yaml" --out "$tmp/d"
echo "generate ok"
