#!/usr/bin/env bash
# Regenerates every picture the docs show (docs/show/*.png, docs/shelf/*.png)
# with the pinned commands that docs/results.md runs beside them.
#
#   scripts/docs-pictures.sh                       # builds and runs `cargo run --release --`
#   AVPLUG=target/release/avplug scripts/docs-pictures.sh
#
# AVPLUG may be a path or a command with arguments (it is split on spaces).
# The commands run in a scratch folder that links the repository's scenes/,
# so they read exactly as in the docs; the pictures are then copied into
# docs/. The grasp-set cache is the usual one ($AVPLUG_CACHE, else
# ~/.cache/avplug).
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -n "${AVPLUG:-}" ] && [ -e "${AVPLUG%% *}" ]; then
  # A relative path to a binary is taken from where the script was started.
  first=${AVPLUG%% *}
  rest=${AVPLUG#"$first"}
  AVPLUG="$(cd "$(dirname "$first")" && pwd)/$(basename "$first")$rest"
fi
avplug() {
  if [ -n "${AVPLUG:-}" ]; then
    # shellcheck disable=SC2086 # AVPLUG may carry arguments
    $AVPLUG "$@"
  else
    cargo run --quiet --release --manifest-path "$root/Cargo.toml" -- "$@"
  fi
}

work=$(mktemp -d "${TMPDIR:-/tmp}/avplug-docs-pictures.XXXXXX")
trap 'rm -rf "$work"' EXIT
ln -s "$root/scenes" "$work/scenes"
cd "$work"

# docs/results.md, "Step pictures": AVPLUG's step 0 in the hidden-bulb scene.
avplug rollout scenes/test/hidden.toml --initial 60,0 --seed 0 --trace hidden.jsonl
avplug show hidden.jsonl --step 0
mkdir -p "$root/docs/show"
for panel in b_slice c_location d_views e_quality; do
  cp "hidden_show/step000_$panel.png" "$root/docs/show/step000_$panel.png"
done

# docs/results.md, "The shelf": two renders of the tier 3 shelf scene and
# AVPLUG's step 0 there.
avplug render scenes/shelf_tier3.toml --view 65,-40 --out shelf_65_-40
avplug render scenes/shelf_tier3.toml --view 70,20 --out shelf_70_20
avplug rollout scenes/shelf_tier3.toml --initial 65,-40 --seed 0 --trace shelf.jsonl
avplug show shelf.jsonl --step 0
mkdir -p "$root/docs/shelf"
cp shelf_65_-40/preview.png "$root/docs/shelf/tier3_65_-40.png"
cp shelf_70_20/preview.png "$root/docs/shelf/tier3_70_20.png"
cp shelf_show/step000.png "$root/docs/shelf/step000.png"

echo "wrote docs/show/step000_{b_slice,c_location,d_views,e_quality}.png and docs/shelf/{tier3_65_-40,tier3_70_20,step000}.png"
