#!/usr/bin/env python3
"""Where every instruction (callgrind) or every sample of time (perf, cpu-clock) of an evaluation
goes, by phase of the per-target work, although the generated code inlines everything.

The release code is one inlined loop per group of targets, so a profile by function says only
"run_group". This script instead resolves every instruction address to its whole inline stack
(`addr2line -i` on a build with line tables) and assigns it to the innermost frame that names a
phase: the kernel's radial function is "kernel values" wherever it was inlined, the generated
assembly loop is "moment accumulation", and so on (the table `RULES` below). Instructions of the
vector primitives (`simd/`) count for the phase that called them.

    CARGO_PROFILE_RELEASE_DEBUG=line-tables-only CARGO_TARGET_DIR=target-prof \
        cargo build --release -p ksph-studies --example pipeline
    python3 benches/phases.py callgrind target-prof/release/examples/pipeline 2 65536 2 1.3 gaussian --reps 1
    python3 benches/phases.py perf target-prof/release/examples/pipeline 2 65536 2 1.3 gaussian --reps 5

`callgrind` counts instructions (deterministic, one thread: run it with RAYON_NUM_THREADS=1, which
this script sets); `perf` samples the cpu-clock (time; the VM here has no hardware counters, so
time stands in for cycles, and a noisy neighbour slows every phase alike). Prints a Markdown
table of phases with their share; `--by-function` also lists the innermost named frames, to
check the rules.
"""
import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile

# Frames that never name a phase: the vector primitives and the standard library, whose
# instructions count for the frame that called them.
SKIP = re.compile(r"/src/simd/|^/rustc/|/library/(core|alloc|std)/|/\.cargo/registry/")

# (phase, file pattern, function pattern (generic arguments removed), full-name pattern or None,
# line range key or None): the innermost frame outside SKIP decides, by the first rule it matches.
RULES = [
    ("kernel values", r"/src/kernel/", r"", None, None),
    ("offsets x_j − x, scaled", r"eval/pipeline\.rs", r"load$", None, None),
    ("support test and compaction (every candidate lane)", r"eval/pipeline\.rs", r"gather$", None, None),
    ("gather (candidate buffers of a group)", r"eval/pipeline\.rs|search/cells\.rs", r"fill$|runs$", None, None),
    ("recording the lanes for the pass after the solve", r"solve/post\.rs", r"Recorder|Seen|load$|field$|new$|finish$|start$", None, None),
    ("amplification Λ̂: weight rows at the neighbours", r"/(out|generated)[^ ]*\.rs$|solve/generated", r"weights$", r"Seen", None),
    ("refinement weights", r"/(out|generated)[^ ]*\.rs$|solve/generated", r"weights$", None, None),
    ("amplification Λ̂: rows of Â⁻¹W", r"solve/post\.rs", r"amplification_rows$", None, None),
    ("error estimate and fit ratio", r"solve/post\.rs", r"", None, None),
    ("explicit inverse and rcond", r"solve/fast\.rs", r"inverse_columns$|norm1$", None, None),
    ("explicit inverse and rcond", r"solve/fast\.rs", r"factor$", None, "inverse"),
    ("moment accumulation (generated)", r"/(out|generated)[^ ]*\.rs$|solve/generated", r"assemble|accumulate", None, None),
    ("LU factorisation", r"/(out|generated)[^ ]*\.rs$|solve/generated|solve/lu\.rs", r"factor|lu$", None, None),
    ("LU factorisation", r"solve/fast\.rs", r"factor$", None, None),
    ("triangular solves", r"/(out|generated)[^ ]*\.rs$|solve/generated|solve/lu\.rs", r"solve", None, None),
    ("write-back (rescale, finite check, output)", r"solve/conditioning\.rs|solve/spec\.rs|status\.rs", r"", None, None),
    ("write-back (rescale, finite check, output)", r"eval/pipeline\.rs", r"write$|new$", None, None),
    ("per-target control (finish, run_group)", r"solve/fast\.rs|eval/pipeline\.rs", r"finish$|run_group$|as_rows$|degrees$", None, None),
    ("cell list and target grouping", r"search/cells\.rs|eval/pipeline\.rs", r"", None, None),
    ("particle set and validation", r"search/particles\.rs|eval/inputs\.rs|error\.rs", r"", None, None),
    ("approximator and results", r"eval/", r"", None, None),
    ("study program (points, field, errors)", r"studies/|audit/", r"", None, None),
]


