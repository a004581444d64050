"""Pictures of sketch spaces and edits: SVG files and a self-contained HTML report.

SketchiMo is an interactive tool; in batch, these pictures stand in for its viewport. The
work is split by job: `svg` (primitives), `figure` (the character), `space_picture`,
`edit_picture`, `plots`, `player` (the HTML motion player) and `html_page`; the data of the
character comes from `scene`. This module is the entry point the CLI and API import.
"""

from __future__ import annotations

from .edit_picture import edit_svg, thumbnail_svg
from .html_page import html_report, index_page
from .space_picture import space_svg

__all__ = ["space_svg", "edit_svg", "thumbnail_svg", "html_report", "index_page"]
