#!/usr/bin/env bash
# Inputs from the wild (docs/robustness.md): `maskle fit` over every glTF/GLB file of Debian's
# assimp-testmodels (assimp's loader suite: Khronos samples, primitive modes, Draco, skins, morph
# targets, glTF 1.0 and deliberately broken files) with markers 0..9, then the same with --force,
# then all of them in one `maskle batch` manifest. Every file ends with exit 0 and an output the
# Khronos validator passes with 0 errors and 0 warnings, or with a documented exit code (2 bad
# input, 3 not a face / could not fit), one line on stderr and no output; no signal, no time-out
# (60 s a file). Prints a per-file table. Fails when assimp-testmodels is not installed
# (tools/install-deps.sh installs it). Usage: wild_e2e.sh MASKLE_BINARY PROJECT_ROOT
set -uo pipefail
source "$(dirname "$0")/lib.sh"
models=${MASKLE_WILD_MODELS:-/usr/share/assimp/models}
start=$(date +%s)

if [ ! -d "$models/glTF2" ] || [ ! -d "$models/glTF" ]; then
  fail "assimp-testmodels is not installed ($models/glTF and glTF2 missing): run tools/install-deps.sh"
  exit 1
fi
mapfile -t files < <(find "$models/glTF" "$models/glTF2" -type f \( -iname '*.gltf' -o -iname '*.glb' \) | LC_ALL=C sort)
if [ "${#files[@]}" -ge 50 ]; then pass "${#files[@]} glTF/GLB files in $models"; else fail "only ${#files[@]} glTF/GLB files in $models"; fi

cat >"$tmp/markers.json" <<'EOF'
{"markers": {"mouth_corner_left": 0, "mouth_corner_right": 1, "upper_lip_top": 2, "upper_lip_bottom": 3,
 "lower_lip_top": 4, "lower_lip_bottom": 5, "eye_left_inner": 6, "eye_left_outer": 7,
 "eye_right_inner": 8, "eye_right_outer": 9}}
EOF
mkdir -p "$tmp/fit" "$tmp/force" "$tmp/batch"

# outcome PASS CODE OUT ERRFILE LABEL: checks one run's ending; prints the table cell (the reason) to $tmp/reason.
outcome() {
  local pass_name=$1 rc=$2 out=$3 err=$4 label=$5 reason
  reason=$(head -n 1 "$err" | sed -e 's/^maskle: error: //' -e "s|$models/||g")
  case $rc in
    0)
      if [ -e "$out" ]; then echo "$out" >>"$tmp/$pass_name.outputs"; reason="ok"; else fail "$pass_name $label: exit 0 without an output"; fi ;;
    2 | 3)
      if [ "$(grep -c . "$err")" != 1 ]; then fail "$pass_name $label: exit $rc, the error is not one line: $(head -c 400 "$err")"; fi
      grep -q '^maskle: error: ' "$err" || fail "$pass_name $label: exit $rc without 'maskle: error:': $(head -c 300 "$err")"
      if [ -e "$out" ] || [ -e "${out%.glb}.bin" ]; then fail "$pass_name $label: exit $rc but an output was written"; fi ;;
    124) fail "$pass_name $label: timed out (60 s)"; reason="TIME-OUT" ;;
    *) fail "$pass_name $label: exit $rc (not a documented ending): $(head -c 300 "$err")"; reason="exit $rc: $reason" ;;
  esac
  echo "$reason" >"$tmp/reason"
}

# validate_all PASS: every exit-0 output of the pass, 0 errors and 0 warnings.
validate_all() {
  local pass_name=$1
  if [ ! -s "$tmp/$pass_name.outputs" ]; then return; fi
  mapfile -t outs <"$tmp/$pass_name.outputs"
  if validate "${outs[@]}" >"$tmp/val" 2>&1; then
    pass "$pass_name: validator: 0 errors 0 warnings on all ${#outs[@]} outputs"
  else
    fail "$pass_name: validator: $(grep -v ' 0 errors, 0 warnings' "$tmp/val" | head -c 1500)"
  fi
}

