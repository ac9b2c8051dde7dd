#!/usr/bin/env bash
# The consolidate tool on a small generated point file and on bad inputs: exit codes, one-line
# reasons, and never an output file after a failure. Usage: check_consolidate_cli.sh CONSOLIDATE WORKDIR
set -u
tool="$1"
dir="$2"
rm -rf "$dir" && mkdir -p "$dir" || exit 1
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

# 4000 points on a unit sphere with a polar cap missing (a hole), deterministic.
awk 'BEGIN { srand(1); n = 0; while (n < 4000) { z = 2 * rand() - 1; t = 6.283185307179586 * rand();
  if (z > 0.8) continue; r = sqrt(1 - z * z); printf "%.17g %.17g %.17g\n", r * cos(t), r * sin(t), z; n++ } }' \
  > "$dir/sphere.xyz"

expect() {  # expect CODE DESCRIPTION OUTPUT -- ARGS...
  local code="$1" what="$2" out="$3"; shift 4
  rm -f "$out"
  "$tool" "$@" > "$dir/stdout" 2> "$dir/stderr"
  local rc=$?
  if [ "$code" = "nonzero" ]; then
    [ "$rc" -ne 0 ] || fail "$what: exit 0, expected non-zero"
    [ -e "$out" ] && fail "$what: output file left behind"
    [ "$(wc -l < "$dir/stderr")" -eq 1 ] || fail "$what: expected a one-line reason, got: $(cat "$dir/stderr")"
    ls "$(dirname "$out")" 2>/dev/null | grep -q "\.tmp" && fail "$what: temporary file left behind"
  else
    [ "$rc" -eq "$code" ] || fail "$what: exit $rc, expected $code ($(cat "$dir/stderr"))"
  fi
  echo "$what: exit $rc $(head -c 200 "$dir/stderr")"
}

# Success: XYZ in, PLY / XYZ out, with a JSON report.
expect 0 "sphere to ply" "$dir/out.ply" -- "$dir/sphere.xyz" "$dir/out.ply" --report "$dir/report.json" --quiet
[ -s "$dir/out.ply" ] || fail "no PLY written"
grep -q '"iterations"' "$dir/report.json" 2>/dev/null || fail "no JSON report"
expect 0 "sphere to xyz, 1 thread, seed" "$dir/out.xyz" -- "$dir/sphere.xyz" "$dir/out.xyz" --threads 1 --seed 3 --quiet
n_in=$(wc -l < "$dir/sphere.xyz"); n_out=$(wc -l < "$dir/out.xyz")
[ "$n_out" -gt "$n_in" ] || fail "expected points added to the holed sphere ($n_in in, $n_out out)"
[ "$(awk 'NF != 6' "$dir/out.xyz" | wc -l)" -eq 0 ] || fail "xyz output without normals"
seq 0 999 > "$dir/context.txt"
expect 0 "context points, mst policy" "$dir/ctx.xyz" -- "$dir/sphere.xyz" "$dir/ctx.xyz" --context "$dir/context.txt" \
  --orientation-policy mst --mean-shift-factor 3 --quiet
[ "$(wc -l < "$dir/ctx.xyz")" -gt 3000 ] || fail "context run: too few points written"
expect 0 "no projection" "$dir/noproj.xyz" -- "$dir/sphere.xyz" "$dir/noproj.xyz" --no-projection \
  --report "$dir/noproj.json" --quiet
grep -q '"project_added_points": false' "$dir/noproj.json" || fail "--no-projection not in the JSON settings"
grep -q '"project_added_points": true' "$dir/report.json" || fail "the default projection not in the JSON settings"
grep -q '"rim_extension_steps": 3' "$dir/report.json" || fail "the default rim extension not in the JSON settings"
grep -q '"rim_extension_points": ' "$dir/report.json" || fail "no rim_extension_points in the JSON report"
expect 0 "no rim extension" "$dir/norim.xyz" -- "$dir/sphere.xyz" "$dir/norim.xyz" --rim-steps 0 \
  --report "$dir/norim.json" --quiet
grep -q '"rim_extension_steps": 0' "$dir/norim.json" || fail "--rim-steps 0 not in the JSON settings"
grep -q '"rim_extension_points": 0,' "$dir/norim.json" || fail "--rim-steps 0 added rim points"
expect nonzero "negative rim steps" "$dir/bad.xyz" -- "$dir/sphere.xyz" "$dir/bad.xyz" --rim-steps -1
grep -q '"rim_interpolated_points": ' "$dir/report.json" || fail "no rim_interpolated_points in the JSON report"
grep -q '"rim_interpolation_reach": 0,' "$dir/report.json" && fail "the default interpolation reach (h) is 0"
expect 0 "no interpolation" "$dir/noint.xyz" -- "$dir/sphere.xyz" "$dir/noint.xyz" --rim-reach 0 \
  --report "$dir/noint.json" --quiet
