"""User-facing input errors: one line naming the file, the line or field, and what is wrong."""

from __future__ import annotations

# C0 and C1 control characters (NUL, ESC, DEL, ...) as \\xNN, a tab as a space
_CONTROLS = {c: f"\\x{c:02x}" for c in (*range(0x20), *range(0x7F, 0xA0))} | {0x09: " "}


def printable(text: str) -> str:
    """`text` with its control characters shown as escapes: a message quoting a hostile name
    (a NUL byte, a terminal escape sequence) prints as one plain line."""
    return text.translate(_CONTROLS)


class InputError(Exception):
    """Bad input from the user; the CLI prints it as one line and exits with code 2."""

    def __init__(self, source: str, message: str, line: int | None = None):
        self.source = str(source)
        self.line = line
        self.message = message
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = self.source if self.line is None else f"{self.source}:{self.line}"
        return printable(" ".join(f"{where}: {self.message}".split()))  # multi-line text too


class BVHError(InputError):
    """A BVH file that cannot be read as written."""


class SpecError(InputError):
    """A stroke spec (or batch manifest) that violates the schema or does not fit the clip."""
