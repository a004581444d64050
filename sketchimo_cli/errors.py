"""User-facing input errors: one line naming the file, the line or field, and what is wrong."""

from __future__ import annotations


class InputError(Exception):
    """Bad input from the user; the CLI prints it as one line and exits with code 2."""

    def __init__(self, source: str, message: str, line: int | None = None):
        self.source = str(source)
        self.line = line
        self.message = message
        super().__init__(self.one_line())

    def one_line(self) -> str:
        where = self.source if self.line is None else f"{self.source}:{self.line}"
        return " ".join(f"{where}: {self.message}".split())  # a parser's multi-line text too


class BVHError(InputError):
    """A BVH file that cannot be read as written."""


class SpecError(InputError):
    """A stroke spec (or batch manifest) that violates the schema or does not fit the clip."""
