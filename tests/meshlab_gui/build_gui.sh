#!/usr/bin/env bash
# Build the real MeshLab 2025.07 GUI (float scalars, the io_base plugin) from the vendored
# sources (third_party/meshlab-2025.07 + third_party/meshlab-2025.07-gui), once per machine:
# the tree and the build live in a cache outside the clone, keyed by the MeshLab tag, the
# vendored files, the compiler and Qt, so a second run (any clone, any path) costs nothing.
#
# usage: tests/meshlab_gui/build_gui.sh      prints the path of the meshlab executable
# env:   SKETCHDEFORM_CACHE  the cache folder (default /var/cache/sketchdeform, else
#                            ~/.cache/sketchdeform where that is not writable)
#        JOBS                parallel compiles (default: the cores, at most 2: each needs ~1.5 GB)
# Needs (Debian 12): cmake ninja-build g++ qtbase5-dev libqt5opengl5-dev libglew-dev
# libeigen3-dev libglu1-mesa-dev; ccache is used when installed. Nothing is downloaded.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd -P)
root=$(cd "$here/../.." && pwd -P)
gui=$root/third_party/meshlab-2025.07-gui
base=$root/third_party/meshlab-2025.07
for t in cmake ninja c++; do
  command -v "$t" >/dev/null || { echo "build_gui.sh: $t is missing (apt-get install cmake ninja-build g++)" >&2; exit 1; }
done
cache=${SKETCHDEFORM_CACHE:-/var/cache/sketchdeform}
mkdir -p "$cache" 2>/dev/null && [ -w "$cache" ] || cache=$HOME/.cache/sketchdeform
mkdir -p "$cache"
tag=$(cat "$gui/ML_VERSION")
sources=$( (cd "$gui" && find . -type f ! -name '*.md' | LC_ALL=C sort | xargs sha1sum;
            cd "$base" && find . -type f ! -name '*.md' | LC_ALL=C sort | xargs sha1sum) | sha1sum | cut -c1-12)
tools=$( (c++ --version | head -n 1; cmake --version | head -n 1;
          dpkg-query -W -f '${Version}' qtbase5-dev 2>/dev/null || true) | sha1sum | cut -c1-8)
key=meshlab-gui-$tag-float-io_base-$sources-$tools
dir=$cache/$key
exe=$dir/build/src/distrib/meshlab
if [ -x "$exe" ] && [ -f "$dir/done" ]; then echo "$exe"; exit 0; fi
exec 9>"$cache/$key.lock"
flock 9                                 # two runs at once: the second waits, then reuses
if [ -x "$exe" ] && [ -f "$dir/done" ]; then echo "$exe"; exit 0; fi
rm -rf "$dir"
mkdir -p "$dir"
bash "$gui/assemble.sh" "$dir/tree" "$base" >&2
launch=()
command -v ccache >/dev/null && launch=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
jobs=${JOBS:-$(( $(nproc) < 2 ? $(nproc) : 2 ))}
t0=$(date +%s)
# the configuration of the vendored build.sh, with io_base alone (the test needs no other)
nice -n 10 cmake -G Ninja -S "$dir/tree" -B "$dir/build" -DCMAKE_BUILD_TYPE=Release "${launch[@]}" \
  -DMESHLAB_BUILD_WITH_DOUBLE_SCALAR=OFF -DMESHLAB_ALLOW_OPTIONAL_EXTERNAL_LIBRARIES=OFF \
  -DMESHLAB_ALLOW_SYSTEM_GLEW=ON -DMESHLAB_ALLOW_BUNDLED_SOURCE_GLEW=OFF \
  -DVCG_ALLOW_SYSTEM_EIGEN=ON -DVCG_ALLOW_BUNDLED_EIGEN=OFF \
  -DMESHLAB_PLUGINS="meshlabplugins/io_base" >"$dir/configure.log" 2>&1 \
  || { tail -n 30 "$dir/configure.log" >&2; exit 1; }
nice -n 10 ninja -C "$dir/build" -j "$jobs" >"$dir/build.log" 2>&1 \
  || { tail -n 40 "$dir/build.log" >&2; exit 1; }
for f in meshlab libmeshlab-common.so plugins/libio_base.so; do
  [ -e "$dir/build/src/distrib/$f" ] || { echo "build_gui.sh: missing $dir/build/src/distrib/$f" >&2; exit 1; }
done
touch "$dir/done"
echo "build_gui.sh: built the MeshLab GUI in $(( $(date +%s) - t0 )) s ($dir)" >&2
echo "$exe"
