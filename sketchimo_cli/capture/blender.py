"""The Blender side of capture: the add-on zip and the headless export of a .blend.

The add-on (blender_addon/sketchimo_blender, pure bpy) is shipped inside this package;
`addon_zip` packs it as Blender installs it, with its list of brushes (`brushes.py`) generated
from the brush registry and the spec schema's brush options, so the add-on offers exactly the
brushes the editor has. `blender_spec` runs Blender in the background on
a .blend with the add-on's exporter and returns the spec document of the recorded edits; "Blender"
is the Blender executable, or a Python interpreter with PyPI's bpy module (`pip install bpy`).
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from .. import __version__
from ..errors import InputError

ADDON_DIR = Path(__file__).resolve().parent / "blender_addon" / "sketchimo_blender"
ADDON_NAME = "sketchimo_blender"
EXPORT_SCRIPT = ADDON_DIR / "headless_export.py"
ZIP_TIME = (2020, 1, 1, 0, 0, 0)   # fixed member times: the same add-on gives the same bytes
ADDON_OPTIONS = ("level", "weight", "radius_px", "sigma_s")
"""Brush options the add-on's panel has a setting for (other options take their defaults)."""
TIMEOUT_S = 600
_ERROR_TAG = "sketchimo-capture-error:"


def addon_brushes() -> list[tuple[str, str, tuple[str, ...]]]:
    """(name, label, options the panel sets) of every registered brush, in registry order;
    the label and options come from the brush's form in spec_v1.schema.json."""
    from ..brushes import BRUSHES
    from ..spec.schema import spec_schema

    forms = spec_schema()["$defs"]["brush_mapping"]["properties"]
    out = []
    for name in BRUSHES:
        form = forms.get(name, {})
        label = form.get("title", name).removesuffix(" brush")
        options = tuple(o for o in form.get("properties", {}) if o in ADDON_OPTIONS)
        out.append((name, label, options))
    return out


def brushes_module() -> str:
    """The add-on's generated `brushes.py`: the registered brushes as the panel offers them."""
    rows = "".join(f"    {row!r},\n" for row in addon_brushes())
    return ('"""The brushes the panel offers: (spec name, label, options it sets). Generated '
            'from\nsketchimo\'s brush registry by `sketchimo blender-addon`; do not edit."""'
            f"\n\nBRUSHES = (\n{rows})\n")


def addon_files() -> list[tuple[str, bytes]]:
    """The add-on's files (name, bytes) as the zip holds them, the generated ones included."""
    files = [(path.name, path.read_bytes()) for path in ADDON_DIR.glob("*.py")]
    files.append(("brushes.py", brushes_module().encode()))
    return sorted(files)


def addon_zip() -> bytes:
    """The installable add-on (Blender > Preferences > Add-ons > Install...) as zip bytes."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in addon_files():
            info = zipfile.ZipInfo(f"{ADDON_NAME}/{name}", ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, data)
    return buf.getvalue()


def write_addon(folder: str) -> Path:
    """The add-on as a package folder under `folder` (what the zip installs); returns it."""
    package = Path(folder) / ADDON_NAME
    package.mkdir()
    for name, data in addon_files():
        (package / name).write_bytes(data)
    return package


def find_blender(blender: str | None) -> str:
    """The Blender executable (or a bpy Python): --blender PATH, else `blender` on PATH."""
    found = shutil.which(blender) if blender else shutil.which("blender")
    if found is None:
        where = f"'{blender}' is not an executable" if blender else "blender is not on PATH"
        raise InputError("--blender", f"{where} (install it: apt-get install blender, or "
                         "pass --blender PATH)")
    return found


def is_python(exe: str) -> bool:
    """Whether an executable is a Python interpreter (named python, python3, python3.11...),
    to run with the bpy module rather than as Blender."""
    return re.fullmatch(r"python[0-9.]*(\.exe)?", os.path.basename(exe).lower()) is not None


def export_command(exe: str, blend: str, out: str, armature: str, script: Path) -> list:
    """The command running the add-on's exporter `script` on `blend` in Blender or a bpy
    Python."""
    args = ["--", out, armature, blend]
    if is_python(exe):
        return [exe, str(script), *args, "open"]
    return [exe, "-b", "--factory-startup", blend, "--python-exit-code", "1", "-P",
            str(script), *args]


def blender_spec(blend: str | os.PathLike, blender: str | None = None,
                 armature: str | None = None) -> dict:
    """The spec document of the edits recorded in a .blend, exported by headless Blender."""
    source = os.fspath(blend)
    if not os.path.isfile(source):
        raise InputError(source, "no such .blend file" if not os.path.exists(source)
                         else "is not a file")
    exe = find_blender(blender)
    with tempfile.TemporaryDirectory(prefix="sketchimo-capture-") as tmp:
        out = os.path.join(tmp, "spec.json")
        script = write_addon(tmp) / EXPORT_SCRIPT.name  # the add-on exactly as the zip has it
        cmd = export_command(exe, os.path.abspath(source), out, armature or "", script)
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S,
                                  stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            raise InputError(source, f"Blender did not finish within {TIMEOUT_S} s") from None
        tagged = [ln for ln in proc.stderr.splitlines() if ln.startswith(_ERROR_TAG)]
        if tagged:
            raise InputError(source, tagged[-1][len(_ERROR_TAG):].strip())
        if proc.returncode != 0 or not os.path.isfile(out):
            lines = [ln.strip() for ln in (proc.stdout + "\n" + proc.stderr).splitlines()
                     if ln.strip()]
            errors = [ln[len("Error:"):].strip() for ln in lines if ln.startswith("Error:")]
            why = errors[0] if errors else (lines[-1] if lines else f"exit code "
                                            f"{proc.returncode}")
            raise InputError(source, f"Blender could not export the edits: {why}")
        with open(out, encoding="utf-8") as fh:
            doc = json.load(fh)
    capture = doc["capture"]
    doc["capture"] = {"tool": capture.pop("tool"), "sketchimo": __version__,
                      **capture, "source": source}
    return doc
