#!/usr/bin/env bash
# `make demo` and `make test` as a fresh machine sees them: xvfb-run is not installed when make
# reads the Makefile, and `deps` installs it. Usage: fresh_machine.sh SOURCE_DIR [MAKEFILE]
# (MAKEFILE defaults to SOURCE_DIR/Makefile; pass an older one to see it fail).
#
# Everything runs in a sandbox: PATH holds only a few real tools and fakes of the rest.
#   dpkg-query  says xvfb is missing until apt-get "installed" it
#   apt-get     `install ... xvfb ...` puts an xvfb-run shim on PATH
#   sudo        runs its arguments (install-deps.sh asks for it when not root)
#   cmake/ctest record that they ran; ctest fails without $DISPLAY
#   BUILD/bin/mapfuse fails without $DISPLAY, as a real render would
set -euo pipefail
src=$(cd "$1" && pwd)
makefile=${2:-$src/Makefile}
sandbox=$(mktemp -d)
trap 'rm -rf "$sandbox"' EXIT
fail() { echo "fresh_machine: FAIL: $*" >&2; exit 1; }

# The project as make sees it: the Makefile under test, the real install-deps.sh and the package
# list reduced to what this test is about.
mkdir -p "$sandbox/src/cmake" "$sandbox/bin" "$sandbox/installed" "$sandbox/build/bin"
cp "$makefile" "$sandbox/src/Makefile"
cp "$src/cmake/install-deps.sh" "$sandbox/src/cmake/"
printf '# the fresh-machine test\nxvfb\n' >"$sandbox/src/cmake/debian-packages.txt"

# A PATH without xvfb-run (and without Xvfb): links to the real tools make and the recipes need.
for tool in bash sh env cat mkdir touch dirname id rm nproc sed grep printf true false chmod \
  echo test ls basename; do
  real=$(command -v "$tool" || true)
  [[ -n $real && $real == /* ]] && ln -sf "$real" "$sandbox/bin/$tool"
done
make_bin=$(command -v make) || fail "make is not installed"

cat >"$sandbox/bin/dpkg-query" <<EOF
#!/bin/bash
pkg=\${!#}
if [[ -e "$sandbox/installed/\$pkg" ]]; then echo -n "install ok installed"; exit 0; fi
echo "dpkg-query: no packages found matching \$pkg" >&2; exit 1
EOF
cat >"$sandbox/bin/apt-get" <<EOF
#!/bin/bash
[[ \$1 == update* ]] && exit 0
for p in "\$@"; do
  [[ \$p == -* || \$p == install ]] && continue
  touch "$sandbox/installed/\$p"
  if [[ \$p == xvfb ]]; then
    cat >"$sandbox/bin/xvfb-run" <<'SHIM'
#!/bin/bash
# xvfb-run [-a] [-s ARGS] COMMAND...: runs COMMAND with a display
while [[ \$1 == -* ]]; do [[ \$1 == -s ]] && shift; shift; done
DISPLAY=:99 exec "\$@"
SHIM
    chmod +x "$sandbox/bin/xvfb-run"
  fi
done
EOF
cat >"$sandbox/bin/sudo" <<'EOF'
#!/bin/bash
exec "$@"
EOF
cat >"$sandbox/bin/cmake" <<EOF
#!/bin/bash
echo "cmake \$*" >>"$sandbox/log"
# configure (-S . -B DIR): leave a cache so make sees the build configured
while [[ \$# -gt 0 ]]; do [[ \$1 == -B ]] && { mkdir -p "\$2"; touch "\$2/CMakeCache.txt"; }; shift; done
exit 0
EOF
cat >"$sandbox/bin/ctest" <<EOF
#!/bin/bash
[[ -n \${DISPLAY:-} ]] || { echo "ctest: the rendering tests need a display" >&2; exit 8; }
echo "ctest DISPLAY=\$DISPLAY" >>"$sandbox/log"
EOF
cat >"$sandbox/build/bin/mapfuse" <<EOF
#!/bin/bash
[[ -n \${DISPLAY:-} ]] || { echo "mapfuse: error: needs off-screen OpenGL: no X display" >&2; exit 1; }
echo "mapfuse DISPLAY=\$DISPLAY \$*" >>"$sandbox/log"
EOF
chmod +x "$sandbox/bin/"* "$sandbox/build/bin/mapfuse"

run_make() {  # a fresh machine for every target: nothing installed yet
  rm -f "$sandbox/installed/"* "$sandbox/bin/xvfb-run" "$sandbox/log"
  rm -f "$sandbox/build/CMakeCache.txt"
  env -i HOME="$sandbox" PATH="$sandbox/bin" \
    "$make_bin" --no-print-directory -C "$sandbox/src" "$@" BUILD="$sandbox/build" JOBS=1 \
    DEMO_OUT="$sandbox/out" >"$sandbox/make.out" 2>&1 || {
    cat "$sandbox/make.out" >&2
    fail "make $* exits non-zero on a machine where deps installs xvfb"
  }
}

run_make demo
[[ -e $sandbox/installed/xvfb ]] || fail "make demo did not install xvfb through deps"
grep -q "^mapfuse DISPLAY=" "$sandbox/log" || fail "make demo did not run mapfuse"
echo "fresh_machine: make demo ran mapfuse with a display on its first run"

run_make test HARDENING=0
grep -q "^ctest DISPLAY=" "$sandbox/log" || fail "make test did not run ctest"
echo "fresh_machine: make test ran ctest with a display on its first run"
