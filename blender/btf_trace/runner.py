"""Runs the ``btf-trace`` binary: finds and checks it, reads its ``--progress json`` lines, and
interrupts it on request. Pure Python (no ``bpy``), so it is testable on its own."""

import json
import os
import re
import shutil
import signal
import subprocess
import threading
import time

#: The oldest CLI this add-on works with: it needs ``--progress json`` and per-material BTF
#: parameters in glTF extras (both came with 0.1.0's Blender support).
MIN_VERSION = (0, 1, 0)

#: How long an interrupted render may take to write its partial image before it is killed.
INTERRUPT_GRACE_S = 1.5


class BinaryError(Exception):
    """The ``btf-trace`` binary is missing, broken or too old (the message says which and how
    to fix it)."""


class RenderError(Exception):
    """``btf-trace`` refused the scene or its settings; the message is its ``error:`` line."""


def find_binary(configured=""):
    """The binary to run: ``configured`` when given (a file path), else ``btf-trace`` on PATH."""
    if configured:
        path = os.path.expanduser(configured)
        if os.path.isdir(path):
            path = os.path.join(path, "btf-trace")
        if not os.path.isfile(path):
            raise BinaryError(
                f"btf-trace binary not found at {configured}: build it with "
                "`cargo build --release -p btf-trace` and set its path in the add-on's preferences "
                "(Edit > Preferences > Add-ons > btf-trace)"
            )
        if not os.access(path, os.X_OK):
            raise BinaryError(f"{path} is not executable: chmod +x it, or choose another binary")
        return path
    found = shutil.which("btf-trace")
    if not found:
        raise BinaryError(
            "btf-trace was not found on PATH: install it with `cargo install --path crates/cli` "
            "or set the binary's path in the add-on's preferences "
            "(Edit > Preferences > Add-ons > btf-trace)"
        )
    return found


def parse_version(text):
    """``(major, minor, patch)`` from ``btf-trace --version`` output, or ``None``."""
    m = re.search(r"(\d+)\.(\d+)\.(\d+)", text)
    return tuple(int(g) for g in m.groups()) if m else None


_checked = {}


def check_binary(path):
    """Checks that ``path`` runs and is recent enough; returns its version string. Results are
    remembered per (path, modification time)."""
    try:
        key = (path, os.stat(path).st_mtime_ns)
    except OSError as e:
        raise BinaryError(f"cannot use {path}: {e.strerror}") from None
    if key in _checked:
        return _checked[key]
    try:
        out = subprocess.run(
            [path, "--version"], capture_output=True, text=True, timeout=20, check=False
        )
        helptext = subprocess.run(
            [path, "--help"], capture_output=True, text=True, timeout=20, check=False
        ).stdout
    except (OSError, subprocess.TimeoutExpired) as e:
        raise BinaryError(f"cannot run {path}: {e}") from None
    version = parse_version(out.stdout)
    if out.returncode != 0 or version is None:
        raise BinaryError(
            f"{path} does not look like btf-trace (`--version` printed {out.stdout.strip()!r}); "
            "choose the btf-trace binary in the add-on's preferences"
        )
    if version < MIN_VERSION or "--progress" not in helptext:
        need = ".".join(map(str, MIN_VERSION))
        raise BinaryError(
            f"{path} is btf-trace {'.'.join(map(str, version))}, too old for this add-on "
            f"(it needs {need} or later with --progress json): rebuild it from the repository "
            "with `cargo build --release -p btf-trace`"
        )
    _checked[key] = out.stdout.strip()
    return _checked[key]


class Run:
    """One running render. ``poll()`` returns the latest progress; ``interrupt()`` asks the
    CLI to stop (SIGINT: it writes the image so far and exits with status 2)."""

    def __init__(self, command, cwd=None):
        self.command = list(command)
        self.started = time.monotonic()
        self.progress = 0.0
        self.done_event = None
        self.start_event = None
        self.errors = []
        self.warnings = []
        self.stderr_lines = []
        self.interrupted = False
        self._lock = threading.Lock()
        kwargs = {}
        if os.name == "posix":
            # Its own process group: a Ctrl-C in Blender's terminal does not reach the CLI twice.
            kwargs["start_new_session"] = True
        self.proc = subprocess.Popen(
            self.command,
            cwd=cwd,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            errors="replace",
            **kwargs,
        )
        self._out_chunks = []
        self._threads = [
            threading.Thread(target=self._read_stderr, daemon=True),
            threading.Thread(target=self._read_stdout, daemon=True),
        ]
        for t in self._threads:
            t.start()

    def _read_stdout(self):
        for line in self.proc.stdout:
            with self._lock:
                self._out_chunks.append(line)

    def _read_stderr(self):
        for line in self.proc.stderr:
            line = line.rstrip("\n")
            event = None
            if line.startswith("{"):
                try:
                    event = json.loads(line)
                except ValueError:
                    event = None
            with self._lock:
                if isinstance(event, dict):
                    kind = event.get("event")
                    if kind == "progress":
                        self.progress = float(event.get("fraction", 0.0))
                    elif kind == "start":
                        self.start_event = event
                    elif kind == "done":
                        self.done_event = event
                    continue
                self.stderr_lines.append(line)
                if line.startswith("error:"):
                    self.errors.append(line[len("error:"):].strip())
                elif line.startswith("warning:"):
                    self.warnings.append(line[len("warning:"):].strip())

    @property
    def stdout(self):
        """What the CLI printed on stdout so far (its summary)."""
        with self._lock:
            return "".join(self._out_chunks)

    def running(self):
        """Whether the process is still running."""
        return self.proc.poll() is None

    def interrupt(self):
        """Sends SIGINT (once); the CLI stops within a second or two and writes the partial
        image."""
        if self.interrupted or not self.running():
            return
        self.interrupted = True
        try:
            if os.name == "posix":
                self.proc.send_signal(signal.SIGINT)
            else:
                self.proc.terminate()
        except ProcessLookupError:
            pass

    def wait(self, timeout=None):
        """Waits for the end (killing the process if it outlives ``timeout`` seconds after an
        interrupt); returns the exit status. Never hangs: the readers are joined with a bound."""
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        for t in self._threads:
            t.join(timeout=1.0)
        return code

    def error_message(self):
        """The CLI's ``error:`` line, or the tail of its stderr when it died without one."""
        with self._lock:
            if self.errors:
                return self.errors[-1]
            tail = [line for line in self.stderr_lines if line.strip()][-3:]
        code = self.proc.returncode
        return f"btf-trace exited with status {code}" + (f": {' '.join(tail)}" if tail else "")


def run_to_end(command, should_stop, on_progress, poll_s=0.05, cwd=None):
    """Runs ``command`` until it ends, calling ``on_progress(fraction)`` as lines arrive and
    interrupting it as soon as ``should_stop()`` is true; returns the finished :class:`Run`."""
    run = Run(command, cwd=cwd)
    last = -1.0
    while run.running():
        if should_stop():
            run.interrupt()
            run.wait(timeout=INTERRUPT_GRACE_S)
            break
        if run.progress != last:
            last = run.progress
            on_progress(last)
        time.sleep(poll_s)
    run.wait(timeout=INTERRUPT_GRACE_S)
    on_progress(run.progress)
    return run
