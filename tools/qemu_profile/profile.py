#!/usr/bin/python3
"""Where the sensing update's instructions go on the emulated Cortex-M3.

Runs the QEMU harness (ropegrip-qemu-run) with QEMU tracing every guest
instruction (-singlestep -d exec,nochain) into a FIFO, counts the
instructions executed inside each GripperSensing::update (from its entry to
the return address of its one call site) by program counter, and prints a
flat profile by function: instructions per update, and the share. The
updates are those of the class asked for: all, the ones with a finger in
contact (a finger's rope line took a reading: LineSmoother::add ran, which
only a finger in contact calls), or those of at least N instructions.

The counts are QEMU's instructions, as the harness's SysTick figure is
(docs/qemu.md §4), but exact: no ±42 of a SysTick count, no probe.
Standard library only; needs arm-none-eabi-nm and arm-none-eabi-objdump.

  /usr/bin/python3 tools/qemu_profile/profile.py \\
      --harness build/host-release/src/firmware/ports/qemu/host/ropegrip-qemu-run \\
      --elf build/firmware-arm-cortex-m3/src/firmware/ports/qemu/ropegrip-qemu.elf \\
      --updates contact
"""

import argparse
import bisect
import collections
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
import threading

END_OF_TRACE = "ropegrip-profile: end of trace\n"
UPDATE = "ropegrip::sensing::GripperSensing::update("
# Called by a finger in contact, once an update (FingerSensing::smooth, inlined
# into its update, takes the reading unless the glitch gate holds it back).
CONTACT_MARKER = "ropegrip::sensing::LineSmoother::add("


def fail(message):
    sys.stderr.write("profile.py: " + message + "\n")
    sys.exit(2)


def symbols(nm, elf):
    """(start, size, name) of the image's functions, by start."""
    out = subprocess.run([nm, "-C", "-n", "-S", elf], capture_output=True, text=True, check=True)
    table = []
    for line in out.stdout.splitlines():
        parts = line.split(None, 3)
        if len(parts) == 4 and parts[2] in ("t", "T", "w", "W"):
            table.append((int(parts[0], 16) & ~1, int(parts[1], 16), parts[3]))
    table.sort()
    return table


def address_of(table, prefix):
    hits = [start for start, _, name in table if name.startswith(prefix)]
    if len(hits) != 1:
        fail("the image has %d functions named %s…: expected one" % (len(hits), prefix))
    return hits[0]


def return_address(objdump, elf, entry):
    """The address after the one call of `entry` (the update's end)."""
    out = subprocess.run([objdump, "-d", elf], capture_output=True, text=True, check=True)
    call = re.compile(r"^\s*([0-9a-f]+):.*\tbl\s+%x <" % entry)
    sites = [int(m.group(1), 16) for m in map(call.match, out.stdout.splitlines()) if m]
    if len(sites) != 1:
        fail("GripperSensing::update is called from %d places in the image: expected one"
             % len(sites))
    return sites[0] + 4  # bl is a 32-bit Thumb-2 instruction


