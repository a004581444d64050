"""Headless export, run by `sketchimo capture blender`:

    blender -b SCENE.blend --python-exit-code 1 -P headless_export.py -- \
        OUT.json ARMATURE SCENE.blend
    PYTHON headless_export.py -- OUT.json ARMATURE SCENE.blend open    # PyPI's bpy module

Registers the add-on from this folder (it need not be installed), reads the edits recorded in the
.blend and writes the spec document as JSON to OUT.json; a CaptureError is one line on
stderr starting with "sketchimo-capture-error:" and exit code 3.
"""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def fail(why: str) -> None:
    sys.stderr.write(f"sketchimo-capture-error: {why}\n")
    sys.stderr.flush()
    os._exit(3)


try:
    import bpy
except ImportError:
    fail(f"{sys.executable} has no bpy module (pip install bpy, or pass --blender the "
         "Blender executable)")

import sketchimo_blender  # noqa: E402
from sketchimo_blender import core  # noqa: E402


def main() -> None:
    args = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    out, armature = args[0], (args[1] if len(args) > 1 else "")
    expected = args[2] if len(args) > 2 else ""
    if args[3:4] == ["open"]:  # run by a Python with the bpy module: open the .blend here
        try:
            bpy.ops.wm.open_mainfile(filepath=expected)
        except RuntimeError as exc:
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            why = lines[-1] if lines else "unknown reason"
            if why.startswith("Error:"):
                why = why[len("Error:"):].strip()
            fail(f"Blender could not open it as a .blend file ({why})")
    if expected and os.path.realpath(bpy.data.filepath or "") != os.path.realpath(expected):
        fail("Blender could not open it as a .blend file")
    try:
        sketchimo_blender.register()
    except ValueError:
        pass  # already registered (the add-on is enabled in this Blender)
    try:
        doc = core.spec_document(core.read_records(), armature)
    except (KeyError, TypeError, AttributeError) as exc:
        fail(f"text '{core.RECORDS_TEXT}' holds a damaged edit record ({exc!r})")
    except core.CaptureError as exc:
        fail(str(exc))
    with open(out, "w", encoding="utf-8") as fh:
        json.dump(doc, fh)
    sys.stdout.flush()
    os._exit(0)  # PyPI's bpy module can crash at interpreter exit (4.2: a segfault)


if __name__ == "__main__":
    main()
