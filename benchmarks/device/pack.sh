#!/usr/bin/env bash
# Pack what a lent CUDA machine lacks into .devkit/ (git-ignored), to travel with `run`'s carry.
#
# The device image has PyTorch, numpy, scipy, scikit-image, h5py, rich, typer and pyyaml for its
# python3 (3.12) but not Taichi, trimesh, manifold3d or dill. Taichi's wheel (56 MB) and this
# repository (~14 MB) together pass the 64 MiB a call may carry, so Taichi travels unpacked
# without its C API library (libtaichi_c_api.so, 55 MB, which the Python module does not load)
# and xz-compressed: ~24 MB. Run here once (pip needs the index); benchmarks/device/README.md
# says how to use it.
set -euo pipefail
cd "$(dirname "$0")/../.."
KIT=.devkit
rm -rf "$KIT" && mkdir -p "$KIT"
PY=.venv/bin/python
version() { "$PY" -c "import importlib.metadata as m; print(m.version('$1'))"; }
fetch() {
    python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
        --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
        --platform manylinux2014_x86_64 -d "$KIT" "$1"
}
# the versions this checkout's environment runs, so the GPU runs the same code
fetch "taichi==$(version taichi)"
for dist in trimesh manifold3d dill; do fetch "$dist==$(version $dist)"; done
tmp=$(mktemp -d)
unzip -q "$KIT"/taichi-*.whl -d "$tmp"
rm -rf "$tmp/taichi/_lib/c_api"
tar -C "$tmp" -cJf "$KIT/taichi-site.tar.xz" .
rm -rf "$tmp" "$KIT"/taichi-*.whl
du -sh "$KIT"/*
