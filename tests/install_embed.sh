#!/usr/bin/env bash
# Install test (run by .ci/test after the -Werror build): `cmake --install`
# into a temporary prefix, then check the installed tree (dtsim, the shared
# library and its SONAME, the public headers, the CMake package, dtsim.pc),
# compile every public header on its own, build examples/embed there with
# both pkg-config (its Makefile) and find_package (its CMakeLists.txt), run
# both against the closed form w(1 s) = 20 (1 - e^-2) rad/s, and build again
# after moving the prefix (the package files are relocatable).
#
# usage: bash tests/install_embed.sh BUILD_DIR SOURCE_ROOT
build=$(cd "${1:-.}" && pwd) || exit 2
. "$(dirname "${BASH_SOURCE[0]}")/lib_cli.sh" "$build/dtsim" "$2"
version=$(sed -nE 's/^project\(dtsim VERSION ([0-9]+\.[0-9]+\.[0-9]+).*/\1/p' "$src/CMakeLists.txt")
major=${version%%.*}
minor=${version#*.}
minor=${minor%%.*}
if [ "$major" -eq 0 ]; then soname=libdtsim.so.$major.$minor; else soname=libdtsim.so.$major; fi

prefix=$work/prefix
cmake --install "$build" --prefix "$prefix" >install.log 2>&1 || { cat install.log; exit 1; }
libdir=$(dirname "$(find "$prefix" -name libdtsim.so -print -quit)")

# check_embed NAME BINARY: the program's output against the closed form
check_embed() {
  local p=""
  (cd "$work/src" && "$2" embed.yaml >"$work/$1.out" 2>"$work/$1.err") || p+=" exit status $?: $(cat "$work/$1.err");"
  grep -qF "libdtsim $version (headers $version)" "$work/$1.out" || p+=" version line: $(head -n 1 "$work/$1.out");"
  local w
  w=$(sed -nE 's/^motor\.J = 0\.03 kg\.m2: 101 rows, motor_speed\(1 s\) = ([-0-9.e+]+) rad\/s, .*/\1/p' "$work/$1.out")
  awk -v w="$w" 'BEGIN { e = 20 * (1 - exp(-2)); d = w - e; exit !(w != "" && d < 1e-7 * e && -d < 1e-7 * e) }' ||
    p+=" output (J = 0.03, 101 rows, w(1 s) within 1e-7 of 20 (1 - e^-2)): $(tail -n 1 "$work/$1.out");"
  report "$1" "$p"
}

# --- 1. the installed tree -----------------------------------------------------------------
{
  p=""
  [ -x "$prefix/bin/dtsim" ] || p+=" no bin/dtsim;"
  [ "$("$prefix/bin/dtsim" --version)" = "dtsim $version" ] || p+=" dtsim --version: $("$prefix/bin/dtsim" --version);"
  [ -f "$libdir/libdtsim.so.$version" ] || p+=" no libdtsim.so.$version;"
  [ "$(readlink "$libdir/$soname")" = "libdtsim.so.$version" ] || p+=" $soname is not a link to it;"
  [ "$(readlink "$libdir/libdtsim.so")" = "$soname" ] || p+=" libdtsim.so is not a link to $soname;"
  objdump -p "$libdir/libdtsim.so.$version" | grep -qE "SONAME +$soname\$" || p+=" SONAME is not $soname;"
  for sym in dt_model_load dt_param_find dt_param_set dt_model_clone dt_simulate dt_version dt_modes_write_json \
    dt_sweep_write_csv dt_fit_write_json; do
    nm -D --defined-only "$libdir/libdtsim.so" | grep -qE " T $sym\$" || p+=" $sym not exported;"
  done
  [ -f "$prefix/include/dtsim/dtsim.h" ] && [ -f "$prefix/include/dtsim/version.h" ] || p+=" no dtsim.h / version.h;"
  grep -qF "#define DTSIM_VERSION       \"$version\"" "$prefix/include/dtsim/version.h" || p+=" version.h is not $version;"
  grep -rlq "Private to" "$prefix/include" && p+=" a private header is installed;"
  [ -f "$libdir/pkgconfig/dtsim.pc" ] || p+=" no dtsim.pc;"
  for f in dtsimConfig.cmake dtsimConfigVersion.cmake dtsimTargets.cmake; do
    [ -f "$libdir/cmake/dtsim/$f" ] || p+=" no cmake/dtsim/$f;"
  done
  # every header the umbrella includes is installed (and what they include: see 2.)
  for h in $(sed -nE 's/^#include "([a-z]+\/[a-z_]+\.h)".*/\1/p' "$src/include/dtsim/dtsim.h" | sed 's#^dtsim/##'); do
    [ -f "$prefix/include/dtsim/$h" ] || p+=" $h not installed;"
  done
  report installed_tree "$p"
}

# --- 2. every installed header compiles on its own, strictly (so what it includes is installed) --
{
  p=""
  n=0
  for h in $(cd "$prefix/include" && find dtsim -name '*.h' | sort); do
    n=$((n + 1))
    printf '#include <%s>\nint main(void) { return 0; }\n' "$h" >hdr.c
    cc -std=c11 -Wall -Wextra -Wpedantic -Werror -I"$prefix/include" -c hdr.c -o hdr.o 2>hdr.err ||
      p+=" $h: $(head -c 300 hdr.err);"
  done
  report "headers_compile_alone ($n)" "$p"
}

# --- 3. examples/embed with pkg-config (its Makefile) ----------------------------------------
cp -r "$src/examples/embed" "$work/src"
rm -f "$work/src/embed"
{
  p=""
  export PKG_CONFIG_PATH=$libdir/pkgconfig
  [ "$(pkg-config --modversion dtsim)" = "$version" ] || p+=" pkg-config --modversion: $(pkg-config --modversion dtsim);"
  make -C "$work/src" CFLAGS="-O2 -Wall -Wextra -Werror" >make.log 2>&1 || p+=" make: $(tail -c 400 make.log);"
  report embed_pkgconfig_build "$p"
  unset PKG_CONFIG_PATH
}
check_embed embed_pkgconfig_run "$work/src/embed"

# --- 4. examples/embed with find_package (its CMakeLists.txt) --------------------------------
{
  p=""
  cmake -S "$work/src" -B "$work/cm" -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_C_FLAGS="-Werror" >cm.log 2>&1 &&
    cmake --build "$work/cm" >>cm.log 2>&1 || p+=" cmake: $(tail -c 400 cm.log);"
  report embed_find_package_build "$p"
}
check_embed embed_find_package_run "$work/cm/embed"

# --- 5. the prefix moved: both package files still find it ---------------------------------
{
  p=""
  mv "$prefix" "$work/moved"
  mlib=${libdir/$prefix/$work/moved}
  PKG_CONFIG_PATH=$mlib/pkgconfig pkg-config --cflags dtsim | grep -qF -- "-I$work/moved/" ||
    p+=" pkg-config --cflags: $(PKG_CONFIG_PATH=$mlib/pkgconfig pkg-config --cflags dtsim);"
  cmake -S "$work/src" -B "$work/cm2" -DCMAKE_PREFIX_PATH="$work/moved" >cm2.log 2>&1 &&
    cmake --build "$work/cm2" >>cm2.log 2>&1 || p+=" find_package after the move: $(tail -c 400 cm2.log);"
  grep -qF "$work/moved" "$work/cm2/CMakeCache.txt" || p+=" the package did not come from the moved prefix;"
  report relocatable_prefix "$p"
}
check_embed embed_moved_prefix_run "$work/cm2/embed"

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
