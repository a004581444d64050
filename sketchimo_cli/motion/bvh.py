"""BVH reader and writer.

Reads studio BVH the way Blender's importer does (position channels replace OFFSET components)
and writes it back without damage: the hierarchy as read, unchanged motion values as their
original text tokens, changed values in fixed notation.
"""

from __future__ import annotations

import os
import re
from itertools import chain

import numpy as np

from ..errors import BVHError
from ..fileio import TEXT_ENCODING, TEXT_ERRORS, atomic_write_text, read_input
from .motion import Motion, SourceText
from .skeleton import VALID_CHANNELS, Joint, Skeleton

_LINE_BREAK = re.compile(r"\r\n|\r|\n")
_RARE_BREAKS = re.compile("[\x0b\x0c\x1c-\x1e\x85\u2028\u2029]")
_CONTROL_BYTES = re.compile(rb"[\x00-\x08\x0e-\x1f\x7f]")
_TOKEN = re.compile(r"\S+")
_SEPARATOR = re.compile(r"\s+")
_FRAMES_VALUE = re.compile(r"(Frames:\s*)(\d+)", re.IGNORECASE)
_ASCII_DIGITS = re.compile(r"[0-9]+")
_ASCII_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NOT_NUMERIC = re.compile(r"[^0-9eE+\-.\s]")
ASCII_RARE_BREAKS = "\x0b\x0c\x1c\x1d\x1e"
# The ASCII characters _NOT_NUMERIC allows (regex \s on str also takes \x1c-\x1f).
NUMERIC_ASCII = b"0123456789eE+-. \t\n\r\x0b\x0c\x1c\x1d\x1e\x1f"
_NON_FINITE = ("nan", "inf", "infinity")
MAX_COUNT_DIGITS = 9
_UTF16_BOMS = (b"\xff\xfe", b"\xfe\xff")
# Values past these make no sense in a clip and would overflow world positions and rates.
MAX_ABS_VALUE = 1e9
MIN_FRAME_TIME = 1e-6
MAX_FRAME_TIME = 3600.0


def read_bvh(path: str | os.PathLike, lenient: bool = False) -> Motion:
    """Read a BVH file; raise BVHError naming the file and line for anything malformed."""
    data = read_input(path, "a BVH file", BVHError)
    return parse_bvh(data, str(path), lenient=lenient)


def parse_bvh(data: bytes | str, source: str = "<string>", lenient: bool = False) -> Motion:
    """Parse BVH text (bytes or str) into a Motion that remembers its source tokens."""
    if isinstance(data, bytes):
        if not data or data.isspace():  # (strip() would copy megabytes to say so)
            raise BVHError(source, "empty file", 1)
        bad = _first_binary_byte(data)
        if bad is not None:
            if data.startswith(_UTF16_BOMS):
                raise BVHError(source, "UTF-16 or UTF-32 text (it starts with a byte-order "
                               "mark): save the clip as ASCII or UTF-8", 1)
            line = data.count(b"\n", 0, bad) + 1
            raise BVHError(source, f"binary data (byte 0x{data[bad]:02x} at offset {bad}), "
                           "not a BVH text file", line)
        text = data.decode(TEXT_ENCODING, TEXT_ERRORS)
    else:
        text = data
        if not text.strip():
            raise BVHError(source, "empty file", 1)
    # str.splitlines also breaks on a few rare separators; use it only when none is present.
    if _has_rare_breaks(text):
        lines = _LINE_BREAK.split(text)  # ends with "" after a final line break
    else:
        lines = text.splitlines()
        if text.endswith(("\n", "\r")):
            lines.append("")
    newline = _dominant_newline(text)
    joints, motion_line = _parse_hierarchy(lines, source)
    skeleton = Skeleton(joints)
    return _parse_motion(lines, motion_line, skeleton, source, newline, lenient)


def _has_rare_breaks(text: str) -> bool:
    """Whether the text holds a line separator other than CR and LF (_RARE_BREAKS); an
    ASCII text is searched for the five ASCII ones alone (a regex over megabytes is slow)."""
    if text.isascii():
        return any(ch in text for ch in ASCII_RARE_BREAKS)
    return _RARE_BREAKS.search(text) is not None


