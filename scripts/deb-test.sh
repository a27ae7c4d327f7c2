#!/usr/bin/env bash
# The Debian packages, built and installed on this machine as an administrator would (CI runs it as root):
#   1. `cpack -G DEB` in the build tree: libr2r0_<v>-1_<arch>.deb (the shared libraries in the multiarch
#      directory, shlibs, ldconfig trigger), r2r_<v>-1_<arch>.deb and r2r-dev_<v>-1_<arch>.deb, with the expected
#      files, conffiles and dependencies;
#   2. `apt-get install` of the three: the r2r user exists, the files are under /usr and /etc/r2r, pkg-config
#      names the multiarch paths, `systemd-analyze verify` accepts the installed units (r2rd.service, an instance
#      of r2rd@.service, r2rd.target) and finds the manual pages they name;
#   3. the units' ExecStart run under the package's paths as systemd would run them (no systemd as PID 1 here):
#      as user r2r, with UMask 0027, STATE_DIRECTORY=/var/lib/r2rd and RUNTIME_DIRECTORY=/run/r2rd (and
#      /var/lib/r2rd/NAME, /run/r2rd/NAME for instance NAME); r2rctl finds them at its default socket and by
#      --instance, and `r2rctl list` lists them;
#   4. the out-of-tree example plugin built against the installed r2r-dev (find_package(r2r) with no hint) and
#      `cmake --install`ed lands in the administrator's directory /usr/local/lib/r2r/plugins, not dpkg's, where
#      the installed r2r-sim finds it; a copy of an installed plugin there shadows the packaged one;
#   5. `apt-get purge`: the files are gone. Purged as well when a check fails.
# Step 1 also runs lintian on the three packages: any error or warning fails.
# Usage: scripts/deb-test.sh [build-dir (default: build)]. Needs root (apt-get, the r2r user); skips otherwise.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
source_dir="$(dirname "$here")"
build_dir="$(cd "${1:-$source_dir/build}" && pwd)"
if [ "$(id -u)" -ne 0 ]; then
  echo "deb-test: skipped: installing a package and running as user r2r need root"
  exit 0
fi
for p in r2r r2r-dev libr2r0; do
  if dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed"; then
    echo "deb-test: the package $p is installed already; remove it first (apt-get purge r2r-dev r2r libr2r0)" >&2
    exit 1
  fi
done
local_plugins=/usr/local/lib/r2r/plugins
if [ -e "$local_plugins" ]; then
  echo "deb-test: $local_plugins exists already (this test puts plugins there and removes it)" >&2
  exit 1
fi
multiarch="$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || gcc -print-multiarch)"
libdir="/usr/lib/$multiarch"

t0=$SECONDS
work="$build_dir/deb-test"
rm -rf "$work"
mkdir -p "$work"
failures=0
pids=()
pass() { echo "ok: $*"; }
fail() { echo "FAILED: $*" >&2; failures=$((failures + 1)); }
check() {  # check DESCRIPTION COMMAND...
  local what="$1"
  shift
  if "$@" >"$work/last.out" 2>&1; then pass "$what"; else fail "$what: $* ->"; sed 's/^/    /' "$work/last.out" >&2; fi
}
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$local_plugins" /etc/r2r/relay1.yaml
  rmdir /usr/local/lib/r2r 2>/dev/null || true
  DEBIAN_FRONTEND=noninteractive apt-get purge -y r2r-dev r2r libr2r0 >"$work/purge.log" 2>&1 || true
  rm -rf /run/r2rd
}
trap cleanup EXIT

# 1. Build the packages.
(cd "$build_dir" && cpack -G DEB -B "$work/packages") >"$work/cpack.log" 2>&1 ||
  { cat "$work/cpack.log" >&2; echo "deb-test: cpack failed" >&2; exit 1; }