def read_trace(fifo_path, entry, end, marker, keep, result):
    """Counts by PC inside the updates that `keep(instructions, contact)` takes."""
    counts = collections.Counter()
    kept = 0
    seen = 0
    inside = False
    contact = False
    update = collections.Counter()
    n = 0
    # Opened for reading and writing: QEMU may open and close it more than
    # once (the harness retries a start), and no end of file comes until
    # the sentinel line after the harness has finished.
    fd = os.open(fifo_path, os.O_RDWR)
    with os.fdopen(fd, "r", errors="replace") as trace:
        for line in trace:
            if line == END_OF_TRACE:
                break
            # "Trace 0: 0x… [00000000/0800abcd/…] symbol"
            slash = line.find("/")
            if slash < 0 or not line.startswith("Trace"):
                continue
            pc = int(line[slash + 1:slash + 9], 16)
            if not inside:
                if pc != entry:
                    continue
                inside, contact, n = True, False, 0
                update.clear()
            elif pc == end:
                inside = False
                seen += 1
                if keep(n, contact):
                    counts.update(update)
                    kept += 1
                continue
            if pc == marker:
                contact = True
            update[pc] += 1
            n += 1
    result.update(counts=counts, kept=kept, seen=seen)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--harness", required=True, help="ropegrip-qemu-run")
    parser.add_argument("--elf", required=True, help="ropegrip-qemu.elf")
    parser.add_argument("--case", default="grasp", help="the harness's case (default grasp)")
    parser.add_argument("--updates", default="contact",
                        help="all, contact (a finger in contact), or a number: updates of at "
                             "least that many instructions")
    parser.add_argument("--top", type=int, default=30, help="functions to list")
    parser.add_argument("--check", action="store_true",
                        help="fail unless the mean agrees with the harness's SysTick figure "
                             "(within 1.5 counts, 63 instructions; --updates all or contact)")
    parser.add_argument("--qemu", default="qemu-system-arm")
    parser.add_argument("--toolchain-prefix", default="arm-none-eabi-")
    args = parser.parse_args()

    if args.updates == "all":
        keep = lambda n, contact: True  # noqa: E731
    elif args.updates == "contact":
        keep = lambda n, contact: contact  # noqa: E731
    else:
        try:
            least = int(args.updates)
        except ValueError:
            fail("--updates %r: expected all, contact or a number of instructions" % args.updates)
        if least < 0:
            fail("--updates %d: expected a number of instructions >= 0" % least)
        keep = lambda n, contact: n >= least  # noqa: E731
    if args.check and args.updates not in ("all", "contact"):
        fail("--check with --updates %s: the harness gives means for all and contact only"
             % args.updates)
    for path, what in ((args.harness, "--harness"), (args.elf, "--elf")):
        if not os.access(path, os.R_OK):
            fail("%s %s: cannot read the file" % (what, path))
    nm = args.toolchain_prefix + "nm"
    objdump = args.toolchain_prefix + "objdump"
    for tool in (nm, objdump, args.qemu):
        if shutil.which(tool) is None:
            fail("%s: not found on PATH" % tool)

    table = symbols(nm, args.elf)
    entry = address_of(table, UPDATE)
    marker = address_of(table, CONTACT_MARKER)
    end = return_address(objdump, args.elf, entry)

    work = tempfile.mkdtemp(prefix="ropegrip-profile-")
    try:
        fifo = os.path.join(work, "trace")
        os.mkfifo(fifo)
        wrapper = os.path.join(work, "qemu")
        with open(wrapper, "w") as w:
            w.write('#!/bin/bash\nexec %s "$@" -singlestep -d exec,nochain -D %s\n'
                    % (shutil.which(args.qemu), fifo))
        os.chmod(wrapper, stat.S_IRWXU)
        result = {}
        reader = threading.Thread(target=read_trace,
                                  args=(fifo, entry, end, marker, keep, result))
        reader.start()
        harness = subprocess.run([args.harness, "--elf", args.elf, "--case", args.case,
                                  "--qemu", wrapper, "--timeout-s", "3600"],
                                 capture_output=True, text=True)
        # QEMU has exited: all it traced is in the FIFO before this line.
        with open(fifo, "w") as sentinel:
            sentinel.write(END_OF_TRACE)
        reader.join()
        if harness.returncode != 0:
            sys.stderr.write(harness.stdout + harness.stderr)
            fail("the harness failed (exit code %d)" % harness.returncode)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    counts, kept = result["counts"], result["kept"]
    if kept == 0:
        fail("no update of the class %r in %d updates" % (args.updates, result["seen"]))
    starts = [start for start, _, _ in table]
    by_function = collections.Counter()
    for pc, n in counts.items():
        k = bisect.bisect_right(starts, pc) - 1
        inside = k >= 0 and pc < table[k][0] + table[k][1]
        by_function[table[k][2] if inside else "0x%08x" % pc] += n
    total = sum(counts.values())
    print("%d of %d sensing updates (%s): %.1f instructions an update"
          % (kept, result["seen"], args.updates, total / kept))
    print("%12s %7s  %s" % ("an update", "share", "function"))
    for name, n in by_function.most_common(args.top):
        short = re.sub(r"\((?!anonymous).*", "", name).replace("ropegrip::sensing::", "")
        print("%12.1f %6.1f%%  %s" % (n / kept, 100.0 * n / total, short))
    if args.check:
        check(harness.stdout, args.updates, kept, total / kept)


def check(harness_output, updates, kept, mean):
    """The trace's mean against the harness's (its still, moving and contact lines)."""
    classes = {}
    line = re.compile(r"^\s+(still|moving|contact)\s+(\d+) updates: min \d+ / mean (\d+)")
    for m in map(line.match, harness_output.splitlines()):
        if m:
            classes[m.group(1)] = (int(m.group(2)), int(m.group(3)))
    if sorted(classes) != ["contact", "moving", "still"]:
        fail("the harness's output has no still, moving and contact lines to check against")
    chosen = [classes["contact"]] if updates == "contact" else list(classes.values())
    n = sum(c for c, _ in chosen)
    if n != kept:
        fail("the harness counted %d updates of the class, the trace %d" % (n, kept))
    harness_mean = sum(c * m for c, m in chosen) / n
    print("check: the harness's SysTick mean %.1f, the trace's %.1f (difference %.1f; "
          "allowed 63)" % (harness_mean, mean, mean - harness_mean))
    if abs(mean - harness_mean) > 63.0:
        fail("the trace and the harness disagree on the mean update")


if __name__ == "__main__":
    main()