def _first_binary_byte(data: bytes) -> int | None:
    """Offset of the first control byte that no text file holds (NUL, etc.), or None."""
    m = _CONTROL_BYTES.search(data, 0, 1 << 16)  # junk shows itself in the first 64 KiB
    if m:
        return m.start()
    nul = data.find(b"\x00")
    return nul if nul >= 0 else None


def _dominant_newline(text: str) -> str:
    if "\r" not in text:
        return "\n"
    crlf = text.count("\r\n")
    lf = text.count("\n") - crlf
    cr = text.count("\r") - crlf
    return max((crlf, "\r\n"), (lf, "\n"), (cr, "\r"))[1] if (crlf or lf or cr) else "\n"


def _number(token: str, source: str, line: int, what: str) -> float:
    if not _ASCII_NUMBER.fullmatch(token):
        kind = "finite number" if token.strip("+-").lower() in _NON_FINITE else "number"
        raise BVHError(source, f"{what}: '{token[:40]}' is not a {kind}", line)
    value = float(token)
    if not abs(value) <= MAX_ABS_VALUE:
        raise BVHError(source, f"{what}: '{token[:40]}' is beyond +-{MAX_ABS_VALUE:g} (not a "
                       "usable finite number)", line)
    return value


def _count(token: str) -> int | None:
    """A count of ASCII digits (at most MAX_COUNT_DIGITS), or None."""
    if len(token) > MAX_COUNT_DIGITS or not _ASCII_DIGITS.fullmatch(token):
        return None
    return int(token)


def _parse_hierarchy(lines: list[str], source: str) -> tuple[list[Joint], int]:
    """Parse HIERARCHY up to MOTION; return the joints and the index of the MOTION line."""
    i = _skip_blank(lines, 0)
    if i >= len(lines) or lines[i].strip() != "HIERARCHY":
        if i < len(lines) and lines[i].lstrip().startswith("\ufeff"):
            raise BVHError(source, "a UTF-8 byte-order mark before HIERARCHY (Blender does "
                           "not read such a clip either): save it without the mark", i + 1)
        found = lines[i].strip()[:40] if i < len(lines) else "end of file"
        raise BVHError(source, f"expected HIERARCHY, found '{found}'", i + 1)
    joints: list[Joint] = []
    seen: dict[str, int] = {}
    # Each open block: (kind, joint index, line opened); kind is "joint" or "end".
    stack: list[tuple[str, int, int]] = []
    pending: tuple[str, int, int] | None = None  # a block header waiting for its "{"
    end_offset: list | None = None
    i += 1
    while i < len(lines):
        raw = lines[i]
        lineno = i + 1
        stripped = raw.strip()
        i += 1
        if not stripped:
            continue
        words = stripped.split()
        key = words[0]
        if pending is not None:
            if key != "{":
                raise BVHError(source, f"expected '{{' after line {pending[2]}, found '{key}'",
                               lineno)
            stack.append(pending)
            pending = None
            words = words[1:]
            if not words:
                continue
            stripped = " ".join(words)
            key = words[0]
        if key in ("ROOT", "JOINT"):
            if key == "ROOT" and stack:
                raise BVHError(source, "ROOT inside another joint", lineno)
            if key == "JOINT" and (not stack or stack[-1][0] != "joint"):
                raise BVHError(source, "JOINT outside a joint block", lineno)
            name = stripped[len(key):].strip()
            opens = name.endswith("{")
            if opens:
                name = name[:-1].rstrip()
            if not name:
                raise BVHError(source, f"{key} without a name", lineno)
            if name in seen:
                raise BVHError(source, f"duplicate joint name '{name}' (first on line "
                               f"{seen[name]})", lineno)
            seen[name] = lineno
            parent = stack[-1][1] if stack else -1
            joints.append(Joint(name=name, parent=parent, offset=np.zeros(3), channels=[]))
            block = ("joint", len(joints) - 1, lineno)
            if opens:
                stack.append(block)
            else:
                pending = block
        elif key == "End" and len(words) >= 2 and words[1] == "Site":
            if not stack or stack[-1][0] != "joint":
                raise BVHError(source, "End Site outside a joint block", lineno)
            block = ("end", stack[-1][1], lineno)
            end_offset = None
            if words[-1] == "{":
                stack.append(block)
            else:
                pending = block
        elif key == "OFFSET":
            if not stack:
                raise BVHError(source, "OFFSET outside a joint block", lineno)
            if len(words) != 4:
                raise BVHError(source, f"OFFSET needs 3 numbers, found {len(words) - 1}", lineno)
            values = np.array([_number(t, source, lineno, "OFFSET") for t in words[1:]])
            kind, idx, _ = stack[-1]
            if kind == "joint":
                joints[idx].offset = values
                joints[idx].offset_text = words[1:]
            else:
                end_offset = [values, words[1:]]
        elif key == "CHANNELS":
            if not stack or stack[-1][0] != "joint":
                raise BVHError(source, "CHANNELS outside a joint block", lineno)
            joint = joints[stack[-1][1]]
            count = _count(words[1] if len(words) > 1 else "")
            if count is None:
                raise BVHError(source, "CHANNELS needs a count (ASCII digits)", lineno)
            names = words[2:]
            if count > 6:
                raise BVHError(source, f"CHANNELS count {count} is over 6", lineno)
            if len(names) != count:
                raise BVHError(source, f"CHANNELS says {count} but lists {len(names)}", lineno)
            for ch in names:
                if ch not in VALID_CHANNELS:
                    raise BVHError(source, f"unknown channel name '{ch}'", lineno)
            if len(set(names)) != len(names):
                raise BVHError(source, "a channel is listed twice", lineno)
            joint.channels = names
        elif key == "}":
            for extra in words:
                if extra != "}":
                    raise BVHError(source, f"unexpected '{extra}' after '}}'", lineno)
                if not stack:
                    raise BVHError(source, "'}' without an open block", lineno)
                kind, idx, opened = stack.pop()
                if kind == "end":
                    if end_offset is None:
                        raise BVHError(source, f"End Site opened on line {opened} has no "
                                       "OFFSET", lineno)
                    joints[idx].end_sites.append((end_offset[0], end_offset[1]))
                    end_offset = None
        elif key == "MOTION":
            if stack or pending:
                block = (stack or [pending])[-1]
                raise BVHError(source, f"MOTION before the block opened on line {block[2]} "
                               "is closed", lineno)
            if not joints:
                raise BVHError(source, "no ROOT before MOTION", lineno)
            return joints, i - 1
        else:
            raise BVHError(source, f"unexpected '{key}' in HIERARCHY", lineno)
    if stack or pending:
        block = (stack or [pending])[-1]
        raise BVHError(source, f"truncated: block opened on line {block[2]} is never closed",
                       len(lines))
    raise BVHError(source, "missing MOTION section", len(lines))