lib="$(ls "$work"/packages/libr2r0_*.deb)"
deb="$(ls "$work"/packages/r2r_*.deb)"
dev="$(ls "$work"/packages/r2r-dev_*.deb)"
pass "cpack wrote $(basename "$lib") ($(du -k "$lib" | cut -f1) KiB), $(basename "$deb") ($(du -k "$deb" | cut -f1) KiB) and $(basename "$dev") ($(du -k "$dev" | cut -f1) KiB)"
dpkg-deb -c "$lib" | awk '{print $6}' | sed 's|^\./|/|' >"$work/libr2r0.files"
dpkg-deb -c "$deb" | awk '{print $6}' | sed 's|^\./|/|' >"$work/r2r.files"
dpkg-deb -c "$dev" | awk '{print $6}' | sed 's|^\./|/|' >"$work/r2r-dev.files"
for f in "$libdir/libr2r.so.0" "$libdir/libr2r-driver.so.0" /usr/share/doc/libr2r0/copyright \
         /usr/share/doc/libr2r0/changelog.Debian.gz; do
  grep -qx "$f" "$work/libr2r0.files" && pass "libr2r0 ships $f" || fail "libr2r0 does not ship $f"
done
[ "$(grep -c '/bin/\|/sbin/\|/plugins/\|/include/' "$work/libr2r0.files")" -eq 0 ] &&
  pass "libr2r0 holds the libraries only" || fail "libr2r0 holds more than the libraries: $(grep '/bin/\|/plugins/\|/include/' "$work/libr2r0.files" | tr '\n' ' ')"
dpkg-deb -e "$lib" "$work/libr2r0.control"
grep -qx "libr2r 0 libr2r0 (>= [0-9.]*-1)" "$work/libr2r0.control/shlibs" &&
  grep -qx "libr2r-driver 0 libr2r0 (>= [0-9.]*-1)" "$work/libr2r0.control/shlibs" &&
  pass "libr2r0's shlibs name both libraries" || fail "libr2r0's shlibs: $(cat "$work/libr2r0.control/shlibs" 2>&1)"
grep -qx "activate-noawait ldconfig" "$work/libr2r0.control/triggers" && [ ! -e "$work/libr2r0.control/postinst" ] &&
  [ ! -e "$work/libr2r0.control/postrm" ] && pass "libr2r0 activates the ldconfig trigger, with no maintainer script" ||
  fail "libr2r0's control: $(ls "$work/libr2r0.control")"
grep -q '/lib[^/]*\.so' "$work/r2r.files" && fail "r2r ships a shared library: $(grep '/lib[^/]*\.so' "$work/r2r.files")" ||
  pass "no shared library in r2r (they are libr2r0's)"
for f in /usr/sbin/r2rd /usr/bin/r2rctl /usr/bin/r2r-sim /usr/bin/r2r-fake-driver \
         "$libdir/r2r/plugins/r2r_strategy_nelder_mead.so" "$libdir/r2r/plugins/r2r_strategy_r2r_dm.so" \
         /etc/r2r/r2rd.yaml /usr/lib/systemd/system/r2rd.service /usr/lib/systemd/system/r2rd@.service \
         /usr/lib/sysusers.d/r2rd.conf /usr/share/r2r/plot/mc_bands.gp /usr/share/doc/r2r/daemon.md; do
  grep -qx "$f" "$work/r2r.files" && pass "r2r ships $f" || fail "r2r does not ship $f"
done
for f in /usr/include/r2r/sdk/strategy_abi.h "$libdir/cmake/r2r/r2rConfig.cmake" "$libdir/pkgconfig/r2r.pc" \
         "$libdir/cmake/r2r-driver/r2r-driver-config.cmake" "$libdir/pkgconfig/r2r-driver.pc" "$libdir/libr2r.so" \
         "$libdir/libr2r-driver.so"; do
  grep -qx "$f" "$work/r2r-dev.files" && pass "r2r-dev ships $f" || fail "r2r-dev does not ship $f"
done
grep -q '/include/' "$work/r2r.files" && fail "r2r ships headers (they belong to r2r-dev)" || pass "no headers in r2r"
dpkg-deb -f "$dev" Depends | grep -q "^r2r (= .*libr2r0 (= " && pass "r2r-dev depends on its r2r and libr2r0" ||
  fail "r2r-dev's Depends: $(dpkg-deb -f "$dev" Depends)"
dpkg-deb -f "$deb" Depends | grep -q "libr2r0 (= " && pass "r2r depends on its libr2r0" ||
  fail "r2r does not depend on libr2r0: $(dpkg-deb -f "$deb" Depends)"
