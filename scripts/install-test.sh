#!/usr/bin/env bash
# Checks an installed r2r tree as a user would use it, after scripts/build-example-plugin.sh installed the build
# tree to <work>/prefix and the out-of-tree example plugin into it (ctest: install_test, fixture
# example_plugin_build):
#   - the installed executables carry a RUNPATH relative to themselves and start without LD_LIBRARY_PATH, also
#     after the whole prefix is moved elsewhere;
#   - `r2rd --check` accepts the installed config; `r2r-sim operate` writes its files and figure (the installed
#     gnuplot scripts);
#   - r2r.pc: a program built with `pkg-config --cflags --libs r2r` links and runs, and finds the plugins in
#     pkg-config's plugindir; the example plugin built with `pkg-config --cflags r2r` and its plugin_flags
#     alone loads;
#   - the out-of-tree plugin, installed with a plain `cmake --install`, sits in the installed plugin directory
#     and the installed r2rd and r2r-sim run it by id, with no R2R_PLUGIN_PATH;
#   - the installed units name the prefix's paths and pass `systemd-analyze verify` (when systemd-analyze is
#     there); the template's ExecStart, run as systemd would run instance `relay1` (STATE_DIRECTORY,
#     RUNTIME_DIRECTORY), keeps its state in the instance's directory.
# Usage: scripts/install-test.sh [build-dir (default: build)] [work-dir (default: <build>/example-plugin)]
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source_dir="$(dirname "$here")"
build_dir="$(cd "${1:-$source_dir/build}" && pwd)"
work="${2:-$build_dir/example-plugin}"
prefix="$work/prefix"
scratch="$work/install-test"
rm -rf "$scratch"
mkdir -p "$scratch"
unset LD_LIBRARY_PATH R2R_PLUGIN_PATH R2RD_SOCKET

failures=0
pass() { echo "ok: $*"; }
fail() { echo "FAILED: $*" >&2; failures=$((failures + 1)); }
check() {  # check DESCRIPTION COMMAND...: the command must succeed
  local what="$1"
  shift
  if "$@" >"$scratch/last.out" 2>&1; then pass "$what"; else fail "$what: $* ->"; sed 's/^/    /' "$scratch/last.out" >&2; fi
}

[ -x "$prefix/sbin/r2rd" ] || { echo "install-test: no installed tree at $prefix (run scripts/build-example-plugin.sh)" >&2; exit 1; }
version="$(sed -n 's/^project(r2r VERSION \([0-9.]*\).*/\1/p' "$source_dir/CMakeLists.txt")"
libdir="$(cd "$(dirname "$(find "$prefix" -name 'libr2r.so.0' | head -n 1)")" && pwd)"
plugin_dir="$libdir/r2r/plugins"

# RUNPATH relative to the executable.
for exe in sbin/r2rd bin/r2rctl bin/r2r-sim bin/r2r-fake-driver; do
  runpath="$(readelf -d "$prefix/$exe" | sed -n 's/.*(RUNPATH).*\[\(.*\)\]/\1/p')"
  case "$runpath" in
    '$ORIGIN/'*) pass "$exe RUNPATH $runpath" ;;
    *) fail "$exe: RUNPATH is '$runpath', expected \$ORIGIN/..." ;;
  esac
  readelf -d "$prefix/$exe" | grep -q 'NEEDED.*\[libr2r\.so\.0\]' || continue  # r2rctl does not link it
  resolved="$(cd "$prefix/$(dirname "$exe")" && ldd "./$(basename "$exe")" | sed -n 's/.*libr2r\.so\.0 => \([^ ]*\).*/\1/p')"
  [ "$(readlink -f "$resolved")" = "$(readlink -f "$libdir/libr2r.so.0")" ] &&
    pass "$exe loads the installed libr2r" || fail "$exe loads libr2r from '$resolved', not $libdir"
done
check "installed --version" sh -c "'$prefix/sbin/r2rd' --version | grep -qx '$version'"
check "r2rd --check on the installed config" "$prefix/sbin/r2rd" --check --config "$prefix/etc/r2r/r2rd.yaml"

# r2r-sim operate, from the prefix and from a copy of it elsewhere (nothing absolute inside).
check "installed r2r-sim operate" "$prefix/bin/r2r-sim" operate --config "$prefix/etc/r2r/r2rd.yaml" --out "$scratch/operate"
for f in operation.csv summary.json; do
  [ -s "$scratch/operate/$f" ] && pass "operate wrote $f" || fail "operate did not write $f"
