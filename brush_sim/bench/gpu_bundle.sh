#!/usr/bin/env bash
# The wheels the GPU code needs (warp-lang, pydantic and its dependencies, at the versions of
# constraints.txt), for a GPU machine that reaches no package index, cut into part folders of at
# most SIZE each, for a transfer that limits its size. See docs/gpu.md ("without a package index").
# Usage, in the project root, on a machine with an index:
#   bash brush_sim/bench/gpu_bundle.sh [--python 3.12] [--part-size 60M] [--dest .gpu/parts]
# Then copy DEST/1, DEST/2, ... to the GPU machine, all into one folder (cp -r DEST/N/. FOLDER/),
# and run `bash FOLDER/install.sh [SITE]` there: it joins the pieces, installs into SITE (default
# FOLDER/site) and prints the PYTHONPATH to use.
set -euo pipefail
py=3.12; size=60M; dest=.gpu/parts
while [ $# -gt 0 ]; do
  case "$1" in
    --python) py=$2; shift 2 ;;
    --part-size) size=$2; shift 2 ;;
    --dest) dest=$2; shift 2 ;;
    -h|--help) sed -n 2,9p "$0"; exit 0 ;;
    *) echo "gpu_bundle.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ -f constraints.txt ] || { echo "gpu_bundle.sh: run it in the project root (constraints.txt not found)" >&2; exit 2; }
pkgs=(warp-lang pydantic pydantic_core annotated-types typing-inspection typing_extensions)
pins=()
for p in "${pkgs[@]}"; do
  line=$(grep -iE "^${p//[-_]/[-_]}==" constraints.txt | head -1 || true)
  [ -n "$line" ] || { echo "gpu_bundle.sh: no pin for $p in constraints.txt (make constraints)" >&2; exit 2; }
  pins+=("$line")
done
bytes=$(numfmt --from=iec "$size")
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
echo "downloading ${pins[*]} for CPython $py (manylinux x86_64)"
python3 -m pip download -q --no-deps --only-binary=:all: --python-version "$py" --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
  -d "$work/wheels" "${pins[@]}"
# pieces no larger than one part (the install script joins NAME.piece* back into NAME)
mkdir -p "$work/pieces"
for f in "$work"/wheels/*.whl; do
  split -b "$bytes" -d -a 2 "$f" "$work/pieces/$(basename "$f").piece"
done
# part folders of at most $bytes each, first fit by decreasing size (the install script goes into the last)
rm -rf "$dest"; part=0; declare -a used=()
for piece in $(cd "$work/pieces" && ls -S); do
  n=$(stat -c %s "$work/pieces/$piece"); k=1
  while [ "$k" -le "$part" ] && [ $(( ${used[$k]} + n )) -gt "$bytes" ]; do k=$((k + 1)); done
  if [ "$k" -gt "$part" ]; then part=$k; used[$k]=0; mkdir -p "$dest/$k"; fi
  mv "$work/pieces/$piece" "$dest/$k/"; used[$k]=$(( ${used[$k]} + n ))
done
(cd "$work/wheels" && sha256sum *.whl) > "$dest/$part/SHA256SUMS"
cat > "$dest/$part/install.sh" <<'INSTALL'
#!/usr/bin/env bash
# Joins the wheel pieces in this folder, checks them and installs them (no index) into SITE.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd); site=${1:-$here/site}
cd "$here"
for first in *.whl.piece00; do
  whl=${first%.piece00}; cat "$whl".piece* > "$whl"
done
sha256sum -c --quiet SHA256SUMS || { echo "install.sh: a wheel does not match its checksum: a part is missing or damaged" >&2; exit 3; }
python3 -m pip install -q --no-index --no-deps --no-compile --target "$site" ./*.whl
PYTHONPATH=$site python3 -c "import warp as wp; wp.init(); print('warp', wp.__version__, 'CUDA devices:', wp.get_cuda_devices())"
echo "ready: start each command in the project root with  export PYTHONPATH=$site:\$PWD"
INSTALL
chmod +x "$dest/$part/install.sh"
du -sh "$dest"/*
echo "copy each of $dest/1..$part into one folder on the GPU machine, then run install.sh there"