dpkg-deb -f "$deb" Depends | grep -q "libyaml-cpp" && pass "r2r's shared-library dependencies are computed" ||
  fail "r2r's Depends lack libyaml-cpp: $(dpkg-deb -f "$deb" Depends)"

for f in /usr/share/doc/r2r/copyright /usr/share/doc/r2r/changelog.Debian.gz /usr/share/doc/r2r/config.md \
         /usr/share/doc/r2r/examples/paper.yaml /usr/share/doc/r2r/examples/nominal.yaml \
         /usr/lib/systemd/system/r2rd.target; do
  grep -qx "$f" "$work/r2r.files" && pass "r2r ships $f" || fail "r2r does not ship $f"
done
if command -v help2man >/dev/null 2>&1; then
  for f in /usr/share/man/man8/r2rd.8.gz /usr/share/man/man1/r2rctl.1.gz /usr/share/man/man1/r2r-sim.1.gz \
           /usr/share/man/man1/r2r-fake-driver.1.gz; do
    grep -qx "$f" "$work/r2r.files" && pass "r2r ships $f" || fail "r2r does not ship $f"
  done
fi
for f in /usr/share/doc/r2r-dev/copyright /usr/share/doc/r2r-dev/changelog.Debian.gz; do
  grep -qx "$f" "$work/r2r-dev.files" && pass "r2r-dev ships $f" || fail "r2r-dev does not ship $f"
done
dpkg-deb -f "$deb" Maintainer | grep -q '@localhost' && fail "the maintainer's address is @localhost" ||
  pass "maintainer: $(dpkg-deb -f "$deb" Maintainer) (-DR2R_PACKAGE_MAINTAINER)"

# lintian (when installed): no error and no warning. (The packages' own overrides,
# /usr/share/lintian/overrides/*, say why each of them is there.)
if command -v lintian >/dev/null 2>&1; then
  lintian --tag-display-limit 0 "$lib" "$deb" "$dev" >"$work/lintian.txt" 2>&1 || true
  grep -E '^[EW]: ' "$work/lintian.txt" >"$work/lintian-new.txt" || true
  if [ -s "$work/lintian-new.txt" ]; then
    fail "lintian: $(wc -l <"$work/lintian-new.txt") errors or warnings:"
    sed 's/^/    /' "$work/lintian-new.txt" >&2
  else
    pass "lintian: no error or warning on the three packages"
  fi
else
  echo "deb-test: lintian is not installed: the packages are not linted (scripts/setup.sh installs it)"
fi

# 2. Install.
check "apt-get install ./$(basename "$lib") ./$(basename "$deb") ./$(basename "$dev")" \
  env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "$lib" "$deb" "$dev"
cached() {  # SONAME: the file ldconfig's cache resolves it to (through /lib, merged into /usr/lib), as a real path
  ldconfig -p | sed -n "s|^[[:space:]]*$1 (.*) => \(.*\)|\1|p" | head -n 1 | xargs -r readlink -f
}
for so in libr2r.so.0 libr2r-driver.so.0; do
  [ -n "$(cached "$so")" ] && [ "$(cached "$so")" = "$(readlink -f "$libdir/$so")" ] &&
    pass "the loader's cache (ldconfig trigger) has $so in $libdir" ||
    fail "ldconfig's cache resolves $so to '$(cached "$so")', not $libdir/$so"
done
check "the installed r2rd loads the installed libr2r" sh -c \
  "[ \"\$(readlink -f \"\$(ldd /usr/sbin/r2rd | sed -n 's/.*libr2r\.so\.0 => \([^ ]*\).*/\1/p')\")\" = \"\$(readlink -f $libdir/libr2r.so.0)\" ]"
check "the r2r user and group exist" getent passwd r2r
check "/etc/r2r/r2rd.yaml is a conffile" sh -c "dpkg-query -W -f='\${Conffiles}' r2r | grep -q /etc/r2r/r2rd.yaml"
check "installed r2rd --check" /usr/sbin/r2rd --check
version="$(sed -n 's/^project(r2r VERSION \([0-9.]*\).*/\1/p' "$source_dir/CMakeLists.txt")"
check "pkg-config finds r2r $version" sh -c "[ \"\$(pkg-config --modversion r2r)\" = '$version' ]"
check "pkg-config: r2r's and r2r-driver's libdir is $libdir" sh -c \
  "[ \"\$(pkg-config --variable=libdir r2r)\" = '$libdir' ] && [ \"\$(pkg-config --variable=libdir r2r-driver)\" = '$libdir' ]"