grep -q '"rim_interpolation_reach": 0,' "$dir/noint.json" || fail "--rim-reach 0 not in the JSON settings"
grep -q '"rim_interpolated_points": 0,' "$dir/noint.json" || fail "--rim-reach 0 interpolated points"
expect nonzero "negative rim reach" "$dir/bad.xyz" -- "$dir/sphere.xyz" "$dir/bad.xyz" --rim-reach -1
grep -q '"fill_pockets": true' "$dir/report.json" || fail "the default pocket filling not in the JSON settings"
grep -q '"rim_pocket_points": ' "$dir/report.json" || fail "no rim_pocket_points in the JSON report"
expect 0 "no pockets" "$dir/nopocket.xyz" -- "$dir/sphere.xyz" "$dir/nopocket.xyz" --no-pockets \
  --report "$dir/nopocket.json" --quiet
grep -q '"fill_pockets": false' "$dir/nopocket.json" || fail "--no-pockets not in the JSON settings"
grep -q '"rim_pocket_points": 0,' "$dir/nopocket.json" || fail "--no-pockets filled pockets"
grep -q '"densify_sparse_regions": true' "$dir/report.json" || fail "the default densification not in the JSON settings"
grep -q '"densified_points": ' "$dir/report.json" || fail "no densified_points in the JSON report"
grep -q '"densified_rim_points": ' "$dir/report.json" || fail "no densified_rim_points in the JSON report"
grep -q '"time_densification": ' "$dir/report.json" || fail "no time_densification in the JSON report"
expect 0 "no densification" "$dir/nodense.xyz" -- "$dir/sphere.xyz" "$dir/nodense.xyz" --no-densify \
  --report "$dir/nodense.json" --quiet
grep -q '"densify_sparse_regions": false' "$dir/nodense.json" || fail "--no-densify not in the JSON settings"
grep -q '"densified_points": 0,' "$dir/nodense.json" || fail "--no-densify densified"
grep -q '"densified_rim_points": 0,' "$dir/nodense.json" || fail "--no-densify extended the densified regions' rims"
grep -q '"normal_neighbors": 18,' "$dir/report.json" || fail "the exact sphere's chosen normal neighbourhood is not 18"
expect 0 "normal neighbours" "$dir/k27.xyz" -- "$dir/sphere.xyz" "$dir/k27.xyz" --normal-neighbors 27 \
  --report "$dir/k27.json" --quiet
grep -q '"normal_neighbors": 27,' "$dir/k27.json" || fail "--normal-neighbors 27 not in the JSON settings"
expect nonzero "negative normal neighbours" "$dir/bad.xyz" -- "$dir/sphere.xyz" "$dir/bad.xyz" --normal-neighbors -1
expect 0 "help" "$dir/none" -- --help
grep -q -- "--context" "$dir/stdout" || fail "--help does not explain --context"
grep -q -- "--particles" "$dir/stdout" || fail "--help does not explain the options"

# Bad arguments and bad inputs.
printf '0 0 0\n1 2 abc\n' > "$dir/malformed.xyz"
printf '0 0 0\nnan 1 2\n1 1 1\n' > "$dir/nan.xyz"
head -n 10 "$dir/sphere.xyz" > "$dir/tiny.xyz"
: > "$dir/empty.xyz"
expect nonzero "no arguments" "$dir/x.ply" --
expect nonzero "unknown option" "$dir/x.ply" -- "$dir/sphere.xyz" "$dir/x.ply" --bogus
expect nonzero "bad number" "$dir/x.ply" -- "$dir/sphere.xyz" "$dir/x.ply" --particles abc
expect nonzero "threads 0" "$dir/x.ply" -- "$dir/sphere.xyz" "$dir/x.ply" --threads 0
expect nonzero "particles out of range" "$dir/x.ply" -- "$dir/sphere.xyz" "$dir/x.ply" --particles 0
expect nonzero "missing input" "$dir/x.ply" -- "$dir/does_not_exist.xyz" "$dir/x.ply"
expect nonzero "malformed input" "$dir/x.ply" -- "$dir/malformed.xyz" "$dir/x.ply"
expect nonzero "NaN in input" "$dir/x.ply" -- "$dir/nan.xyz" "$dir/x.ply"
expect nonzero "empty input" "$dir/x.ply" -- "$dir/empty.xyz" "$dir/x.ply"
expect nonzero "too few points" "$dir/x.ply" -- "$dir/tiny.xyz" "$dir/x.ply"
expect nonzero "unwritable output" "$dir/no_such_dir/x.ply" -- "$dir/sphere.xyz" "$dir/no_such_dir/x.ply"
expect nonzero "bad output extension" "$dir/x.obj" -- "$dir/sphere.xyz" "$dir/x.obj"
expect nonzero "bad context file" "$dir/x.ply" -- "$dir/sphere.xyz" "$dir/x.ply" --context "$dir/malformed.xyz"
expect nonzero "bad orientation policy" "$dir/x.ply" -- "$dir/sphere.xyz" "$dir/x.ply" --orientation-policy best
expect nonzero "bad anchor file" "$dir/x.ply" -- "$dir/sphere.xyz" "$dir/x.ply" --anchors "$dir/malformed.xyz"

if [ "$failures" -ne 0 ]; then echo "$failures check(s) failed"; exit 1; fi
echo "all consolidate CLI checks passed"
