#!/usr/bin/env bash
# Fills corpus/<target>/ from the repository's own files (run once before fuzzing).
set -euo pipefail
cd "$(dirname "$0")"
mkdir -p corpus/task_language corpus/urdf_fk corpus/demo_learn corpus/model_generate
cp ../tasks/*.task corpus/task_language/
cp ../urdf/*.urdf corpus/urdf_fk/
for d in ../tasks/demos ../tasks/bottle/demos ../tasks/contour/demos; do
  [ -d "$d" ] || continue
  files=("$d"/*.csv)
  name=$(basename "$(dirname "$d")")_$(basename "$d")
  # Pairs of demonstrations, as the target reads them (separated by a line ---).
  { cat "${files[0]}"; printf '\n---\n'; cat "${files[1]}"; } > "corpus/demo_learn/$name.txt"
done
find ../tasks -name 'model.json' | while read -r m; do
  cp "$m" "corpus/model_generate/$(echo "$m" | tr '/.' '__').json"
done
echo "corpora: $(ls corpus/*/ | wc -l) files"
