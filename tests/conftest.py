"""Shared test fixtures: paths to the project's sample motions and to ../shared real clips."""

from __future__ import annotations

import os
import socket
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_motions"
SHARED_MOCAP = ROOT.parent / "shared" / "mocap"

# Every report the suite writes (in this process and in the CLI processes it starts) is
# validated against report_v1.schema.json before it is written (report.report_json).
os.environ["SKETCHIMO_CHECK_REPORTS"] = "1"


def shared_clips() -> list[Path]:
    """The real studio clips in ../shared/mocap (empty when that folder is absent)."""
    return sorted(SHARED_MOCAP.glob("*.bvh")) if SHARED_MOCAP.is_dir() else []


def shared_clip_params():
    """pytest params over the shared clips, or one skipped param saying why."""
    clips = shared_clips()
    if not clips:
        return [pytest.param(None, marks=pytest.mark.skip(
            reason=f"real clips not available: {SHARED_MOCAP} is absent"))]
    return [pytest.param(c, id=c.stem) for c in clips]


def shared_clip(name: str) -> Path:
    """One named shared clip, skipping the test with a clear reason when it is absent."""
    path = SHARED_MOCAP / name
    if not path.is_file():
        pytest.skip(f"real clip not available: {path} is absent")
    return path


@pytest.fixture
def socket_sink(tmp_path):
    """A listening Unix socket in tmp_path: yields (path, received), where received gets the
    bytes of the one connection once the test has written and the fixture has joined."""
    path = str(tmp_path / "sink.sock")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(path)
    server.listen(1)
    received: list[bytes] = []

    def serve():
        conn, _ = server.accept()
        with conn:
            chunks = []
            while chunk := conn.recv(65536):
                chunks.append(chunk)
            received.append(b"".join(chunks))

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()

    def finish() -> list[bytes]:
        thread.join(10)
        return received

    yield path, finish
    server.close()


@pytest.fixture(autouse=True)
def _schema_fast_cross_checked(monkeypatch):
    """Every document a loader in this process finds valid without jsonschema
    (spec.schema_fast) is checked by jsonschema too: the suite's specs, manifests and
    profiles, valid and invalid, all cross-check the fast path."""
    from sketchimo_cli.spec import schema_fast

    real = schema_fast.valid

    def checked(schema, instance):
        verdict = real(schema, instance)
        if verdict:
            import jsonschema

            assert jsonschema.Draft202012Validator(schema).is_valid(instance), \
                "schema_fast found valid a document jsonschema does not"
        return verdict

    monkeypatch.setattr(schema_fast, "valid", checked)
