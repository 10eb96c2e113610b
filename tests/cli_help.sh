#!/usr/bin/env bash
# dtsim CLI: every command's --help / -h / `dtsim help CMD` prints its usage
# on standard output and exits 0 with nothing on standard error; an unknown
# option exits 2 with the usage on standard error; every option that takes
# a value (read from the command's own --help) exits 2 with "needs a value"
# when the value is missing; abbreviated long options are refused; the
# --opt=value form works; `dtsim --help` lists every command, `dtsim
# --version` prints project(VERSION) of CMakeLists.txt; no element type name
# is compared in cli/ (the element table says what a type is).
#
# usage: bash tests/cli_help.sh DTSIM SOURCE_ROOT
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh"
cmds="run fit diagnose modes compare sweep campbell g"
model=$src/tests/cli/rpm.yaml

# run_cli NAME ARGS...: rc, out (stdout), err (stderr) of `dtsim ARGS`
run_cli() {
  local name=$1
  shift
  "$dtsim" "$@" >"$name.out" 2>"$name.err"
  rc=$?
  out=$(cat "$name.out")
  err=$(cat "$name.err")
}

# pos CMD: the positional arguments of a command into the array P (the model file; g has none)
pos() { P=(); [ "$1" = g ] || P=("$model"); }
# the valued options of a command: "--name" of every help line "  [-x, ]--name META"
valued() { "$dtsim" "$1" --help | sed -nE 's/^  (-., |    )(--[a-z-]+) [^ [].*/\2/p'; }
# every option of a command's help
options() { "$dtsim" "$1" --help | sed -nE 's/^  (-., |    )(--[a-z-]+).*/\2/p'; }

# --- 1. --help, -h and `help CMD` on every command ----------------------------------
for c in $cmds; do
  p=""
  run_cli "help_$c" "$c" --help
  [ "$rc" -eq 0 ] || p+=" --help: exit status $rc;"
  [ -z "$err" ] || p+=" --help: stderr '$(head -c 200 "help_$c.err")';"
  [ "$(head -n 1 "help_$c.out" | cut -c 1-$((14 + ${#c})))" = "usage: dtsim $c " ] || p+=" --help: no usage line;"
  grep -q '^options:$' "help_$c.out" || p+=" --help: no option list;"
  grep -q -- '-h, --help' "help_$c.out" || p+=" --help: -h, --help not listed;"
  run_cli "h_$c" "$c" -h
  [ "$rc" -eq 0 ] && [ -z "$err" ] || p+=" -h: exit status $rc, stderr '$err';"
  cmp -s "help_$c.out" "h_$c.out" || p+=" -h differs from --help;"
  run_cli "helpcmd_$c" help "$c"
  [ "$rc" -eq 0 ] && cmp -s "help_$c.out" "helpcmd_$c.out" || p+=" 'dtsim help $c' differs from --help;"
  # --help wins wherever it stands, even after a model and other options
  if [ "$c" = g ]; then other="--teeth 3"; else other="$model --set s1.k=5"; fi
  # shellcheck disable=SC2086
  run_cli "late_$c" "$c" $other --help
  [ "$rc" -eq 0 ] && cmp -s "help_$c.out" "late_$c.out" || p+=" --help after other arguments: exit $rc;"
  [ "$(options "$c" | wc -l)" -ge 2 ] || p+=" fewer than 2 options listed;"
  report "help_$c" "$p"
done

# --- 2. an unknown option: exit 2, the message and the usage on stderr --------------
for c in $cmds; do
  p=""
  pos "$c"
  run_cli "bogus_$c" "$c" "${P[@]}" --bogus
  [ "$rc" -eq 2 ] || p+=" exit status $rc (expected 2);"
  grep -qF "dtsim $c: unknown option '--bogus'" "bogus_$c.err" || p+=" no \"unknown option '--bogus'\";"
  grep -qF "usage: dtsim $c " "bogus_$c.err" || p+=" no usage on stderr;"
  [ -z "$out" ] || p+=" output on stdout;"
  run_cli "short_$c" "$c" "${P[@]}" -Z
  [ "$rc" -eq 2 ] && grep -qF "unknown option '-Z'" "short_$c.err" || p+=" -Z: exit $rc, '$err';"
  report "unknown_option_$c" "$p"
done

# --- 3. every valued option without its value: exit 2, "needs a value" --------------
for c in $cmds; do
  p=""
  n=0
  pos "$c"
  for o in $(valued "$c"); do
    n=$((n + 1))
    run_cli "missing_$c" "$c" "${P[@]}" "$o"
    [ "$rc" -eq 2 ] || p+=" $o: exit status $rc (expected 2);"
    grep -qF "dtsim $c: $o needs a value" "missing_$c.err" || p+=" $o: stderr '$(head -n 1 "missing_$c.err")';"
    grep -qF "usage: dtsim $c " "missing_$c.err" || p+=" $o: no usage on stderr;"
    [ -z "$out" ] || p+=" $o: output on stdout;"
  done
  [ "$n" -ge 1 ] || p+=" no valued option found in the help;"
  report "missing_value_$c ($n options)" "$p"
