"""Where a biaxial test's CPU time goes in the machine code: numba's compiled functions under
``perf`` (sampling), shares per function and per hot loop.

numba's JIT code has no symbols for ``perf``; this script compiles the test loop in a fresh
numba cache (so that the LLVM modules are at hand), writes ``/tmp/perf-PID.map`` (perf's map
of JIT symbols) and a dump of the code, then runs ``--steps`` steps of the biaxial test of
``--sample`` (one thread).  Run it under ``perf record``, then ``--report`` prints the share
of each compiled function and, for the functions named by ``--annotate``, the share of each
hot instruction range (a loop) with its address range (``objdump`` of the dump; the loops
are recognised by reading that listing).  This virtual machine has no hardware counters:
``perf``'s cpu-clock sampling is what it allows.

    NUMBA_NUM_THREADS=1 perf record -F 2000 -o /tmp/perf.data .venv/bin/python \\
        bench/dem_perf.py --sample hc40s1.h5 --steps 300000 --dump /tmp/dem_perf
    .venv/bin/python bench/dem_perf.py --report /tmp/perf.data --dump /tmp/dem_perf \\
        --annotate pair_forces_flat
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import os
import re
import subprocess
import sys
import tempfile
import time


def _functions(dispatcher):
    """(address, name) of every function defined in the compiled modules of ``dispatcher``."""
    out = []
    for cres in dispatcher.overloads.values():
        lib = cres.library
        for f in lib._final_module.functions:
            if not f.is_declaration:
                addr = lib.get_pointer_to_function(f.name)
                if addr:
                    out.append((addr, f.name))
    return sorted(out)


def _executable_ranges():
    ranges = []
    with open("/proc/self/maps") as fh:
        for line in fh:
            span, perms = line.split()[:2]
            if "x" in perms:
                lo, hi = (int(x, 16) for x in span.split("-"))
                ranges.append((lo, hi))
    return ranges


def run(a):
    os.environ["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="dem_perf_")
    from sizeeffect.dem import biaxial
    sim, sample, _ = biaxial.load_sample(a.sample)
    sim.threads = 1
    test = biaxial.BiaxialTest.start(sim, biaxial.BiaxialParams(inertial_number=5e-5), sample)
    test.run(max_steps=200)                      # compiles
    funcs = _functions(biaxial._test_rows)
    ranges = _executable_ranges()
    os.makedirs(a.dump, exist_ok=True)
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as pmap, \
            open(os.path.join(a.dump, "code.idx"), "w") as idx, \
            open(os.path.join(a.dump, "code.bin"), "wb") as code:
        offset = 0
        for k, (addr, name) in enumerate(funcs):
            size = funcs[k + 1][0] - addr if k + 1 < len(funcs) else 1 << 16
            size = min(size, 1 << 20)
            size = next((min(size, hi - addr) for lo, hi in ranges if lo <= addr < hi), 0)
            pmap.write(f"{addr:x} {size:x} {name}\n")
            code.write(ctypes.string_at(addr, size))
            idx.write(f"{addr:x} {offset} {size} {name}\n")
            offset += size
    n = sim.state.n
    t0 = time.process_time()
    test.run(max_steps=a.steps)
    ns = (time.process_time() - t0) / a.steps / n * 1e9
    print(f"n_grains: {n}")
    print(f"ns_per_particle_step: {ns:.2f}")
    print(f"load_average: {os.getloadavg()[0]:.2f}")


def report(a):
    idx = []
    with open(os.path.join(a.dump, "code.idx")) as fh:
        for line in fh:
            addr, off, size, name = line.split(maxsplit=3)
            idx.append((int(addr, 16), int(off), int(size), name.strip()))
    script = subprocess.run(["perf", "script", "-i", a.report, "-F", "ip"], check=True,
                            capture_output=True, text=True).stdout
    ips = collections.Counter(int(x, 16) for x in script.split())
    per_func = collections.Counter()
    for ip, c in ips.items():
        for addr, _, size, name in idx:
            if addr <= ip < addr + size:
                per_func[name] += c
                break
    total = sum(per_func.values())
    print(f"samples_in_compiled_code: {total} of {sum(ips.values())}")
    for name, c in per_func.most_common(12):
        print(f"{100 * c / total:5.1f} %  {_demangle(name)}")
    code = open(os.path.join(a.dump, "code.bin"), "rb").read()
    for want in a.annotate:
        for addr, off, size, name in idx:
            if want in name:
                _annotate(addr, code[off:off + size], ips, per_func[name], total, name)
                break


def _demangle(name: str) -> str:
    """``module.function`` from numba's mangled name (enough to tell the kernels apart)."""
    m = re.match(r"_ZN((?:\d+[A-Za-z_]\w*?)+?)B\d", name)
    if not m:
        return name[:60]
    parts, s = [], m.group(1)
    while s:
        k = re.match(r"(\d+)", s)
        if not k:
            break
        n = int(k.group(1))
        s = s[len(k.group(1)):]
        parts.append(s[:n])
        s = s[n:]
    return ".".join(parts)


def _annotate(addr, blob, ips, fsamples, total, name):
    """Hot instruction ranges of one function: runs of sampled instructions closer than 16
    instructions to each other, with their share of the compiled code's samples."""
    with tempfile.NamedTemporaryFile(suffix=".bin") as tmp:
        tmp.write(blob)
        tmp.flush()
        lst = subprocess.run(["objdump", "-D", "-b", "binary", "-mi386:x86-64",
                              f"--adjust-vma={addr:#x}", tmp.name], check=True,
                             capture_output=True, text=True).stdout
    rows = []
    for line in lst.splitlines():
        head = line.split(":", 1)[0].strip()
        try:
            rows.append((int(head, 16), line))
        except ValueError:
            continue
    print(f"\n{_demangle(name)}: {100 * fsamples / total:.1f} % of the compiled code")
    groups = []
    for k, (ip, _) in enumerate(rows):
        c = ips.get(ip, 0)
        if c == 0:
            continue
        if groups and k - groups[-1][1] < 16:
            groups[-1][1] = k
            groups[-1][2] += c
        else:
            groups.append([k, k, c])
    for first, last, c in sorted(groups, key=lambda g: -g[2])[:6]:
        print(f"{100 * c / total:5.1f} %  {rows[first][0]:#x}-{rows[last][0]:#x} "
              f"({last - first + 1} instructions)")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sample", help="a prepared sample (dem prepare)")
    ap.add_argument("--steps", type=int, default=300_000)
    ap.add_argument("--dump", default="/tmp/dem_perf", help="folder of the code dump")
    ap.add_argument("--report", help="perf.data of a run: print the shares")
    ap.add_argument("--annotate", nargs="*", default=["pair_forces_flat"],
                    help="functions (part of the name) whose hot loops to list")
    a = ap.parse_args(argv)
    if a.report:
        report(a)
    elif a.sample:
        run(a)
    else:
        sys.exit("dem_perf: give --sample (run under perf record) or --report perf.data")


if __name__ == "__main__":
    main()
