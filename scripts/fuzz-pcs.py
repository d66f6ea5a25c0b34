#!/usr/bin/env python3
"""Which code a fuzz target's corpus covers, by crate and source file; and with --base, which
code it covers beyond another corpus (what a run found, named).

libFuzzer's merge writes, per input, the indices into the binary's PC table of the PCs that
input covered first (the `COV` lines of -merge_control_file); their union is the corpus's
coverage. The table itself (`__sancov_pcs`, one 16-byte entry per instrumented block) holds
its PCs as dynamic relocations in a PIE, so they are read from `readelf -r`. llvm-symbolizer
then names each PC's source file, inlined code counting for the crate it came from.

    scripts/fuzz-pcs.py TARGET DIR... [--base DIR...] [--list] [--missed CRATE]

TARGET's instrumented binary is the one scripts/fuzz.sh last built. Without --base: covered
of all PCs, by crate. With --base (e.g. the committed fuzz/corpus/TARGET, against it plus the
run's fuzz/target/corpus-new/TARGET): the PCs the DIRs cover and the base does not, by crate
and file; --list prints each with its function and line. --missed CRATE lists the PCs of
one crate that the DIRs do not reach. Needs readelf (binutils) and
llvm-symbolizer. The inputs are copied to a temporary directory first, so a fuzzer may go on
growing DIR meanwhile; nothing is written anywhere else.
"""
import argparse
import collections
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
REGISTRY = re.compile(r"/registry/src/[^/]+/([^/]+?)-\d+\.\d+[^/]*/(.*)")
# A build script's output (mavlink's dialect is generated into one), and std's own dependencies.
GENERATED = re.compile(r"/build/([^/]+?)-[0-9a-f]{16}/out/(.*)")
STD_DEPS = re.compile(r"^/rust/deps/([^/]+?)-\d+\.\d+[^/]*/(.*)")