# Not part of the evaluation a user asks for: the study's own points, field and error norms.
NOT_EVALUATION = {"study program (points, field, errors)"}


LINES = False


def base_name(func):
    """The function's name without generic arguments (`f<A, B<C>>::g` → `f::g`)."""
    out, depth = [], 0
    for ch in func:
        if ch == "<":
            depth += 1
        elif ch == ">" and depth:
            depth -= 1
        elif depth == 0:
            out.append(ch)
    return "".join(out)


# Call sites in the per-target control code: an instruction whose innermost named frame is such
# a line (code the optimiser moved or merged out of the inlined callee keeps only the caller's
# location) belongs to the phase of the call.
CALL_SITES = [
    ("pipeline.rs", r"inside\.gather::<", "support test and compaction (every candidate lane)"),
    ("pipeline.rs", r"cand\.fill\(|sorted\.runs\(", "gather (candidate buffers of a group)"),
    ("pipeline.rs", r"Recorder::new::<|recorder\.finish\(", "recording the lanes for the pass after the solve"),
    ("pipeline.rs", r"P::assemble_", "moment accumulation (generated)"),
    ("pipeline.rs", r"out\.write\(", "write-back (rescale, finite check, output)"),
    ("fast.rs", r"P::weights::<I, R>", "amplification Λ̂: weight rows at the neighbours"),
    ("fast.rs", r"P::weights::<I, S>", "refinement weights"),
    ("fast.rs", r"post::amplification_rows::<", "amplification Λ̂: rows of Â⁻¹W"),
    ("fast.rs", r"post::lower_solve\(|post::fit::<", "error estimate and fit ratio"),
    ("fast.rs", r"= match factor::<", "LU factorisation"),
    ("fast.rs", r"P::lu_solve\(", "triangular solves"),
    ("fast.rs", r"rescale\(", "write-back (rescale, finite check, output)"),
]


def call_sites(repo):
    """(file name, line) → phase for the lines of CALL_SITES in this checkout's sources."""
    out = {}
    for name, pat, phase in CALL_SITES:
        path = {"pipeline.rs": "src/eval/pipeline.rs", "fast.rs": "src/solve/fast.rs"}[name]
        lines = open(os.path.join(repo, path)).read().splitlines()
        for i, l in enumerate(lines, 1):
            if not re.search(pat, l):
                continue
            # The whole call, to the line that closes its parentheses.
            depth, j = 0, i
            while j <= len(lines):
                depth += lines[j - 1].count("(") - lines[j - 1].count(")")
                out[(name, j)] = phase
                if depth <= 0:
                    break
                j += 1
    return out


SITES = {}


def compile_rules():
    return [(p, re.compile(fi), re.compile(fu), re.compile(full) if full else None, key)
            for p, fi, fu, full, key in RULES]


def classify(stack, rules, ranges):
    """stack: [(function, file, line)] innermost first → (phase, deciding frame)."""
    for func, file, line in stack:
        if SKIP.search(file) or file.startswith("??"):
            continue
        name = base_name(func)
        site = SITES.get((os.path.basename(file), line))
        if site:
            return site, f"{name} ({os.path.basename(file)}:{line}, call site)" if LINES else f"{name} (call site)"
        for phase, fi, fu, full, key in rules:
            if not fi.search(file) or not fu.search(name):
                continue
            if full is not None and not full.search(func):
                continue
            if key is not None:
                lo, hi = ranges.get(key, (0, -1))
                if not lo <= line <= hi:
                    continue
            return phase, f"{name} ({os.path.basename(file)}:{line})" if LINES else f"{name} ({os.path.basename(file)})"
        return "other", f"{name} ({os.path.basename(file)}:{line})" if LINES else f"{name} ({os.path.basename(file)})"
    func = stack[0][0] if stack else "?"
    return "library code (std, allocator)", base_name(func)


