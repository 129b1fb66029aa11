#!/usr/bin/env python3
"""Builds the Blender extension zip from ``blender/btf_trace/`` (no Blender needed).

    python3 blender/build_extension.py            # -> blender/dist/btf_trace-0.1.0.zip
    python3 blender/build_extension.py -o DIR

Install it with ``blender --command extension install-file -r user_default -e ZIP`` (Blender 4.2+),
or in Blender: Edit > Preferences > Get Extensions > Install from Disk. The zip holds the package
files at its root, as ``blender --command extension build`` makes them."""

import argparse
import os
import re
import sys
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE = os.path.join(HERE, "btf_trace")


def manifest_version():
    with open(os.path.join(PACKAGE, "blender_manifest.toml"), encoding="utf-8") as f:
        m = re.search(r'^version\s*=\s*"([^"]+)"', f.read(), re.M)
    if not m:
        sys.exit("error: blender/btf_trace/blender_manifest.toml has no version line")
    return m.group(1)


def build(out_dir):
    """Writes the zip (atomically); returns its path."""
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"btf_trace-{manifest_version()}.zip")
    tmp = path + ".tmp"
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        for root, dirs, files in os.walk(PACKAGE):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__" and not d.startswith("."))
            for name in sorted(files):
                if name.endswith((".pyc", ".pyo")) or name.startswith("."):
                    continue
                full = os.path.join(root, name)
                z.write(full, os.path.relpath(full, PACKAGE))
    os.replace(tmp, path)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output-dir", default=os.path.join(HERE, "dist"))
    args = ap.parse_args()
    print(build(args.output_dir))


if __name__ == "__main__":
    main()
