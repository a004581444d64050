"""`batch --junit`: one testcase per job, failures for regressions, residuals and solver
failures, errors for bad input, the figures as properties; valid against the JUnit schema CI
systems read (tests/fixtures/junit.xsd)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner

from sketchimo_cli.cli import main

from .test_batch import _job, _manifest
from .test_batch import work as work  # noqa: F401  (the fixture)

xmlschema = pytest.importorskip("xmlschema", reason="xmlschema (a dev dependency) is missing")
SCHEMA = Path(__file__).parent / "fixtures" / "junit.xsd"


def test_junit_of_a_batch_with_a_regression_a_residual_failure_and_bad_input(work: Path):
    jobs = [_job("wave_hand_path.yaml", "ok"),
            _job("wave_hand_path.yaml", "regressed", golden="wave.bvh", tol="0.000001"),
            _job("walk_arm_swing.yaml", "missed", max_residual_px=0.0001),
            _job("broken.yaml", "broken")]
    manifest = _manifest(work, jobs)
    junit = work / "out" / "junit.xml"
    result = CliRunner().invoke(main, ["batch", str(manifest), "--keep-going", "-q",
                                       "--junit", str(junit)])
    assert result.exit_code == 1, result.output
    xmlschema.XMLSchema(str(SCHEMA)).validate(str(junit))

    root = ET.parse(junit).getroot()
    suite = root.find("testsuite")
    assert (suite.get("tests"), suite.get("failures"), suite.get("errors")) == ("4", "2", "1")
    cases = suite.findall("testcase")
    assert [c.get("name").split()[0] for c in cases] == [f"jobs[{i}]" for i in range(4)]
    assert cases[0].find("failure") is None and cases[0].find("error") is None
    assert cases[1].find("failure").get("type") == "regression"
    assert "differs from golden" in cases[1].find("failure").get("message")
    assert cases[2].find("failure").get("type") == "residual_over_limit"
    error = cases[3].find("error")
    assert error.get("type") == "bad_input" and "NoSuchJoint" in error.get("message")
    props = [{p.get("name"): p.get("value") for p in c.find("properties")} for c in cases]
    assert float(props[2]["residual_px"]) > 0.0001
    assert float(props[2]["edit0.gate.value"]) == pytest.approx(
        float(props[2]["residual_px"]), rel=1e-5)
    assert props[2]["edit0.gate.figure"] == "shape_px.hausdorff"
    assert float(props[1]["golden.max"]) > float(props[1]["golden.tol"])
    for p, case in zip(props, cases):
        assert float(p["time.job_s"]) == float(case.get("time")) >= 0
        assert p["status"] in ("ok", "regression", "residual_over_limit", "error")
    assert "edit0.time.ik_s" in props[0]


def test_an_invalid_junit_file_fails_the_schema(tmp_path: Path):
    """The schema is not a rubber stamp: a testcase without its classname is refused."""
    bad = tmp_path / "bad.xml"
    bad.write_text('<testsuites><testsuite name="s" tests="1" failures="0" errors="0">'
                   '<testcase name="x" time="0.1"/></testsuite></testsuites>')
    with pytest.raises(xmlschema.XMLSchemaValidationError):
        xmlschema.XMLSchema(str(SCHEMA)).validate(str(bad))


def test_characters_xml_cannot_hold_are_escaped(work: Path, tmp_path: Path):
    """A message with a control character or an undecodable byte (a joint or file name read
    with surrogateescape) still gives a valid file."""
    from sketchimo_cli.batch import BatchResult, JobResult, parse_manifest
    from sketchimo_cli.report.junit import junit_xml

    manifest = parse_manifest("sketchimo_batch: 1\njobs:\n  - {clip: wave.bvh, spec: "
                              "wave_hand_path.yaml, output: out/a.bvh}\n", "m.yaml", work)
    job = JobResult(0, "error", message="bad joint 'L\x01eg\udcff' \x7f", seconds=0.1,
                    warnings=["odd \x1b[31m"])
    text = junit_xml(BatchResult(manifest, [job], False, 1, 0.1))
    path = tmp_path / "j.xml"
    path.write_text(text, encoding="utf-8")
    xmlschema.XMLSchema(str(SCHEMA)).validate(str(path))
    error = ET.parse(path).getroot().find("testsuite/testcase/error")
    assert error.get("message") == "bad joint 'L\\x01eg\\xff' \x7f"


def test_junit_to_stdout_is_refused(work: Path):
    manifest = _manifest(work, [_job("wave_hand_path.yaml", "a")])
    result = CliRunner().invoke(main, ["batch", str(manifest), "--junit", "-"])
    assert result.exit_code == 2 and "--junit" in result.output