check "pkg-config: plugindir is $local_plugins, pkgplugindir $libdir/r2r/plugins" sh -c \
  "[ \"\$(pkg-config --variable=plugindir r2r)\" = '$local_plugins' ] && [ \"\$(pkg-config --variable=pkgplugindir r2r)\" = '$libdir/r2r/plugins' ]"
grep -qx "ExecStart=/usr/sbin/r2rd --config /etc/r2r/r2rd.yaml" /usr/lib/systemd/system/r2rd.service &&
  pass "r2rd.service runs /usr/sbin/r2rd on /etc/r2r/r2rd.yaml" || fail "r2rd.service: $(grep ExecStart= /usr/lib/systemd/system/r2rd.service)"
if command -v systemd-analyze >/dev/null 2>&1; then
  cp /usr/lib/systemd/system/r2rd@.service "$work/r2rd@relay1.service"
  # Documentation= names man:r2rd(8) and man:r2rctl(1): verify finds them when help2man made the pages.
  man_check=--man=no
  if [ -f /usr/share/man/man8/r2rd.8.gz ]; then man_check=--man=yes; fi
  check "systemd-analyze verify of the installed units ($man_check: their manual pages)" sh -c \
    "out=\$(cd '$work' && systemd-analyze verify $man_check /usr/lib/systemd/system/r2rd.service ./r2rd@relay1.service /usr/lib/systemd/system/r2rd.target 2>&1) && [ -z \"\$out\" ] || { echo \"\$out\"; false; }"
fi

# 3. The units' ExecStart as systemd would start them: user r2r, UMask=0027, its StateDirectory and
#    RuntimeDirectory created for it (owned by r2r, 0750) and named in the environment.
exec_start() {  # UNIT INSTANCE: the ExecStart line with %i expanded
  sed -n 's/^ExecStart=//p' "/usr/lib/systemd/system/$1" | sed "s/%i/$2/g"
}
start_unit() {  # NAME UNIT INSTANCE STATE RUNTIME [extra r2rd args...]: starts it in the background
  local name="$1" unit="$2" instance="$3" state="$4" runtime="$5"
  shift 5
  install -d -o r2r -g r2r -m 0750 "$state" "$runtime"
  # shellcheck disable=SC2046
  (umask 0027 && exec setpriv --reuid=r2r --regid=r2r --init-groups \
     env STATE_DIRECTORY="$state" RUNTIME_DIRECTORY="$runtime" $(exec_start "$unit" "$instance") "$@") \
    >"$work/$name.out" 2>"$work/$name.err" &
  pids+=("$!")
}
wait_socket() {
  for _ in $(seq 1 100); do [ -S "$1" ] && return 0; sleep 0.1; done
  return 1
}
stop_last() {  # SIGTERM to the last started daemon; its exit status must be 0
  local pid="${pids[-1]}"
  kill -TERM "$pid"
  wait "$pid"
}
mkdir -p /run/r2rd
start_unit single r2rd.service "" /var/lib/r2rd /run/r2rd --trigger manual
if wait_socket /run/r2rd/control.sock; then
  pass "r2rd.service's ExecStart runs as r2r and listens on /run/r2rd/control.sock"
  check "r2rctl at its default socket: operate" /usr/bin/r2rctl operate -n 3
  check "state in /var/lib/r2rd" sh -c "/usr/bin/r2rctl --json status | grep -q '\"state_dir\":\"/var/lib/r2rd\"'"
  check "r2rctl list shows it" sh -c "/usr/bin/r2rctl list | grep -q '^- .* /run/r2rd/control.sock'"
  check "it stops on SIGTERM with exit 0" stop_last
  [ "$(stat -c %U /var/lib/r2rd/state 2>/dev/null)" = r2r ] && pass "its state file belongs to r2r" ||
    fail "no state file of user r2r in /var/lib/r2rd: $(ls -l /var/lib/r2rd 2>&1)"
