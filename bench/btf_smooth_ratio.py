#!/usr/bin/env python3
"""The demo's BTF cost against `--smooth` at equal samples (issue 11's render target, ≤ 1.3×).

    python3 bench/btf_smooth_ratio.py [--bin target/release/btf-trace] [--btf-dir DIR]
                                      [--components 16] [--spp 16] [--rounds 3] [--base BIN]

Compresses the demo's two datasets at K components into --btf-dir (once; kept for later runs),
then renders the demo in both modes, `.btf` files and `--smooth`, **at the same time, one thread
each**, so that the two renders of a round share whatever else the machine is doing: on a shared,
noisy VM the ratio of a pair is steadier than either time. With --sequential they run one after
the other instead (btf first in odd rounds, smooth first in even ones): on a VM whose two cores
slow each other down unevenly (seen on a Zen 5 guest, where pairs spread by ±20 % and sequential
runs by ±3 %) that is the steadier of the two. CPU time (user + system) of each
render comes from `wait4`, per child. Prints per round both CPU times and their ratio, then the
median ratio, rays per sample of both modes (equal rays per sample mean the ratio is material
cost, not path length) and the BTF time per evaluation the renderer reports (sampled wall time of
the evaluation call, so it includes a share of the clock reads).

With --base BIN the same is done for a second binary in the same rounds (base's pair right after
the main pair), and the ratio new/base of the `.btf` CPU times is printed per round: the paired
comparison of two builds. Not part of CI.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = os.path.join(ROOT, "assets", "demo", "demo.gltf")
DATASETS = (("fabric", "fabric"), ("curtain", "corduroy"))


def load():
    return os.getloadavg()[0]


def run_pair(bin_path, btf_args, spp, out_dir, tag, sequential=False, smooth_first=False):
    """Runs the `.btf` and `--smooth` renders, together or one after the other (in the order
    `smooth_first` says); returns {mode: (cpu_s, log)}."""
    common = ["--spp", str(spp), "--threads", "1", "--progress", "none"]
    modes = {
        "btf": btf_args,
        "smooth": ["--smooth"],
    }
    if sequential:
        order = ["smooth", "btf"] if smooth_first else ["btf", "smooth"]
        result = {}
        for mode in order:
            result.update(run_pair_of(bin_path, {mode: modes[mode]}, common, out_dir, tag))
        return result
    return run_pair_of(bin_path, modes, common, out_dir, tag)


def run_pair_of(bin_path, modes, common, out_dir, tag):
    """Starts the renders of `modes` together; returns {mode: (cpu_s, log)}."""
    procs = {}
    for mode, extra in modes.items():
        log = open(os.path.join(out_dir, f"{tag}-{mode}.log"), "w+")
        out = os.path.join(out_dir, f"{tag}-{mode}.exr")
        p = subprocess.Popen([bin_path, SCENE, "-o", out] + common + extra,
                             stdout=log, stderr=subprocess.STDOUT)
        procs[p.pid] = (mode, log, p)
    result = {}
    while procs:
        pid, status, ru = os.wait4(-1, 0)
        if pid not in procs:
            continue
        mode, log, p = procs.pop(pid)
        log.seek(0)
        text = log.read()
        log.close()
        code = os.waitstatus_to_exitcode(status)
        if code != 0:
            sys.exit(f"{bin_path} ({mode}) exited {code}:\n{text}")
        result[mode] = (ru.ru_utime + ru.ru_stime, text)
    return result


def rays_per_sample(log):
    m = re.search(r"(\d+)x(\d+) at (\d+) spp in ([0-9.]+) s.*?([0-9.]+) M rays/s", log)
    if not m:
        return float("nan")
    w, h, spp, secs, rate = m.groups()
    return float(rate) * 1e6 * float(secs) / (int(w) * int(h) * int(spp))


def per_eval_ns(log):
    evals, secs = 0, 0.0
    for n, s in re.findall(r"(\d+) evaluations, ([0-9.]+) s in BTF evaluation", log):
        evals += int(n)
        secs += float(s)
    return (secs / evals * 1e9, evals) if evals else (float("nan"), 0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bin", default=os.path.join(
        os.environ.get("CARGO_TARGET_DIR", os.path.join(ROOT, "target")), "release", "btf-trace"))
    ap.add_argument("--base", help="a second binary to compare with, pair by pair")
    ap.add_argument("--btf-dir", default=os.path.join(tempfile.gettempdir(), "btf-trace-ratio"))
    ap.add_argument("--components", type=int, default=16)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sequential", action="store_true",
                    help="one render at a time (the order alternating by round), for machines "
                         "whose two cores slow each other down unevenly")
    a = ap.parse_args()
    os.makedirs(a.btf_dir, exist_ok=True)
    btf_args = []
    for material, dataset in DATASETS:
        f = os.path.join(a.btf_dir, f"{dataset}-k{a.components}.btf")
        if not os.path.exists(f):
            subprocess.run([a.bin, "compress", os.path.join(ROOT, "assets", "btf", dataset),
                            "-o", f, "--components", str(a.components)],
                           check=True, stdout=subprocess.DEVNULL)
        btf_args += ["--btf", f"{material}={f}"]
    binaries = [("new", a.bin)] + ([("base", a.base)] if a.base else [])
    ratios = {name: [] for name, _ in binaries}
    times = {name: {"btf": [], "smooth": []} for name, _ in binaries}
    paired = []
    last = {}
    how = "one after the other" if a.sequential else "at the same time"
    print(f"demo 640x427, {a.spp} spp, K = {a.components}, one thread per render, "
          f"the two modes {how} (CPU s)")
    for r in range(1, a.rounds + 1):
        cpu = {}
        for name, b in binaries:
            before = load()
            res = run_pair(b, btf_args, a.spp, a.btf_dir, name, a.sequential, r % 2 == 0)
            bt, st = res["btf"][0], res["smooth"][0]
            ratios[name].append(bt / st)
            times[name]["btf"].append(bt)
            times[name]["smooth"].append(st)
            cpu[name] = bt
            last[name] = res
            print(f"  round {r} {name:<4} .btf {bt:6.2f}  --smooth {st:6.2f}  "
                  f"ratio {bt / st:.3f}  (load {before:.1f}, {time.strftime('%H:%M:%S')})")
        if a.base:
            paired.append(cpu["new"] / cpu["base"])
    for name, _ in binaries:
        res = last[name]
        ns, evals = per_eval_ns(res["btf"][1])
        print(f"{name}: .btf / --smooth median {statistics.median(ratios[name]):.3f} "
              f"(rounds {', '.join(f'{x:.3f}' for x in ratios[name])}); rays per sample "
              f".btf {rays_per_sample(res['btf'][1]):.2f}, --smooth "
              f"{rays_per_sample(res['smooth'][1]):.2f}; {evals} BTF evaluations, "
              f"{ns:.0f} ns each")
        # Interference only ever slows a render down: the fastest of many runs is the one
        # least disturbed, so the ratio of the fastest times is a second, one-sided estimate.
        fb, fs = min(times[name]["btf"]), min(times[name]["smooth"])
        print(f"{name}: fastest .btf {fb:.2f} s, fastest --smooth {fs:.2f} s, ratio {fb / fs:.3f}")
    if paired:
        print(f".btf CPU new / base per round: {', '.join(f'{x:.3f}' for x in paired)}")


if __name__ == "__main__":
    main()
