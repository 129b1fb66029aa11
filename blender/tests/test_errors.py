"""Esc interrupts the CLI and loads the partial image within 2 s; a missing binary, a too old
one and a bad dataset path are Blender error reports (RuntimeError from the operator, with the
message), not tracebacks."""

import os
import stat
import subprocess
import sys
import textwrap
import time

import pytest

import conftest as c
from conftest import bpy


def test_cancel_returns_quickly_with_the_partial_image(addon, tmp_path, monkeypatch):
    from btf_trace import engine

    scene = c.plane_scene(resolution=(48, 48), spp=200000)
    scene.btf_trace.export_dir = str(tmp_path)
    state = {}

    def should_stop(self):
        # Esc is "pressed" 1.5 s after the CLI started reporting progress.
        now = time.monotonic()
        state.setdefault("first", now)
        if now - state["first"] >= 1.5:
            state.setdefault("pressed", now)
            return True
        return False

    monkeypatch.setattr(engine.BtfTraceRenderEngine, "_should_stop", should_stop)
    bpy.ops.render.render()
    returned = time.monotonic()
    took = returned - state["pressed"]
    print(f"returned {took:.2f} s after Esc")
    assert took < 2.0, took
    run = engine.LAST_RUN
    assert run["interrupted"] and run["returncode"] == 2, run
    assert run["done"]["interrupted"] is True
    _, _, px = c.render_result_pixels(scene, str(tmp_path / "partial_result.exr"))
    lit = sum(1 for v in px[0::4] if v > 0.01)
    assert lit > len(px) // 8, lit
    # No btf-trace process is left behind.
    left = subprocess.run(["pgrep", "-f", run["gltf"]], capture_output=True, text=True).stdout.split()
    assert not left, left


SCRIPT = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {tests!r})
    import conftest as c
    c.enable_addon({binary!r})
    scene = c.plane_scene(dataset={dataset!r})
    try:
        c.bpy.ops.render.render()
        print("RENDERED")
    except RuntimeError as e:
        print("REPORTED:", e)
    """
)


def render_in_subprocess(binary, dataset=c.FABRIC):
    code = SCRIPT.format(tests=c.HERE, binary=binary, dataset=dataset)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    out = p.stdout + p.stderr
    assert p.returncode == 0, out
    assert "Traceback" not in out, out
    reported = [l for l in p.stdout.splitlines() if l.startswith("REPORTED:")]
    return reported[0] if reported else None, out


def test_missing_binary_is_a_report(tmp_path):
    reported, out = render_in_subprocess(str(tmp_path / "no-such-btf-trace"))
    assert reported and "btf-trace binary not found" in reported and "preferences" in reported, out


def test_too_old_binary_is_a_report(tmp_path):
    old = tmp_path / "btf-trace"
    old.write_text("#!/bin/sh\nif [ \"$1\" = --version ]; then echo 'btf-trace 0.0.9'; else echo 'usage'; fi\n")
    old.chmod(old.stat().st_mode | stat.S_IEXEC)
    reported, out = render_in_subprocess(str(old))
    assert reported and "too old" in reported and "0.0.9" in reported, out


def test_bad_dataset_is_the_cli_error_line(btf_bin, tmp_path):
    missing = str(tmp_path / "no-such-dataset")
    reported, out = render_in_subprocess(btf_bin, dataset=missing)
    assert reported and "no-such-dataset" in reported, out
    # The report is the CLI's own error line, prefixed by the binary's name.
    assert reported.startswith("REPORTED: Error: btf-trace: "), reported
    assert "No such file or directory" in reported, reported