declare -a rc_fit rc_force reason_fit reason_force
for i in "${!files[@]}"; do
  f=${files[$i]}
  label=${f#"$models"/}
  timeout 60 "$bin" fit -q -i "$f" -m "$tmp/markers.json" -o "$tmp/fit/$i.glb" >/dev/null 2>"$tmp/err"
  rc_fit[$i]=$?
  outcome fit "${rc_fit[$i]}" "$tmp/fit/$i.glb" "$tmp/err" "$label"
  reason_fit[$i]=$(cat "$tmp/reason")
  timeout 60 "$bin" fit -q --force -i "$f" -m "$tmp/markers.json" -o "$tmp/force/$i.glb" >/dev/null 2>"$tmp/err"
  rc_force[$i]=$?
  outcome force "${rc_force[$i]}" "$tmp/force/$i.glb" "$tmp/err" "$label"
  reason_force[$i]=$(cat "$tmp/reason")
  cp "$tmp/err" "$tmp/force_err_$i"
done
validate_all fit
validate_all force

# The cases the issue names, by their exact ending.
for i in "${!files[@]}"; do
  case ${files[$i]} in
    */BoxBadNormals.glb)
      [ "${rc_fit[$i]}" = 3 ] && pass "BoxBadNormals (a cube) without --force: exit 3, not a face" || fail "BoxBadNormals without --force: exit ${rc_fit[$i]}"
      [ "${rc_force[$i]}" = 0 ] && pass "BoxBadNormals --force: exit 0" || fail "BoxBadNormals --force: exit ${rc_force[$i]}: ${reason_force[$i]}"
      grep -q "NORMAL: 8 of 24 normals were zero" "$tmp/force_err_$i" && pass "BoxBadNormals --force: warns that 8 normals were recomputed" ||
        fail "BoxBadNormals --force: no warning about the recomputed normals: $(cat "$tmp/force_err_$i")"
      validate "$tmp/force/$i.glb" >"$tmp/val" 2>&1 && pass "BoxBadNormals --force: the output validates clean" || fail "BoxBadNormals --force: $(cat "$tmp/val")" ;;
    */glTF2/BoxTextured-glTF-Binary/BoxTextured.glb)
      [ "${rc_fit[$i]}" = 3 ] && [[ ${reason_fit[$i]} == *"do not describe a face"*"--force"* ]] &&
        pass "BoxTextured (24-vertex cube): exit 3, not a face, names --force" || fail "BoxTextured: exit ${rc_fit[$i]}: ${reason_fit[$i]}" ;;
    */CesiumMilkTruck.gltf)
      [ "${rc_fit[$i]}" = 2 ] && [[ ${reason_fit[$i]} == *CesiumMilkTruck.gltf*"glTF 1.0 is not supported"*"glTF 2.0"* ]] &&
        pass "CesiumMilkTruck: glTF 1.0 named as such, with the file" || fail "CesiumMilkTruck: exit ${rc_fit[$i]}: ${reason_fit[$i]}" ;;
  esac
done

# --- all of them in one batch manifest --------------------------------------------------------------
node -e '
const files = process.argv.slice(3), tmp = process.argv[1], markers = process.argv[2];
const characters = files.map((f, i) => ({name: "f" + i, face: f, markers, output: tmp + "/batch/" + i + ".glb"}));
require("fs").writeFileSync(tmp + "/manifest.json", JSON.stringify({characters}, null, 1));
' "$tmp" "$tmp/markers.json" "${files[@]}"
timeout $((60 * ${#files[@]})) "$bin" batch -q -j 2 "$tmp/manifest.json" --summary "$tmp/summary.json" >"$tmp/batch_out" 2>"$tmp/batch_err"
brc=$?
if [ "$brc" = 0 ] || [ "$brc" = 6 ]; then pass "batch over all files: exit $brc"; else fail "batch: exit $brc: $(head -c 500 "$tmp/batch_err")"; fi
declare -a rc_batch
if [ -s "$tmp/summary.json" ]; then
  node -e '
const s = JSON.parse(require("fs").readFileSync(process.argv[1], "utf8"));
for (const c of s.characters) console.log(c.name.slice(1) + "\t" + c.status + "\t" + c.exit_code + "\t" + (c.reason || "").replace(/[\t\n]/g, " "));
' "$tmp/summary.json" >"$tmp/batch_items"
  while IFS=$'\t' read -r i status code reason; do
    rc_batch[$i]=$code
    label=${files[$i]#"$models"/}
    case $status in
      ok) [ -e "$tmp/batch/$i.glb" ] && echo "$tmp/batch/$i.glb" >>"$tmp/batch.outputs" || fail "batch $label: ok without an output" ;;
      failed)
        case $code in 2 | 3) ;; *) fail "batch $label: exit_code $code (not a documented ending): $reason" ;; esac
        [ -e "$tmp/batch/$i.glb" ] && fail "batch $label: failed but an output was written" ;;
      *) fail "batch $label: status $status" ;;
    esac
    [ "$code" = "${rc_fit[$i]}" ] || fail "batch $label: exit_code $code, fit exited ${rc_fit[$i]}"
  done <"$tmp/batch_items"
  [ "$(wc -l <"$tmp/batch_items")" = "${#files[@]}" ] && pass "batch: one summary entry per file, each with fit's exit code" ||
    fail "batch: $(wc -l <"$tmp/batch_items") summary entries for ${#files[@]} files"
else
  fail "batch wrote no summary"
fi
validate_all batch

# --- the table ------------------------------------------------------------------------------------
echo
printf '%-70s %4s %6s %6s  %s\n' file fit force batch reason
for i in "${!files[@]}"; do
  label=${files[$i]#"$models"/}
  reason=${reason_fit[$i]#"$label: "}
  [ "${rc_force[$i]}" != "${rc_fit[$i]}" ] && reason="--force: ${reason_force[$i]#"$label: "}; without: $reason"
  printf '%-70s %4s %6s %6s  %s\n' "$label" "${rc_fit[$i]}" "${rc_force[$i]}" "${rc_batch[$i]:--}" "${reason:0:150}"
done
for pass_name in fit force; do
  eval "codes=(\"\${rc_$pass_name[@]}\")"
  printf '%s: %s\n' "$pass_name" "$(printf '%s\n' "${codes[@]}" | sort | uniq -c | awk '{printf "%s exit %s, ", $1, $2}' | sed 's/, $//')"
done
echo "wild_e2e: $(($(date +%s) - start)) s"

if [ "$fails" -gt 0 ]; then echo "$fails FAILED"; exit 1; fi
echo "all passed"