def _skip_blank(lines: list[str], i: int) -> int:
    while i < len(lines) and not lines[i].strip():
        i += 1
    return i


def _header_value(lines: list[str], i: int, label: str, source: str) -> tuple[str, int]:
    """Read a 'Frames: N' / 'Frame Time: t' line; return its value token and line index."""
    i = _skip_blank(lines, i)
    if i >= len(lines):
        raise BVHError(source, f"truncated: missing '{label}' line", len(lines))
    stripped = lines[i].strip()
    words, label_words = stripped.split(), label.split()
    # as Blender reads it: the label's words in any case, any white space between them
    if [w.lower() for w in words[:len(label_words)]] != [w.lower() for w in label_words]:
        raise BVHError(source, f"expected '{label}', found '{stripped[:40]}'", i + 1)
    value = words[len(label_words):]
    if len(value) != 1:
        raise BVHError(source, f"'{label}' needs one value, found '{' '.join(value)}'", i + 1)
    return value[0], i


def _parse_motion(lines: list[str], motion_line: int, skeleton: Skeleton, source: str,
                  newline: str, lenient: bool) -> Motion:
    count_text, i = _header_value(lines, motion_line + 1, "Frames:", source)
    frames_line = i + 1
    declared = _count(count_text)
    if declared is None:
        raise BVHError(source, f"Frames: '{count_text[:40]}' is not a whole number (ASCII "
                       f"digits, at most {MAX_COUNT_DIGITS})", frames_line)
    time_text, i = _header_value(lines, i + 1, "Frame Time:", source)
    frame_time = _number(time_text, source, i + 1, "Frame Time")
    if not MIN_FRAME_TIME <= frame_time <= MAX_FRAME_TIME:
        raise BVHError(source, f"Frame Time must be between {MIN_FRAME_TIME:g} and "
                       f"{MAX_FRAME_TIME:g} s, found '{time_text[:40]}'", i + 1)
    data_start = i + 1
    data_lines: list[str] = []
    numbers: list[int] = []
    for k in range(data_start, len(lines)):
        if lines[k].strip():
            data_lines.append(lines[k])
            numbers.append(k + 1)
    warnings: list[str] = []
    if len(data_lines) != declared:
        msg = f"Frames: says {declared} but there are {len(data_lines)} data lines"
        if not lenient:
            raise BVHError(source, msg + " (--lenient reads the data lines)", frames_line)
        warnings.append(f"{source}:{frames_line}: {msg}; read the data lines")
    width = skeleton.num_channels
    values = _fast_numbers(data_lines, width)
    if values is None:
        values = _checked_numbers(data_lines, numbers, width, source)
    text = SourceText(values=values.copy(), lines=data_lines, frame_time_text=time_text,
                      newline=newline, header=lines[:data_start],
                      frames_index=frames_line - 1, body=lines[data_start:],
                      data_index=[n - 1 - data_start for n in numbers],
                      skeleton_key=_skeleton_key(skeleton))
    return Motion(skeleton=skeleton, values=values, frame_time=frame_time, source=text,
                  warnings=warnings)


