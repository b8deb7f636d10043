#!/usr/bin/env python3
"""Worst-case stack depth of a Cortex-M image, from its disassembly.

usage: stack-depth.py <objdump> <image.elf> <stack bytes> <thread entry> <handler>...

Each function's frame is what its prologue pushes (push/stmdb, sub sp); its
callees are its bl and tail-call b targets; an indirect call (blx rN) is
taken to reach any function with a name matching --indirect (the image's
virtual-function implementations). The thread path starts at the entry; each
interrupt handler adds its deepest path plus the 32-byte exception frame, all
of them nested at once (an upper bound). Recursion is reported, not followed.
A heuristic over the final code (libraries included), not a proof.
"""
import argparse
import functools
import re
import subprocess
import sys

parser = argparse.ArgumentParser()
parser.add_argument("objdump")
parser.add_argument("elf")
parser.add_argument("stack_bytes", type=int)
parser.add_argument("entry")
parser.add_argument("handlers", nargs="*")
parser.add_argument("--indirect", default="PortHal|UsartPort|FlashTableStore")
args = parser.parse_args()

text = subprocess.run([args.objdump, "-d", "--no-show-raw-insn", args.elf],
                      capture_output=True, text=True, check=True).stdout
funcs = {}
current = None
for line in text.splitlines():
    m = re.match(r"^[0-9a-f]+ <(.+)>:$", line)
    if m:
        current = m.group(1)
        funcs[current] = {"frame": 0, "calls": set(), "indirect": False, "n": 0}
        continue
    m = re.match(r"^\s+[0-9a-f]+:\s+(\S+)\s*(.*)$", line)
    if current is None or not m:
        continue
    op, operands = m.group(1), m.group(2)
    f = funcs[current]
    f["n"] += 1
    if f["n"] <= 8 and (op.startswith("push") or (op.startswith("stmdb") and "sp!" in operands)):
        count = 0
        for reg in re.search(r"\{(.*)\}", operands).group(1).split(","):
            reg = reg.strip()
            if "-" in reg:
                lo, hi = reg.split("-")
                count += int(hi[1:]) - int(lo[1:]) + 1
            else:
                count += 1
        f["frame"] += 4 * count
    elif f["n"] <= 8 and op.startswith("sub") and re.match(r"sp, (sp, )?#\d+", operands):
        f["frame"] += int(re.search(r"#(\d+)", operands).group(1))
    elif op.startswith("blx") and "<" not in operands:
        f["indirect"] = True
    elif op.startswith("bl") or op in ("b", "b.w", "b.n"):
        t = re.search(r"<([^>+]+)>", operands)
        if t and t.group(1) != current:
            f["calls"].add(t.group(1))

indirect_targets = {n for n in funcs if re.search(args.indirect, n)}
recursion = set()


@functools.lru_cache(maxsize=None)
def depth(name, path=()):
    if name in path:
        recursion.add(name)
        return 0, ()
    f = funcs.get(name)
    if f is None:
        return 0, ()
    callees = set(f["calls"]) | (indirect_targets if f["indirect"] else set())
    best, best_path = 0, ()
    for c in callees:
        d, p = depth(c, path + (name,))
        if d > best:
            best, best_path = d, p
    return f["frame"] + best, (name,) + best_path


thread, thread_path = depth(args.entry)
irq_total = 0
for h in args.handlers:
    irq_total += 32 + depth(h)[0]
worst = thread + irq_total



def demangle(names):
    tool = re.sub(r"objdump$", "c++filt", args.objdump)
    try:
        out = subprocess.run([tool], input="\n".join(names), capture_output=True, text=True,
                             check=True).stdout.splitlines()
    except (OSError, subprocess.CalledProcessError):
        return list(names)
    short = []
    for n in out:  # the bare function name: no parameters, templates, scope
        n = re.sub(r"\(.*$", "", n.replace("(anonymous namespace)", "anon"))
        while re.search(r"<[^<>]*>", n):
            n = re.sub(r"<[^<>]*>", "", n)
        short.append(n.split(" ")[-1].split("::")[-1] or n)
    return short


print(f"  stack: worst case {worst} B of {args.stack_bytes} B (thread {thread} B, "
      f"interrupts {irq_total} B); deepest: {' > '.join(demangle(thread_path))}")
if recursion:
    print(f"  stack: recursion not bounded: {sorted(recursion)}")
if worst > args.stack_bytes:
    print(f"  stack: WARNING: the worst case exceeds the {args.stack_bytes} B stack")
