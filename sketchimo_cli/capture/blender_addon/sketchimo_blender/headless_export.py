"""Headless export, run by `sketchimo capture blender`:

    blender -b SCENE.blend --python-exit-code 1 -P headless_export.py -- \
        OUT.json ARMATURE SCENE.blend

Registers the add-on from this folder (it need not be installed), reads the edits recorded in the
.blend and writes the spec document as JSON to OUT.json; a CaptureError is one line on
stderr starting with "sketchimo-capture-error:" and exit code 3.
"""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import bpy  # noqa: E402

import sketchimo_blender  # noqa: E402
from sketchimo_blender import core  # noqa: E402


def main() -> None:
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    out, armature = args[0], (args[1] if len(args) > 1 else "")
    expected = args[2] if len(args) > 2 else ""
    if expected and os.path.realpath(bpy.data.filepath or "") != os.path.realpath(expected):
        sys.stderr.write("sketchimo-capture-error: Blender could not open it as a .blend "
                         "file\n")
        sys.stderr.flush()
        os._exit(3)
    try:
        sketchimo_blender.register()
    except ValueError:
        pass  # already registered (the add-on is enabled in this Blender)
    try:
        doc = core.spec_document(core.read_records(), armature)
    except (KeyError, TypeError, AttributeError) as exc:
        exc = f"text '{core.RECORDS_TEXT}' holds a damaged edit record ({exc!r})"
        sys.stderr.write(f"sketchimo-capture-error: {exc}\n")
        sys.stderr.flush()
        os._exit(3)
    except core.CaptureError as exc:
        sys.stderr.write(f"sketchimo-capture-error: {exc}\n")
        sys.stderr.flush()
        os._exit(3)
    with open(out, "w", encoding="utf-8") as fh:
        json.dump(doc, fh)


if __name__ == "__main__":
    main()