def _fast_numbers(data_lines: list[str], width: int) -> np.ndarray | None:
    """The data lines' numbers (rows x width) read by numpy's C parser, or None when any
    line is not `width` plain ASCII numbers within +-MAX_ABS_VALUE (then _checked_numbers
    finds and names it). numpy parses tokens as Python's float() does, bit for bit."""
    if not data_lines:
        return np.zeros((0, width))
    if not _plain_numeric("".join(data_lines)):
        return None
    try:
        values = np.loadtxt(data_lines, dtype=np.float64, comments=None, ndmin=2)
    except ValueError:
        return None
    if values.shape != (len(data_lines), width) or \
            not np.all(np.abs(values) <= MAX_ABS_VALUE):
        return None
    return values


def _plain_numeric(text: str) -> bool:
    """No character _NOT_NUMERIC refuses (ASCII text: by deleting the allowed bytes, about
    ten times faster than the regex over a clip's data)."""
    if text.isascii():
        return not text.encode("ascii").translate(None, NUMERIC_ASCII)
    return _NOT_NUMERIC.search(text) is None


def _checked_numbers(data_lines: list[str], numbers: list[int], width: int,
                     source: str) -> np.ndarray:
    """The data lines' numbers token by token; raise BVHError naming the first bad line."""
    rows = [line.split() for line in data_lines]
    for row, lineno in zip(rows, numbers):
        if len(row) != width:
            raise BVHError(source, f"data line has {len(row)} values, expected {width}",
                           lineno)
    try:
        values = np.array(list(chain.from_iterable(rows)), dtype=np.float64)
    except ValueError:
        values = None
    # float() also takes '1_0', '١٢' and 'nan': only plain ASCII numbers pass
    odd = _NOT_NUMERIC.search("".join(data_lines)) is not None
    if values is None or odd or not np.all(np.abs(values) <= MAX_ABS_VALUE):
        for row, lineno in zip(rows, numbers):
            for token in row:
                _number(token, source, lineno, "motion value")
    return values.reshape(len(rows), width)