def pc_table(binary):
    """The PCs of the binary's `__sancov_pcs` table, in table order (None for an entry
    without a relocation: one in 19147 in frame_signed, counted as "unknown")."""
    head = subprocess.run(["readelf", "-SW", binary], capture_output=True, text=True,
                          check=True).stdout
    m = re.search(r"__sancov_pcs\s+\S+\s+([0-9a-f]+)\s+[0-9a-f]+\s+([0-9a-f]+)", head)
    if not m:
        sys.exit(f"fuzz-pcs: {binary} has no __sancov_pcs section (not a libFuzzer build?)")
    start, size = int(m.group(1), 16), int(m.group(2), 16)
    pcs = [None] * (size // 16)
    rel = subprocess.run(["readelf", "-rW", binary], capture_output=True, text=True,
                         check=True).stdout
    for line in rel.splitlines():
        f = line.split()
        if len(f) == 4 and f[2] == "R_X86_64_RELATIVE":
            off = int(f[0], 16)
            if start <= off < start + size and (off - start) % 16 == 0:
                pcs[(off - start) // 16] = int(f[3], 16)
    missing = sum(pc is None for pc in pcs)
    if missing > len(pcs) // 100:
        sys.exit(f"fuzz-pcs: {binary}: {missing} of {len(pcs)} PC-table entries have no "
                 "relocation (not an x86-64 PIE?)")
    return pcs


def covered(binary, dirs, work):
    """The PC-table indices the inputs in `dirs` cover, from a libFuzzer merge over a copy of
    them (a fuzzer still running replaces and deletes files in its corpus, and a merge whose
    file vanished restarts its inner process for ever)."""
    ctl = os.path.join(work, "control")
    out = os.path.join(work, "out")
    os.makedirs(out)
    snapshot = []
    for k, d in enumerate(dirs):
        copy = os.path.join(work, f"in{k}")
        os.makedirs(copy)
        for name in os.listdir(d):
            try:
                shutil.copyfile(os.path.join(d, name), os.path.join(copy, name))
            except FileNotFoundError:
                pass
        snapshot.append(copy)
    run = subprocess.run(
        ["nice", "-n", "19", binary, "-merge=1", f"-merge_control_file={ctl}",
         "-rss_limit_mb=2048", "-max_len=65536", "-timeout=10", out, *snapshot],
        capture_output=True, text=True)
    if run.returncode != 0 or not os.path.exists(ctl):
        sys.exit(f"fuzz-pcs: the merge over {' '.join(dirs)} failed:\n{run.stderr[-2000:]}")
    seen = set()
    for line in open(ctl):
        if line.startswith("COV "):
            seen.update(int(i) for i in line.split()[2:])
    return seen


def symbolize(binary, pcs):
    """(function, file, line) of each PC (None: unknown)."""
    query = "".join(f"{pc or 0:#x}\n" for pc in pcs)
    out = subprocess.run(["llvm-symbolizer", f"--obj={binary}", "--inlining=false"],
                         input=query, capture_output=True, text=True, check=True).stdout
    result = []
    for block in out.strip("\n").split("\n\n"):
        func, loc = (block.split("\n") + ["??", "??"])[:2]
        parts = loc.rsplit(":", 2)
        result.append((func, parts[0], parts[1] if len(parts) == 3 else "?"))
    result = [r if pc else ("??", "unknown", "?") for pc, r in zip(pcs, result)]
    if len(result) != len(pcs):
        sys.exit("fuzz-pcs: llvm-symbolizer answered a different number of PCs")
    return result


def where(file):
    """The crate (or `leeway`, `leeway-sitl`, `std`) a source file belongs to, and its path
    inside it."""
    m = REGISTRY.search(file)
    if m:
        return m.group(1), m.group(2)
    m = GENERATED.search(file)
    if m:
        return f"{m.group(1)} (generated)", m.group(2)
    m = STD_DEPS.search(file)
    if m:
        return "std", f"{m.group(1)}/{m.group(2)}"
    if file.startswith("/rustc/"):
        return "std", file.split("/library/", 1)[-1]
    if file.startswith(ROOT + "/"):
        rel = file[len(ROOT) + 1:]
        if rel.startswith("sitl/"):
            return "leeway-sitl", rel[len("sitl/"):]
        if rel.startswith("fuzz/"):
            return "fuzz target", rel
        return "leeway", rel
    if file == "unknown":
        return "unknown", file
    return "other", file


def main():
    # Piped into `head`, stop quietly as other command-line tools do.
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("target")
    ap.add_argument("dirs", nargs="+", metavar="DIR")
    ap.add_argument("--base", nargs="+", metavar="DIR", help="report only what DIRs add to these")
    ap.add_argument("--list", action="store_true", help="print each new PC's function and line")
    ap.add_argument("--missed", metavar="CRATE",
                    help="print the PCs of CRATE (e.g. leeway) that the DIRs do not cover")
    a = ap.parse_args()

    binary = os.path.join(ROOT, "fuzz/target/x86_64-unknown-linux-gnu/release", a.target)
    if not os.path.exists(binary):
        sys.exit(f"fuzz-pcs: no instrumented binary {binary}: run scripts/fuzz.sh 1 {a.target}")
    for d in a.dirs + (a.base or []):
        if not os.path.isdir(d):
            sys.exit(f"fuzz-pcs: {d} is not a directory")
    table = pc_table(binary)
    with tempfile.TemporaryDirectory() as work:
        now = covered(binary, a.dirs, os.path.join(work, "dirs"))
        base = covered(binary, a.base, os.path.join(work, "base")) if a.base else None

    # One symbolization of the whole table serves every report (function, file, line).
    syms = symbolize(binary, table)
    places = [where(f) for _, f, _ in syms]
    total = collections.Counter(c for c, _ in places)
    cov = collections.Counter(places[i][0] for i in now)
    if a.missed:
        missed = [i for i, (c, _) in enumerate(places) if c == a.missed and i not in now]
        print(f"{a.target}: {len(missed)} PCs of {a.missed} not covered by {' '.join(a.dirs)}")
        for i in missed:
            func, _, line = syms[i]
            print(f"{table[i] or 0:#x}  {func}  ({places[i][1]}:{line})")
        return
    if base is None:
        print(f"{a.target}: {len(now)} of {len(table)} PCs covered by {' '.join(a.dirs)}")
        print(f"  {'covered':>8} {'of':>7}  crate")
        for crate, n in total.most_common():
            print(f"  {cov[crate]:8d} {n:7d}  {crate}")
        return

    new = sorted(now - base)
    gone = len(base - now)
    print(f"{a.target}: {' '.join(a.dirs)} cover {len(now)} PCs, {' '.join(a.base)} {len(base)}: "
          f"{len(new)} new, {gone} only in the base")
    by_crate = collections.Counter(places[i][0] for i in new)
    by_file = collections.Counter(places[i] for i in new)
    for crate, n in by_crate.most_common():
        print(f"  {n:5d} new  {crate} (covered {cov[crate]} of {total[crate]})")
        for (c, rel), m in by_file.most_common():
            if c == crate:
                print(f"         {m:5d}  {rel}")
    if a.list:
        for i in new:
            func, _, line = syms[i]
            print(f"{table[i] or 0:#x}  {places[i][0]}: {func}  ({places[i][1]}:{line})")


if __name__ == "__main__":
    main()