def source_ranges(repo):
    """Line ranges of the special cases: the inverse in `factor` (found by text, so the rules
    follow the source)."""
    out = {}
    text = open(os.path.join(repo, "src/solve/fast.rs")).read().splitlines()
    start = next((i for i, l in enumerate(text, 1) if "Column c of the inverse" in l), None)
    if start:
        end = next(i for i, l in enumerate(text[start:], start + 1) if "rcond_min" in l)
        out["inverse"] = (start, end)
    return out


def resolve(binary, addrs):
    """addr → inline stack [(function, file, line)], innermost first (addr2line -i -f -C -a)."""
    proc = subprocess.run(
        ["addr2line", "-i", "-f", "-C", "-a", "-e", binary],
        input="\n".join(f"{a:#x}" for a in sorted(addrs)) + "\n",
        capture_output=True, text=True, check=True,
    )
    stacks, cur = {}, None
    lines = proc.stdout.splitlines()
    i = 0
    while i < len(lines):
        if re.fullmatch(r"0x[0-9a-f]+", lines[i]):
            cur = int(lines[i], 16)
            stacks[cur] = []
            i += 1
            continue
        func, loc = lines[i], lines[i + 1] if i + 1 < len(lines) else "??:0"
        file, _, line = loc.rpartition(":")
        line = re.match(r"\d*", line).group(0)
        stacks[cur].append((func, file, int(line) if line else 0))
        i += 2
    return stacks


# The allocator's entry points in the binary (they call malloc and free, never back).
ALLOC = re.compile(r"__rust_(alloc|dealloc|realloc|alloc_zeroed)|__rdl_|__rg_|raw_vec.*(finish_grow|do_reserve_and_handle|grow_one)")

# Functions of libc and libm that call nothing back: their cost belongs to their caller's phase.
LEAF = re.compile(r"malloc|free|realloc|calloc|mem(cpy|move|set|cmp)|^(exp|log|pow|sin|cos|floor|ceil|sqrt)|_int_|__ieee754|__(exp|log)")


def symbols(binary):
    """Mangled symbol name → address in the object (nm), for perf's `sym+off`."""
    out = subprocess.run(["nm", "--defined-only", binary], capture_output=True, text=True, check=True).stdout
    table = {}
    for l in out.splitlines():
        parts = l.split()
        if len(parts) == 3 and parts[1] in "tTwW":
            table[parts[2]] = int(parts[0], 16)
    return table


