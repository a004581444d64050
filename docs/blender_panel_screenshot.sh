#!/bin/bash
# Screenshot of the add-on's panel under Xvfb (apt-get install -y blender xvfb).
# Usage: bash docs/blender_panel_screenshot.sh SCENE.blend ADDON_SCRIPTS_DIR OUT.png
set -euo pipefail
blend=$1 scripts=$2 out=$3
here=$(cd "$(dirname "$0")" && pwd)
BLENDER_USER_SCRIPTS=$scripts xvfb-run -a -s "-screen 0 1600x1100x24" blender --factory-startup \
    --window-geometry 0 0 1600 1100 "$blend" -P "$here/blender_panel_screenshot.py" -- "$out" \
    >/dev/null 2>&1
test -s "$out"