done

# --- 4. spellings: no abbreviations, --opt=value, a flag takes no value, one model -----
{
  p=""
  run_cli abbrev run "$model" --rt 1e-6
  [ "$rc" -eq 2 ] && grep -qF "unknown option '--rt'" abbrev.err || p+=" --rt accepted (exit $rc);"
  run_cli abbrev2 modes "$model" --load-sc=2
  [ "$rc" -eq 2 ] && grep -qF "unknown option '--load-sc'" abbrev2.err || p+=" --load-sc=2 accepted (exit $rc);"
  run_cli ambiguous modes "$model" --load=2
  [ "$rc" -eq 2 ] && grep -qF "unknown option '--load'" ambiguous.err || p+=" --load=2: exit $rc '$err';"
  run_cli eq run "$model" --t-end=0.005 --set=s1.k=50
  cp eq.out eq.csv
  run_cli sep run "$model" --t-end 0.005 --set s1.k=50
  [ "$rc" -eq 0 ] && cmp -s eq.csv sep.out || p+=" --opt=value differs from --opt value;"
  [ "$(tail -n 1 eq.csv | cut -d, -f1)" = "0.005" ] || p+=" --t-end=0.005 ends at $(tail -n 1 eq.csv | cut -d, -f1);"
  run_cli flagval run "$model" --stats=yes
  [ "$rc" -eq 2 ] && grep -qF "'--stats=yes' takes no value" flagval.err || p+=" --stats=yes: exit $rc '$err';"
  run_cli twomodels run "$model" "$model"
  [ "$rc" -eq 2 ] && grep -qF "unexpected argument" twomodels.err || p+=" two models: exit $rc;"
  run_cli nomodel modes --json x.json
  [ "$rc" -eq 2 ] && grep -qF "dtsim modes: missing MODEL.yaml" nomodel.err || p+=" no model: exit $rc;"
  run_cli required sweep "$model" --freq 1:2 --points 3
  [ "$rc" -eq 2 ] && grep -qF "missing --excite INERTIA" required.err || p+=" required option: exit $rc;"
  # the model file may come after the options (getopt_long permutes)
  run_cli late run --t-end 0.005 --set s1.k=50 "$model"
  [ "$rc" -eq 0 ] && cmp -s eq.csv late.out || p+=" model after the options: exit $rc;"
  POSIXLY_CORRECT=1 run_cli posix run "$model" --t-end 0.005 --set s1.k=50
  [ "$rc" -eq 0 ] && cmp -s eq.csv posix.out || p+=" options after the model with POSIXLY_CORRECT: exit $rc;"
  run_cli dashdash run --t-end 0.005 --set s1.k=50 -- "$model"
  [ "$rc" -eq 0 ] && cmp -s eq.csv dashdash.out || p+=" the model after --: exit $rc;"
  run_cli intrange sweep "$model" --excite motor --freq 1:2 --points 2.5
  [ "$rc" -eq 2 ] && grep -qF -- "--points must be an integer 2..1000000, got '2.5'" intrange.err ||
    p+=" --points 2.5: exit $rc '$err';"
  run_cli lower run "$model" --rtol 0
  [ "$rc" -eq 2 ] && grep -qF -- "--rtol must be > 0, got '0'" lower.err || p+=" --rtol 0: exit $rc '$err';"
  report option_spellings "$p"
}

# --- 5. dtsim --help, --version, no command, unknown command -----------------------------
{
  p=""
  run_cli top --help
  [ "$rc" -eq 0 ] && [ -z "$err" ] || p+=" --help: exit $rc, stderr '$err';"
  for c in $cmds; do grep -qE "^  $c " top.out || p+=" '$c' not in dtsim --help;"; done
  run_cli top_h -h
  cmp -s top.out top_h.out || p+=" -h differs;"
  run_cli none
  [ "$rc" -eq 2 ] && [ -z "$out" ] && grep -q '^usage: dtsim COMMAND' none.err || p+=" no command: exit $rc;"
  run_cli frob frobnicate
  [ "$rc" -eq 2 ] && grep -qF "unknown command 'frobnicate'" frob.err || p+=" unknown command: exit $rc;"
  run_cli helpfrob help frobnicate
  [ "$rc" -eq 2 ] && [ -z "$out" ] && grep -qF "unknown command 'frobnicate'" helpfrob.err ||
    p+=" help of an unknown command: exit $rc;"
  want=$(sed -nE 's/^project\(dtsim VERSION ([0-9.]+).*/\1/p' "$src/CMakeLists.txt")
  run_cli version --version
  [ "$rc" -eq 0 ] && [ "$out" = "dtsim $want" ] || p+=" --version: '$out' (project VERSION $want);"
  report top_level "$p"
}

# --- 6. no type knowledge in cli/: no comparison with an element type's name -----------
{
  p=""
  hits=$(grep -n 'type->name' "$src"/cli/*.c | grep -E 'strcmp|==' || true)
  [ -z "$hits" ] || p+=" $hits"
  report no_type_names_in_cli "$p"
}

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
