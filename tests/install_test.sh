#!/usr/bin/env bash
# The install test (ctest `install`): adaptune installed into a temporary prefix, the prefix moved, then
# - the installed program, run from another folder, finds its rules beside itself and learns;
# - a program of its own (examples/embed) configured with find_package(adaptune) against the moved prefix,
#   built, and run: the online supervisor in C++ on a knowledge base the installed program made, which
#   must beat fixed S; and the other programs of examples/embed (one per use of docs/library.md), each
#   with its check;
# - the installed Python package (when the build has one) imports from the moved prefix, reads the rules
#   installed beside it, and learns.
# Usage: tests/install_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build="$(realpath "${1:?usage: install_test.sh BUILD_DIR SOURCE_DIR}")"
source="$(realpath "${2:?usage: install_test.sh BUILD_DIR SOURCE_DIR}")"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "install test: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$work/prefix" >"$work/install.log" || fail "cmake --install failed"
mv "$work/prefix" "$work/moved"  # the export and the program are relocatable
a="$work/moved/bin/adaptune"
for f in lib/cmake/adaptune/adaptuneConfig.cmake lib/libadaptune_engine.a \
         include/adaptune/engine/supervisor.h share/adaptune/kb/hooke_jeeves.clp; do
  [ -e "$work/moved/$f" ] || fail "$f was not installed"
done

mkdir "$work/elsewhere"
cd "$work/elsewhere"
unset ADAPTUNE_KB
rules=$("$a" --version | sed -n 's/^rules: //p')
[ "$rules" = "$work/moved/share/adaptune/kb" ] || fail "the installed program reads its rules from '$rules'"
"$a" --db k.sqlite learn --strategy parabolic --json >learn.json || fail "the installed program's learn failed"
grep -q '"termination": "converged"' learn.json || fail "the installed learn did not converge"
"$a" --db k.sqlite learn --scenario builtin >/dev/null || fail "learn --scenario failed"

cmake -S "$source/examples/embed" -B embed -DCMAKE_PREFIX_PATH="$work/moved" >embed-configure.log 2>&1 ||
  { cat embed-configure.log; fail "examples/embed does not configure against the installed package"; }
cmake --build embed -j 2 >embed-build.log 2>&1 || { cat embed-build.log; fail "examples/embed does not build"; }
./embed/supervised_loop k.sqlite | tee loop.txt || fail "the embedded supervisor did not beat fixed S"
grep -q "PI supervised" loop.txt || fail "the embedded supervisor printed nothing"
# One program per use of docs/library.md, each with a check of its own (its exit status says whether it held).
./embed/learn_with_callable k.sqlite | tee callable.txt || fail "learning with a C++ callable did not improve the PI"
grep -q "S_opt kp" callable.txt || fail "learn_with_callable printed no S_opt"
./embed/simulate_region | tee simulate.txt || fail "simulate_region failed"
[ "$(grep -c '^run ' simulate.txt)" = 2 ] || fail "simulate_region did not run twice"
./embed/ilc_callable | tail -1 | tee ilc.txt || fail "the secant learner did not reach zero error"
./embed/bounds | tail -1 || fail "a bound exceeded the true uncertainty's norm"
./embed/query_kb k.sqlite | tee query.txt || fail "query_kb failed"
grep -q "embedded-first-order-pi  frame" query.txt || fail "query_kb does not list the callable's frame"
sha=$(sha256sum <k.sqlite)
./embed/query_kb k.sqlite >/dev/null
[ "$(sha256sum <k.sqlite)" = "$sha" ] || fail "query_kb changed the knowledge base"
# The Python package, where the install rules put it, reads the rules installed beside it.
if ls "$build"/python/adaptune/_core*.so >/dev/null 2>&1; then
  site="$work/moved/lib/python3/dist-packages"
  [ -e "$site/adaptune/__init__.py" ] || fail "the Python package was not installed under $site"
  PYTHONPATH="$site" /usr/bin/python3 - "$work/moved/share/adaptune/kb" <<'PY' || fail "the installed Python package failed"
import sys
import adaptune
assert adaptune.rules_directory() == sys.argv[1], adaptune.rules_directory()
r = adaptune.learn(db="py.sqlite", strategy="parabolic")
assert r["termination"] == "converged", r["termination"]
print("installed Python package: learned, PI", r["initial"]["pi"], "->", r["optimal"]["pi"])
PY
fi
echo "install test: passed"
