"""Run a headless-Blender test script under the bpy module (pip install bpy) as Blender would.

    PYTHON bpy_run.py [--open SCENE.blend] SCRIPT -- ARGS...

does what `blender -b --factory-startup [SCENE.blend] --python-exit-code 1 -P SCRIPT -- ARGS`
does with the Blender executable: imports bpy (its factory startup file), opens SCENE.blend when
given, then runs SCRIPT as __main__ with sys.argv ending in `-- ARGS` (an exception exits 1).
It leaves through os._exit: PyPI's bpy 4.2 module can crash at interpreter exit.
"""

import os
import runpy
import sys
import traceback


def main() -> None:
    args = sys.argv[1:]
    blend = None
    if args[:1] == ["--open"]:
        blend, args = args[1], args[2:]
    script, rest = args[0], args[1:]
    import bpy

    if blend is not None:
        bpy.ops.wm.open_mainfile(filepath=blend)
    sys.argv = [script, *rest]
    code = 0
    try:
        runpy.run_path(script, run_name="__main__")
    except SystemExit as exc:
        if exc.code not in (None, 0):
            print(exc.code if isinstance(exc.code, str) else "", file=sys.stderr)
            code = exc.code if isinstance(exc.code, int) else 1
    except BaseException:
        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    main()
