"""Byte-exact pass-through: a clip read and written back unchanged is the same file, byte for
byte (indentation, trailing spaces, header separators, line endings); changed rows keep the
input's value separators."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from sketchimo_cli.cli import main
from sketchimo_cli.motion.bvh import format_bvh, parse_bvh

from .conftest import shared_clip_params

ODD = ("HIERARCHY  \r\n"
       "ROOT Hips \r\n"
       "{\r\n"
       "   OFFSET 0 0 0\r\n"
       "   CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation \r\n"
       "   End Site\r\n"
       "   {\r\n"
       "      OFFSET 0 5 0\r\n"
       "   }\r\n"
       "}\r\n"
       "MOTION\r\n"
       "Frames:\t3\r\n"
       "Frame Time:\t  0.0333333 \r\n"
       " 1\t2\t3  0 0 0 \r\n"
       "\r\n"
       "1\t2\t3  0 0 0\r\n"
       "1\t2\t3  5e-01 0 0")


@pytest.mark.parametrize("clip", shared_clip_params())
def test_empty_spec_writes_every_shared_clip_back_byte_for_byte(clip, tmp_path):
    spec = tmp_path / "none.yaml"
    spec.write_text("sketchimo: 1\ncameras: {}\nedits: []\n")
    out = tmp_path / "out.bvh"
    result = CliRunner().invoke(main, ["edit", str(clip), str(spec), "-o", str(out), "-q"])
    assert result.exit_code == 0, result.output
    assert out.read_bytes() == clip.read_bytes()


def test_odd_whitespace_survives_a_round_trip():
    motion = parse_bvh(ODD.encode())
    assert format_bvh(motion) == ODD


def test_changed_values_keep_the_rows_separators():
    motion = parse_bvh(ODD.encode())
    motion.values[0, 1] = 2.5
    motion.values[2, 3] = 7.0
    lines = format_bvh(motion).split("\r\n")
    assert lines[13] == " 1\t2.5\t3  0 0 0 "
    assert lines[14] == ""
    assert lines[15] == "1\t2\t3  0 0 0"
    assert lines[16] == "1\t2\t3  7 0 0"


def test_a_new_frame_count_keeps_the_header_and_the_separator():
    motion = parse_bvh(ODD.encode())
    motion.values = motion.values[:2] + 1.0
    text = format_bvh(motion)
    lines = text.split("\r\n")
    assert lines[:11] == ODD.split("\r\n")[:11]
    assert lines[11] == "Frames:\t2"
    assert lines[12] == "Frame Time:\t  0.0333333 "
    assert lines[13] == "2\t3\t4\t1\t1\t1"
    assert text.endswith("\r\n")
    assert parse_bvh(text.encode()).num_frames == 2


def test_a_changed_skeleton_or_frame_time_is_written_from_the_model():
    motion = parse_bvh(ODD.encode())
    motion.frame_time = 0.04
    assert "Frame Time:\t  0.04 \r\n" in format_bvh(motion)
    motion.skeleton.joints[0].channels = list(motion.skeleton.joints[0].channels)
    motion.skeleton.joints[0].offset_text = ["1", "0", "0"]
    text = format_bvh(motion)
    assert "\tOFFSET 1 0 0\r\n" in text and "Frame Time: 0.04\r\n" in text
    assert parse_bvh(text.encode()).num_frames == 3