done
if command -v gnuplot >/dev/null 2>&1; then
  [ "$(head -c 4 "$scratch/operate/operation.png" | od -An -c | tr -d ' ')" = "211PNG" ] &&
    pass "operate drew operation.png with the installed plot script" || fail "operate wrote no operation.png"
fi
cp -a "$prefix" "$scratch/moved"
check "r2r-sim from a moved prefix" "$scratch/moved/bin/r2r-sim" operate --config "$scratch/moved/etc/r2r/r2rd.yaml" \
  --out "$scratch/operate-moved" --no-plot
cmp -s "$scratch/operate/operation.csv" "$scratch/operate-moved/operation.csv" &&
  pass "the moved prefix computes the same operation" || fail "operation.csv differs after moving the prefix"

# pkg-config.
export PKG_CONFIG_PATH="$libdir/pkgconfig"
check "pkg-config --modversion r2r = $version" sh -c "[ \"\$(pkg-config --modversion r2r)\" = '$version' ]"
check "pkg-config plugindir is the installed plugin directory" \
  sh -c "[ \"\$(readlink -f \"\$(pkg-config --variable=plugindir r2r)\")\" = '$(readlink -f "$plugin_dir")' ]"
# With the tree's compiler and sanitizers (a sanitized libr2r needs a sanitized program).
cxx="$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$build_dir/CMakeCache.txt")"
sanitize="$(sed -n 's/^R2R_SANITIZE:[A-Z]*=//p' "$build_dir/CMakeCache.txt")"
sanitize_flags=()
if [ -n "$sanitize" ]; then sanitize_flags=("-fsanitize=${sanitize//;/,}"); fi
# shellcheck disable=SC2046
if "${cxx:-c++}" -std=c++20 -O1 "${sanitize_flags[@]}" -o "$scratch/consumer" "$source_dir/tests/install/pkgconfig_consumer.cpp" \
     $(pkg-config --cflags --libs r2r) -Wl,-rpath,"$libdir" 2>"$scratch/consumer.log"; then
  pass "a program builds with pkg-config --cflags --libs r2r"
  check "it runs and loads nelder_mead from plugindir" "$scratch/consumer" "$(pkg-config --variable=plugindir r2r)"
else
  fail "pkg-config build of tests/install/pkgconfig_consumer.cpp:"
  sed 's/^/    /' "$scratch/consumer.log" >&2
fi
# The example plugin built with nothing but pkg-config (its Cflags and plugin_flags; no -lr2r), then loaded.
mkdir -p "$scratch/pc-plugin"
# shellcheck disable=SC2046
if "${cxx:-c++}" $(pkg-config --cflags r2r) $(pkg-config --variable=plugin_flags r2r) "${sanitize_flags[@]}" \
     -o "$scratch/pc-plugin/r2r_strategy_coordinate_search.so" "$source_dir/sdk/examples/strategy_example/coordinate_search.cpp" \
     2>"$scratch/pc-plugin.log"; then
  pass "the example plugin builds with pkg-config alone"
  check "and loads (id coordinate_search)" "$scratch/consumer" "$scratch/pc-plugin" coordinate_search
else
  fail "pkg-config build of the example plugin:"
  sed 's/^/    /' "$scratch/pc-plugin.log" >&2
fi

# The out-of-tree plugin, deployed by `cmake --install` of its project into the installed plugin directory.
[ -f "$plugin_dir/r2r_strategy_coordinate_search.so" ] &&
  pass "cmake --install of the plugin project put it into $plugin_dir" ||
  fail "r2r_strategy_coordinate_search.so is not in the installed plugin directory $plugin_dir"
[ "$(xargs -n1 readlink -f <"$work/build/install_manifest.txt")" = \
  "$(readlink -f "$plugin_dir")/r2r_strategy_coordinate_search.so" ] && pass "and nowhere else" || fail "cmake --install of the plugin wrote: $(cat "$work/build/install_manifest.txt")"
grep -q '^CMAKE_BUILD_TYPE:STRING=RelWithDebInfo$' "$work/build/CMakeCache.txt" &&
  pass "the example defaults to an optimized build" || fail "the example's build type is not RelWithDebInfo"
