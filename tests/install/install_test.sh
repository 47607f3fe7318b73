#!/usr/bin/env bash
# cmake --install into a temporary prefix (docs/testing.md): the binary runs from the prefix
# (--help and a quick simulate), the Python module imports from PREFIX's site-packages directory
# and finds the installed binary, the documentation is there.
# Usage: install_test.sh BUILD_DIR SOURCE_DIR [PYTHON]   (PYTHON empty: built without Python)
set -euo pipefail
build=$1 src=$2 py=${3:-}
prefix=$(mktemp -d "${TMPDIR:-/tmp}/idisim_install.XXXXXX")
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" >"$prefix.log" 2>&1 || { cat "$prefix.log"; exit 1; }
rm -f "$prefix.log"
test -x "$prefix/bin/idisim" || { echo "install_test: no $prefix/bin/idisim" >&2; exit 1; }
"$prefix/bin/idisim" --help >/dev/null
"$prefix/bin/idisim" --version
for f in README.md LICENSE docs/python.md docs/examples/notebook.py; do
  test -f "$prefix/share/doc/idisim/$f" || { echo "install_test: no share/doc/idisim/$f" >&2; exit 1; }
done
cd "$src"
"$prefix/bin/idisim" simulate models/ricardo-e6/engine.json --no-plot --out "$prefix/run" 2>/dev/null
grep -q '"status": "converged"' "$prefix/run/summary.json"
test -f "$prefix/run/report.html"
if [ -n "$py" ]; then
  site=$(find "$prefix/lib" -name 'idisim*.so' -printf '%h\n' | head -n 1)
  test -n "$site" || { echo "install_test: no Python module under $prefix/lib" >&2; exit 1; }
  echo "install_test: module in ${site#"$prefix"/}"
  # From another directory, with only the installed module on the path.
  (cd / && PYTHONPATH="$site" IDISIM_EXE= "$py" -c "
import sys, idisim
prefix = sys.argv[1]
assert idisim.__file__.startswith(prefix + '/'), idisim.__file__
assert idisim.executable() == prefix + '/bin/idisim', idisim.executable()
m = idisim.load_model(sys.argv[2] + '/models/ricardo-e6/engine.json')
print('install_test: import idisim', idisim.__version__, 'from', idisim.__file__, '; model', m.name)
" "$(realpath "$prefix")" "$src")
fi
echo "install_test: ok ($prefix)"
