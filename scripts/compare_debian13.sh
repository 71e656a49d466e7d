#!/usr/bin/env bash
# The three paper presets on Debian 12's dolfinx (this machine) and on Debian 13's (the cached
# chroot of scripts/debian13.sh), and their surface histories compared (scripts/compare_versions.py,
# every column, 1e-10 relative): `make compare-debian13`. Needs root. Outputs in
# results/versions/{debian12,debian13}/PRESET/.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=${GELSWELL_DEBIAN13_ROOT:-/var/cache/gelswell/debian13-chroot}
PRESETS="free membrane-1.14MPa membrane-2.24MPa"
OUT=results/versions
rm -rf "$OUT"
mkdir -p "$OUT/debian12"
for p in $PRESETS; do
  .venv/bin/gelswell run --preset "$p" --quiet --out "$OUT/debian12/$p" >/dev/null
done
bash scripts/debian13.sh sh -c "rm -rf /work/out/versions && for p in $PRESETS; do
  .venv/bin/gelswell run --preset \$p --quiet --out /work/out/versions/\$p >/dev/null || exit 1; done"
cp -r "$ROOT/work/out/versions" "$OUT/debian13"
python3 scripts/compare_versions.py "$OUT/debian12" "$OUT/debian13" --rtol 1e-10 \
  --column stretch --column surface_stress_Pa --column water_uptake
