"""Write captured strokes as a stroke spec: build the document, check it with the spec loader,
write it atomically (nothing is written when the result would not load)."""

from __future__ import annotations

import os

import yaml

from .. import __version__
from ..errors import InputError, SpecError
from ..fileio import atomic_write_text
from ..spec.schema import parse_spec

STROKE_DECIMALS = 3


def stroke_list(points) -> list[list[float]]:
    """Stroke points as plain floats rounded to 1/1000 px (far below any drawing's error)."""
    return [[round(float(x), STROKE_DECIMALS), round(float(y), STROKE_DECIMALS)]
            for x, y in points]


def capture_block(tool: str, source: str | os.PathLike, **fields) -> dict:
    """The spec's `capture:` block: tool, sketchimo version, source file and the rest."""
    block = {"tool": tool, "sketchimo": __version__, "source": os.fspath(source)}
    block.update({k: v for k, v in fields.items() if v is not None})
    return block


def spec_text(doc: dict) -> str:
    """The YAML text of a spec document (keys in their given order, flow lists of numbers)."""
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100,
                          allow_unicode=True)


def write_spec(doc: dict, output: str | os.PathLike) -> str:
    """Check the document loads as a spec, then write it atomically; returns the text."""
    text = spec_text(doc)
    try:
        parse_spec(text, os.fspath(output))
    except SpecError as exc:
        raise InputError(os.fspath(output), f"the captured spec would not load: "
                         f"{exc.message}") from None
    atomic_write_text(output, text)
    return text
