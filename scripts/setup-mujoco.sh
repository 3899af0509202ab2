#!/usr/bin/env bash
# Installs the MuJoCo 3.17.0 shared library for the optional `mujoco` cargo feature.
#
# The library comes from the PyPI wheel `mujoco==3.17.0` (it ships `mujoco/libmujoco.so.3.17.0`
# and the headers); no Python package is installed, the wheel is only unpacked into `.mujoco/`
# (git-ignored). mujoco-rs links through `MUJOCO_DYNAMIC_LINK_DIR`, a folder holding a file named
# exactly `libmujoco.so`, so a symlink of that name is made beside the real file. The project's
# build.rs adds that folder as an rpath, so test binaries run without LD_LIBRARY_PATH.
#
# Idempotent: a second run reuses the unpacked library. Prints the variables to export and
# writes them to `.mujoco/env.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD/.mujoco"
version="3.17.0"
lib_dir="$root/mujoco-$version/mujoco"

if [ ! -f "$lib_dir/libmujoco.so.$version" ]; then
    mkdir -p "$root/wheel"
    if ! ls "$root"/wheel/mujoco-"$version"-*.whl >/dev/null 2>&1; then
        python3 -m pip download --quiet --no-deps --only-binary=:all: \
            -d "$root/wheel" "mujoco==$version"
    fi
    wheel=$(ls "$root"/wheel/mujoco-"$version"-*.whl | head -n 1)
    rm -rf "$root/mujoco-$version.tmp"
    mkdir -p "$root/mujoco-$version.tmp"
    # Only the library and the headers are needed, not the Python module.
    python3 -m zipfile -e "$wheel" "$root/mujoco-$version.tmp"
    rm -rf "$root/mujoco-$version"
    mv "$root/mujoco-$version.tmp" "$root/mujoco-$version"
fi

if [ ! -f "$lib_dir/libmujoco.so.$version" ] || [ ! -f "$lib_dir/include/mujoco/mujoco.h" ]; then
    echo "setup-mujoco: the wheel did not contain mujoco/libmujoco.so.$version and the headers" >&2
    exit 1
fi
# The symlink sits beside the real file (relative target), as mujoco-rs expects.
ln -sfn "libmujoco.so.$version" "$lib_dir/libmujoco.so"

cat > "$root/env.sh" <<ENV
export MUJOCO_DYNAMIC_LINK_DIR="$lib_dir"
export LD_LIBRARY_PATH="$lib_dir\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
ENV
echo "MuJoCo $version is in $lib_dir"
echo "Export (or: source .mujoco/env.sh):"
echo "  export MUJOCO_DYNAMIC_LINK_DIR=\"$lib_dir\""
echo "  export LD_LIBRARY_PATH=\"$lib_dir\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}\"   # optional: build.rs adds an rpath"