def callgrind(cmd):
    """Instructions per object address of the binary, the grand total, and the unit."""
    fd, out = tempfile.mkstemp(prefix="callgrind.", dir="/tmp")
    os.close(fd)
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    subprocess.run(["valgrind", "--tool=callgrind", "--dump-instr=yes", "--compress-pos=no",
                    "--compress-strings=no", f"--callgrind-out-file={out}", *cmd],
                   env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    binary = os.path.realpath(cmd[0])
    costs = collections.Counter()
    npos, obj, fn, cob, cfn, call, total = 1, None, None, None, None, False, 0
    first = {}  # function name → lowest address seen in it (for the load base)
    with open(out) as f:
        for l in f:
            if l.startswith("positions:"):
                npos = len(l.split()) - 1
            elif l.startswith("ob="):
                obj = os.path.realpath(l[3:].strip())
            elif l.startswith("fn="):
                fn, cob = l[3:].strip(), None
            elif l.startswith("cob="):
                cob = os.path.realpath(l[4:].strip())
            elif l.startswith("cfn="):
                cfn = l[4:].strip()
            elif l.startswith("calls="):
                call = True  # the next cost line is the call's inclusive cost
            elif l.startswith(("summary:", "totals:")):
                total = int(l.split()[1])
            elif l.startswith("0x"):
                parts = l.split()
                if len(parts) <= npos:
                    continue
                a, c = int(parts[0], 16), int(parts[npos])
                wrapper = obj == binary and ALLOC.search(fn or "")
                if call:
                    call = False
                    # A call into the allocator or a leaf of libc or libm (memcpy, exp) counts
                    # for the calling instruction, so for the phase that called it; the
                    # allocator's own instructions and calls are inside that cost already.
                    callee_out = cob not in (None, binary)
                    if obj == binary and not wrapper and (
                            (callee_out and LEAF.search(cfn or "")) or (not callee_out and ALLOC.search(cfn or ""))):
                        costs[a] += c
                    cob = None
                    continue
                if wrapper:
                    continue
                if obj == binary:
                    costs[a] += c
                    if fn and a < first.get(fn, 1 << 64):
                        first[fn] = a
    # Outside the binary: what its calls did not already count (the loader, thread start-up).
    outside = collections.Counter({"libc, libm, loader (not called from a phase)": total - sum(costs.values())})
    os.unlink(out)
    # A position-independent binary runs at a base valgrind chose: find it from the symbols.
    syms = symbols(binary)
    demangled = {}
    names = list(syms)
    dem = subprocess.run(["c++filt"], input="\n".join(names), capture_output=True, text=True).stdout.split("\n")
    for m, d in zip(names, dem):
        demangled.setdefault(d, syms[m])
    bases = collections.Counter(a - demangled[f] for f, a in first.items() if f in demangled)
    base = bases.most_common(1)[0][0] if bases else 0
    return collections.Counter({a - base: c for a, c in costs.items()}), outside, "instructions"


def perf(cmd):
    """cpu-clock samples per object address of the binary, all samples, and the unit."""
    fd, data = tempfile.mkstemp(prefix="perf.", dir="/tmp")
    os.close(fd)
    env = dict(os.environ, RAYON_NUM_THREADS="1")
    subprocess.run(["perf", "record", "-q", "-e", "cpu-clock", "-F", "10000", "-o", data, "--", *cmd],
                   env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    script = subprocess.run(["perf", "script", "-i", data, "--no-demangle", "-F", "ip,sym,symoff,dso"],
                            capture_output=True, text=True, check=True).stdout
    os.unlink(data)
    binary = os.path.realpath(cmd[0])
    syms = symbols(binary)
    costs, outside = collections.Counter(), collections.Counter()
    for l in script.splitlines():
        m = re.match(r"\s*[0-9a-f]+\s+(\S+)\+0x([0-9a-f]+)\s+\((.*)\)", l)
        if m and os.path.realpath(m.group(3)) == binary and m.group(1) in syms:
            costs[syms[m.group(1)] + int(m.group(2), 16)] += 1
        else:
            dso = re.search(r"\(([^()]*)\)\s*$", l)
            outside[os.path.basename(dso.group(1)) if dso else "?"] += 1
    return costs, outside, "samples"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("tool", choices=["callgrind", "perf"])
    ap.add_argument("--by-function", action="store_true")
    ap.add_argument("--lines", action="store_true", help="with --by-function: the deciding frame's source line too")
    ap.add_argument("cmd", nargs=argparse.REMAINDER)
    a = ap.parse_args()
    global LINES
    LINES = a.lines
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    costs, outside, unit = callgrind(a.cmd) if a.tool == "callgrind" else perf(a.cmd)
    stacks = resolve(os.path.realpath(a.cmd[0]), costs.keys())
    rules = compile_rules()
    ranges = source_ranges(repo)
    SITES.update(call_sites(repo))
    by_phase = collections.Counter()
    by_func = collections.Counter()
    for addr, c in costs.items():
        phase, func = classify(stacks.get(addr, []), rules, ranges)
        by_phase[phase] += c
        by_func[(phase, func)] += c
    for obj, c in outside.items():
        # The study's test function calls libm's exp; the allocator and memcpy live in libc.
        by_phase[f"outside the binary: {obj}"] += c
    grand = sum(by_phase.values())
    study = sum(c for p, c in by_phase.items() if p in NOT_EVALUATION or "libm" in p)
    print(f"| phase | {unit} | share of the run | share of the evaluation |")
    print("|---|---|---|---|")
    for phase, c in by_phase.most_common():
        own = "" if phase in NOT_EVALUATION or "libm" in phase else f"{100 * c / (grand - study):.1f} %"
        print(f"| {phase} | {c:.4g} | {100 * c / grand:.1f} % | {own} |")
    print(f"| **total** | {grand:.4g} | 100 % | |")
    if a.by_function:
        print()
        for (phase, func), c in by_func.most_common(60):
            print(f"{100 * c / grand:6.2f} %  {phase:45.45s}  {func[:110]}")


if __name__ == "__main__":
    sys.exit(main())
