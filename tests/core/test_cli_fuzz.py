"""Property: the CLI never prints a traceback, whatever random mutations are made to the sample's
tables and project file (run and validate, in-process through ``cli.main``)."""

import contextlib
import io
import shutil
import traceback
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from aerotri_core.cli import main

SAMPLE = Path(__file__).resolve().parents[2] / "resources" / "sample"
FILES = ["image_points.csv", "control.csv", "fiducials.csv", "project.toml"]
# bytes that matter to CSV, TOML and numbers, and a few hostile ones (NUL, controls, non-UTF-8, BOM)
BYTES = list(b",.;\n\r-e0159x \"'[]=#{}:\t") + [0, 1, 27, 127, 0xFF, 0xC3]
TOKENS = [b"nan", b"inf", b"1e30", b"-1e30", b"\xef\xbb\xbf", b"0", b"-", b'"', b"\x00", b"true", b"[]",
          b"imge_um = 3\n", b"[adjustmnet]\n", b"robust = true\n", b"reject_blunders = true\n",
          b"method = \"bundle\"\n", b"1e-300", b"9" * 40]


@st.composite
def mutation(draw):
    name = draw(st.sampled_from(FILES))
    raw = bytearray((SAMPLE / name).read_bytes())
    for _ in range(draw(st.integers(1, 5))):
        pos = draw(st.integers(0, len(raw)))
        op = draw(st.sampled_from(["flip", "delete", "insert", "token", "cut", "duplicate-line"]))
        if op == "flip" and pos < len(raw):
            raw[pos] = draw(st.sampled_from(BYTES))
        elif op == "delete" and pos < len(raw):
            del raw[pos:pos + draw(st.integers(1, 8))]
        elif op == "insert":
            raw[pos:pos] = bytes([draw(st.sampled_from(BYTES))])
        elif op == "token":
            raw[pos:pos] = draw(st.sampled_from(TOKENS))
        elif op == "cut":
            del raw[pos:]
        elif op == "duplicate-line":
            start = raw.rfind(b"\n", 0, pos) + 1
            end = raw.find(b"\n", pos)
            end = len(raw) if end < 0 else end + 1
            raw[end:end] = raw[start:end]
    command = draw(st.sampled_from([["validate"], ["run"], ["run", "--method", "bundle"]]))
    return name, bytes(raw), command


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(case=mutation())
def test_the_cli_never_prints_a_traceback(tmp_path_factory, case):
    name, raw, command = case
    d = tmp_path_factory.mktemp("fuzz")
    for f in SAMPLE.iterdir():
        shutil.copy(f, d / f.name)
    (d / name).write_bytes(raw)
    argv = [command[0], str(d / "project.toml"), *command[1:]]
    if command[0] == "run":
        argv += ["--out", str(d / "out"), "--quiet"]
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except BaseException:  # what would reach the user as a traceback
            pytest.fail(f"{name} mutated, {' '.join(command)}: traceback\n{traceback.format_exc()}")
    text = err.getvalue()
    assert "Traceback" not in text
    assert code in (0, 2, 3), (code, text)
    if code:
        assert text.startswith("error: ") or "\nerror: " in text, text