sed 's/^\(  id: \)nelder_mead.*/\1coordinate_search/' "$prefix/etc/r2r/r2rd.yaml" >"$scratch/cs.yaml"
grep -q '^  id: coordinate_search$' "$scratch/cs.yaml" || fail "could not write a config with strategy coordinate_search"
check "installed r2rd runs coordinate_search (no R2R_PLUGIN_PATH)" "$prefix/sbin/r2rd" --config "$scratch/cs.yaml" \
  --state-dir "$scratch/cs-state" --socket "$scratch/cs.sock" --trigger continuous --operations 5
records="$(cat "$scratch"/cs-state/history/*.jsonl 2>/dev/null | grep -c '"strategy":"coordinate_search"' || true)"
[ "$records" = 5 ] && pass "its history holds 5 coordinate_search operations" ||
  fail "expected 5 coordinate_search records in $scratch/cs-state/history, found $records"
check "installed r2r-sim runs coordinate_search" "$prefix/bin/r2r-sim" run --config "$prefix/etc/r2r/r2rd.yaml" \
  --strategy coordinate_search --operations 20 --out "$scratch/run" --no-plot --quiet
grep -q "\"file\": \"$(readlink -f "$plugin_dir")/r2r_strategy_coordinate_search.so\"" "$scratch/run/summary.json" &&
  pass "r2r-sim took it from the installed plugin directory" || fail "summary.json names another plugin file"

# The units, with the prefix's paths.
units="$prefix/lib/systemd/system"
grep -qx "ExecStart=$prefix/sbin/r2rd --config $prefix/etc/r2r/r2rd.yaml" "$units/r2rd.service" &&
  pass "r2rd.service names the prefix's paths" || fail "r2rd.service ExecStart: $(grep ExecStart= "$units/r2rd.service")"
grep -qx "ExecStart=$prefix/sbin/r2rd --config $prefix/etc/r2r/%i.yaml" "$units/r2rd@.service" &&
  pass "r2rd@.service names the prefix's paths" || fail "r2rd@.service ExecStart: $(grep ExecStart= "$units/r2rd@.service")"
[ -f "$prefix/lib/sysusers.d/r2rd.conf" ] && pass "sysusers entry installed" || fail "no lib/sysusers.d/r2rd.conf"
if command -v systemd-analyze >/dev/null 2>&1; then
  cp "$units/r2rd.service" "$units/r2rd@.service" "$units/r2rd.target" "$scratch/"
  cp "$units/r2rd@.service" "$scratch/r2rd@relay1.service"
  # Documentation= names man:r2rd(8) and man:r2rctl(1): verify finds them among the prefix's manual pages (when
  # help2man made them; else it is not asked to look).
  man_check=(--man=no)
  if [ -f "$prefix/share/man/man8/r2rd.8.gz" ]; then man_check=(); fi
  check "systemd-analyze verify of the installed units${man_check[*]:+ (${man_check[*]})}" \
    env MANPATH="$prefix/share/man" sh -c "cd '$scratch' && out=\$(systemd-analyze verify ${man_check[*]} ./r2rd.service ./r2rd@relay1.service ./r2rd.target 2>&1) && [ -z \"\$out\" ] || { echo \"\$out\"; false; }"
else
  echo "skipped: systemd-analyze is not installed, the installed units are not verified"
fi
# Instance relay1 as systemd would start it: ExecStart with %i expanded, the directories in the environment.
exec_start="$(sed -n 's/^ExecStart=//p' "$units/r2rd@.service" | sed 's/%i/relay1/g')"
cp "$prefix/etc/r2r/r2rd.yaml" "$prefix/etc/r2r/relay1.yaml"
mkdir -p "$scratch/var/lib/r2rd/relay1" "$scratch/run/r2rd/relay1"
# shellcheck disable=SC2086
check "the template's ExecStart for relay1" env STATE_DIRECTORY="$scratch/var/lib/r2rd/relay1" \
  RUNTIME_DIRECTORY="$scratch/run/r2rd/relay1" $exec_start --operations 3
rm -f "$prefix/etc/r2r/relay1.yaml"
[ -f "$scratch/var/lib/r2rd/relay1/state" ] && pass "instance relay1 kept its state in its StateDirectory" ||
  fail "no state file in $scratch/var/lib/r2rd/relay1"

if [ "$failures" -ne 0 ]; then
  echo "install-test: $failures check(s) failed" >&2
  exit 1
fi
echo "install-test: every check passed"