def format_value(value: float) -> str:
    """Fixed notation (never an exponent), rounded to 6 decimals, trailing zeros trimmed.
    (Python's correctly rounded '.6f', as numpy's format_float_positional(precision=6,
    unique=False) gives it, digit for digit, in a third less time.)"""
    text = f"{value:.6f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def format_bvh(motion: Motion) -> str:
    """The BVH text of a motion: hierarchy and header lines as read (whitespace included),
    untouched rows as read, changed values in fixed notation between the row's own
    separators. Byte-identical to the input when nothing changed."""
    src = motion.source
    nl = src.newline if src else "\n"
    rows = _format_rows(motion)
    if src is not None and src.header and src.skeleton_key == _skeleton_key(motion.skeleton):
        header = list(src.header)
        header[src.frames_index] = _FRAMES_VALUE.sub(
            lambda m: m.group(1) + str(motion.num_frames), header[src.frames_index], count=1)
        if motion.frame_time != float(src.frame_time_text):
            time_index = len(header) - 1
            header[time_index] = header[time_index].replace(
                src.frame_time_text, _frame_time_text(motion.frame_time), 1)
        if len(rows) == len(src.data_index):
            body = list(src.body)
            for k, row in zip(src.data_index, rows):
                body[k] = row
            return nl.join(header + body)
        return nl.join(header + rows) + nl
    out: list[str] = ["HIERARCHY"]
    _format_hierarchy(motion.skeleton, out)
    out.append("MOTION")
    out.append(f"Frames: {motion.num_frames}")
    same_time = src is not None and motion.frame_time == float(src.frame_time_text)
    time_text = src.frame_time_text if same_time else _frame_time_text(motion.frame_time)
    out.append(f"Frame Time: {time_text}")
    return nl.join(out + rows) + nl


def _frame_time_text(frame_time: float) -> str:
    return np.format_float_positional(frame_time, precision=7, unique=False, trim="-")


def _format_rows(motion: Motion) -> list[str]:
    """Each frame's data line: the source line where no value changed, else the source line
    with only its changed tokens replaced (separators kept), else values joined by the
    input's separator."""
    src = motion.source
    if src is None or src.values.shape != motion.values.shape:
        sep = _separator(src.lines[0]) if src is not None and src.lines else " "
        return [sep.join(format_value(v) for v in row) for row in motion.values]
    changed = ~((motion.values == src.values)
                | (np.isnan(motion.values) & np.isnan(src.values)))
    rows = list(src.lines)
    for f in np.flatnonzero(changed.any(axis=1)):
        line = src.lines[f]
        spans = [m.span() for m in _TOKEN.finditer(line)]
        parts, pos = [], 0
        for c in np.flatnonzero(changed[f]):
            start, stop = spans[c]
            parts += [line[pos:start], format_value(motion.values[f, c])]
            pos = stop
        parts.append(line[pos:])
        rows[f] = "".join(parts)
    return rows


def _separator(line: str) -> str:
    """The whitespace between a data line's first two values (one space if it has none)."""
    m = _SEPARATOR.search(line.strip())
    return m.group(0) if m else " "


def _skeleton_key(skeleton: Skeleton) -> tuple:
    """Everything the hierarchy text says: when it still matches the text as read, the text
    is written back verbatim."""
    return tuple((j.name, j.parent, tuple(j.channels),
                  tuple(j.offset_text) or tuple(j.offset.tolist()), tuple(j.offset.tolist()),
                  tuple((tuple(o.tolist()), tuple(t)) for o, t in j.end_sites))
                 for j in skeleton.joints)


def _format_hierarchy(skeleton: Skeleton, out: list[str]) -> None:
    """The HIERARCHY lines, depth first with an explicit stack (chains of any depth)."""
    # Stack items: ("open", joint, depth) emits a joint and schedules its children and its
    # closing lines; ("close", joint, depth) emits its End Sites and its closing brace.
    stack = [("open", root, 0) for root in reversed(skeleton.roots())]
    while stack:
        action, j, depth = stack.pop()
        joint = skeleton.joints[j]
        pad = "\t" * depth
        if action == "close":
            for off, text in joint.end_sites:
                out.append(f"{pad}\tEnd Site")
                out.append(pad + "\t{")
                out.append(f"{pad}\t\tOFFSET {' '.join(text or [format_value(v) for v in off])}")
                out.append(pad + "\t}")
            out.append(pad + "}")
            continue
        out.append(f"{pad}{'ROOT' if joint.parent < 0 else 'JOINT'} {joint.name}")
        out.append(pad + "{")
        offset = joint.offset_text or [format_value(v) for v in joint.offset]
        out.append(f"{pad}\tOFFSET {' '.join(offset)}")
        out.append(f"{pad}\tCHANNELS {len(joint.channels)}"
                   + "".join(" " + c for c in joint.channels))
        stack.append(("close", j, depth))
        stack.extend(("open", child, depth + 1) for child in reversed(skeleton.children[j]))


def write_bvh(motion: Motion, path: str | os.PathLike) -> None:
    """Write the motion to `path` atomically."""
    atomic_write_text(path, format_bvh(motion))
