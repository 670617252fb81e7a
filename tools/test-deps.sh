#!/usr/bin/env bash
# What `make test` needs beyond the README's prerequisites (Rust, gcc, make, python3), installed
# from Debian's packages when missing, so that `make test` alone sets up a fresh machine:
#   g++                the C harnesses are also built as C++17
#   xmllint            tests/fabrication.rs validates the print sheet SVG
#   cmake, pkg-config  tests/packaging.rs builds against an installed tree
#   readelf            tests/packaging.rs checks the soname
#   NumPy              python/test_kps.py runs with and without NumPy
#   valgrind, ASan/UBSan  tests/reliability.rs runs the C harness under them
# Needs root or sudo only when something is missing.
set -euo pipefail

need=()
command -v g++ >/dev/null || need+=(g++)  # the C harness is also compiled as C++17
command -v xmllint >/dev/null || need+=(libxml2-utils)
command -v cmake >/dev/null || need+=(cmake)
command -v pkg-config >/dev/null || need+=(pkgconf)
command -v readelf >/dev/null || need+=(binutils)
command -v valgrind >/dev/null || need+=(valgrind)
# python3-numpy lands in Debian's /usr/bin/python3, which the tests use when python3 on PATH
# has no NumPy.
if ! python3 -c 'import numpy' 2>/dev/null && ! /usr/bin/python3 -c 'import numpy' 2>/dev/null; then
  need+=(python3-numpy)
fi
if ! printf 'int main(void){return 0;}\n' | gcc -x c -fsanitize=address,undefined -o /dev/null - 2>/dev/null; then
  need+=(libasan8 libubsan1)
fi
[ ${#need[@]} -eq 0 ] && exit 0

echo "make test: installing ${need[*]} (Debian packages the tests need)"
export DEBIAN_FRONTEND=noninteractive
if [ "$(id -u)" = 0 ]; then
  apt-get update -qq && apt-get install -y -qq "${need[@]}"
elif command -v sudo >/dev/null; then
  sudo apt-get update -qq && sudo DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}"
else
  echo "make test: cannot install ${need[*]}: run as root, or install these Debian packages" >&2
  exit 1
fi
