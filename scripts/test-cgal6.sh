#!/usr/bin/env bash
# The second supported CGAL: builds the examples and the test suite against CGAL 6.0.1 (Debian 13's
# libcgal-dev) and runs them. Used by CI after the README's test command (which uses the system's
# CGAL 5.5.1, Debian 12); contributors run it before a change that touches CGAL-facing code.
#
# The package is fetched without touching the system's apt configuration: a private apt
# configuration whose state lives in the build tree, whose only source is this machine's own Debian
# archive with the suite `trixie`, `apt-get download`, then `dpkg-deb -x` into the build tree. The
# build then checks the compiler's dependency files: no CGAL header may come from the system's 5.5
# tree (/usr/include/CGAL).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-dependencies.sh
build_dir=${ICON_CGAL6_BUILD_DIR:-build-cgal6}
jobs=${ICON_JOBS:-$(nproc)}
prefix="$PWD/$build_dir/cgal6"
mkdir -p "$build_dir"

if [ ! -f "$prefix/usr/include/CGAL/version.h" ]; then
  apt_dir="$PWD/$build_dir/apt"
  rm -rf "$apt_dir"
  mkdir -p "$apt_dir/lists/partial" "$apt_dir/cache/archives/partial" "$apt_dir/sources" "$apt_dir/debs"
  # This machine's Debian archive (the first non-security URI of its sources).
  uri=$( { grep -hs '^URIs:' /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '{print $2}';
           grep -hs '^deb ' /etc/apt/sources.list 2>/dev/null | awk '{print $2}'; } | grep -v security | head -n 1 || true)
  [ -n "$uri" ] || { echo "[cgal6] no Debian archive in this machine's apt sources" >&2; exit 1; }
  printf 'Types: deb\nURIs: %s\nSuites: trixie\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' \
    "$uri" >"$apt_dir/sources/trixie.sources"
  printf 'Dir::State::Lists "%s/lists";\nDir::State::status "/var/lib/dpkg/status";\nDir::Cache "%s/cache";\nDir::Etc::SourceList "/dev/null";\nDir::Etc::SourceParts "%s/sources";\nAPT::Sandbox::User "root";\n' \
    "$apt_dir" "$apt_dir" "$apt_dir" >"$apt_dir/apt.conf"
  echo "[cgal6] fetching Debian 13's libcgal-dev from $uri (private apt state in $apt_dir)"
  APT_CONFIG="$apt_dir/apt.conf" apt-get update -qq
  (cd "$apt_dir/debs" && APT_CONFIG="$apt_dir/apt.conf" apt-get download -qq libcgal-dev)
  rm -rf "$prefix"
  dpkg-deb -x "$apt_dir"/debs/libcgal-dev_*.deb "$prefix"
fi
version=$(sed -n 's/^#define CGAL_VERSION \(.*\)$/\1/p' "$prefix/usr/include/CGAL/version.h")
echo "[cgal6] CGAL $version in $prefix"
case "$version" in 6.*) ;; *) echo "[cgal6] expected CGAL 6.x, got $version" >&2; exit 1 ;; esac

# CGAL's headers come first on the include path (-isystem of its config); the check below proves
# that none was taken from the system's CGAL 5.5 (/usr/include/CGAL).
# A subset of the tests (CI time: every test file costs a full CGAL compile): those of the
# CGAL-facing code (named parameters, property maps and Point_set_3, IO, the scanner's AABB tree),
# the CGAL oracle of WLOP, and test_conventions.cpp, which instantiates and runs every long operator
# (cancel, option checks, Point_set_3 without normals); every example is built and run as well.
# ICON_CGAL6_TEST_SUBSET= (empty) builds them all.
subset=${ICON_CGAL6_TEST_SUBSET-named_parameters;point_range;io;support;wlop;conventions}
cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=Release \
  -DCGAL_DIR="$prefix/usr/lib/x86_64-linux-gnu/cmake/CGAL" \
  -DICON_BUILD_TESTS=ON -DICON_BUILD_EXAMPLES=ON -DICON_BUILD_BENCHMARKS=OFF -DICON_EXPECT_CGAL_MAJOR=6 \
  "-DICON_TEST_SUBSET=$subset"
cmake --build "$build_dir" -j "$jobs"
# A path that *starts* with /usr/include/CGAL/ (CGAL 6's own headers live under .../usr/include/CGAL/ too).
leaks=$(find "$build_dir" -name '*.d' -path '*CMakeFiles*' -exec grep -lE '(^|[[:space:]])/usr/include/CGAL/' {} + || true)
if [ -n "$leaks" ]; then
  echo "[cgal6] these objects include headers of the system's CGAL 5.5:" >&2
  echo "$leaks" >&2
  exit 1
fi
count=$(find "$build_dir" -name '*.d' -path '*CMakeFiles*' -exec grep -l "$prefix/usr/include/CGAL/" {} + | wc -l)
echo "[cgal6] $count objects compiled against CGAL $version, none against /usr/include/CGAL"
[ "$count" -gt 0 ] || { echo "[cgal6] no object used CGAL 6's headers" >&2; exit 1; }
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs"