else
  fail "r2rd.service's ExecStart did not bind /run/r2rd/control.sock:"
  sed 's/^/    /' "$work/single.err" >&2
fi
rm -rf /run/r2rd/control.sock /run/r2rd/driver.sock
cp /etc/r2r/r2rd.yaml /etc/r2r/relay1.yaml
start_unit relay1 r2rd@.service relay1 /var/lib/r2rd/relay1 /run/r2rd/relay1 --trigger manual
if wait_socket /run/r2rd/relay1/control.sock; then
  pass "r2rd@relay1's ExecStart listens on /run/r2rd/relay1/control.sock"
  check "r2rctl -i relay1 operate" /usr/bin/r2rctl -i relay1 operate -n 2
  check "r2rctl list shows relay1" sh -c "/usr/bin/r2rctl list | grep -q '^relay1 '"
  check "relay1 keeps its state in /var/lib/r2rd/relay1" \
    sh -c "/usr/bin/r2rctl -i relay1 status --json | grep -q '\"state_dir\":\"/var/lib/r2rd/relay1\"'"
  check "it stops on SIGTERM with exit 0" stop_last
else
  fail "r2rd@relay1's ExecStart did not bind /run/r2rd/relay1/control.sock:"
  sed 's/^/    /' "$work/relay1.err" >&2
fi

# 4. A plugin built against the installed r2r-dev, deployed by cmake --install.
generator=()
if command -v ninja >/dev/null 2>&1; then generator=(-G Ninja); fi
check "the example plugin configures against the installed r2r-dev" \
  cmake -S "$source_dir/sdk/examples/strategy_example" -B "$work/plugin" "${generator[@]}"
check "and builds" cmake --build "$work/plugin" -j 2
check "cmake --install puts it into $local_plugins, not into the package's directory" \
  sh -c "cmake --install '$work/plugin' && [ -f $local_plugins/r2r_strategy_coordinate_search.so ] &&
         [ ! -e $libdir/r2r/plugins/r2r_strategy_coordinate_search.so ]"
strategy_file() { sed -n 's/.*"file": *"\([^"]*\)".*/\1/p' "$1/summary.json" | head -n 1; }
check "the installed r2r-sim runs it by id" /usr/bin/r2r-sim run --config /etc/r2r/r2rd.yaml \
  --strategy coordinate_search --operations 10 --out "$work/run" --no-plot --quiet
[ "$(strategy_file "$work/run")" = "$local_plugins/r2r_strategy_coordinate_search.so" ] &&
  pass "from $local_plugins" || fail "coordinate_search ran from '$(strategy_file "$work/run")'"
# Shadowing: a plugin of the administrator's directory is used before the packaged one of the same id.
cp "$libdir/r2r/plugins/r2r_strategy_nelder_mead.so" "$local_plugins/"
check "with a copy of nelder_mead in $local_plugins, r2r-sim runs nelder_mead" /usr/bin/r2r-sim run \
  --config /etc/r2r/r2rd.yaml --strategy nelder_mead --operations 3 --out "$work/shadow" --no-plot --quiet
[ "$(strategy_file "$work/shadow")" = "$local_plugins/r2r_strategy_nelder_mead.so" ] &&
  pass "the copy in $local_plugins shadows the packaged nelder_mead" ||
  fail "nelder_mead ran from '$(strategy_file "$work/shadow")', not $local_plugins"

# 5. Remove.
rm -rf "$local_plugins" /etc/r2r/relay1.yaml
rmdir /usr/local/lib/r2r 2>/dev/null || true
check "apt-get purge r2r-dev r2r libr2r0" env DEBIAN_FRONTEND=noninteractive apt-get purge -y r2r-dev r2r libr2r0
left="$(ls -d /usr/sbin/r2rd /etc/r2r /var/lib/r2rd "$libdir/libr2r.so.0" "$libdir/r2r" 2>/dev/null | tr '\n' ' ' || true)"
[ -z "$left" ] && pass "purged: no files left" || fail "files left after purge: $left"

echo "deb-test: took $((SECONDS - t0)) s"
if [ "$failures" -ne 0 ]; then
  echo "deb-test: $failures check(s) failed" >&2
  exit 1
fi
echo "deb-test: every check passed"
