#!/bin/sh
# The program asks the dynamic loader for libc and libm alone, and the loader itself (issue 19, item 7;
# BENCHMARKS.md "Start-up"): SQLite, CVODE and the C++ runtime are inside it, toml++ is compiled in,
# and NLopt and libpq are loaded when an uncertainty bound or a PostgreSQL address first needs them. A
# shared library added to the program's link (one more at every start of a program some users start
# per experiment) fails here.
# Usage: startup_libraries.sh PROGRAM
set -eu
program=$1
needed=$(readelf -d "$program" | sed -n 's/.*(NEEDED).*\[\(.*\)\]$/\1/p')
[ -n "$needed" ] || { echo "no NEEDED entries read from $program"; exit 1; }
status=0
for library in $needed; do
  case $library in
    libc.so.*|libm.so.*|ld-linux*.so.*) ;;  # the loader itself is mapped anyway
    *) echo "$program needs $library at every start"; status=1 ;;
  esac
done
"$program" --version > /dev/null || { echo "$program --version failed"; exit 1; }
[ $status -eq 0 ] && echo "$program needs at start: $(echo $needed)"
exit $status
