#!/usr/bin/python3
"""Writes fuzz/corpus from the golden frames of docs/protocol.md section 5.

The protocol fuzzer's seeds must be today's frames (a seed of an older body
length is refused at its first check and seeds nothing past it);
tests/protocol/messages_test.cpp (TheFuzzCorpusSeedsAreTheGoldenFrames)
fails when they are not. Run from anywhere: /usr/bin/python3 tools/fuzz/make_corpus.py
"""
import pathlib
import re
import sys

root = pathlib.Path(__file__).resolve().parents[2]
doc = (root / "docs" / "protocol.md").read_text(encoding="utf-8")


def golden(name):
    match = re.search(r"<!-- golden: " + name + r" -->\s*```text\n(.*?)```", doc, re.S)
    if not match:
        sys.exit(f"make_corpus: no golden frame '{name}' in docs/protocol.md")
    return bytes(int(token, 16) for token in match.group(1).split())


hello, telemetry = golden("hello"), golden("telemetry")
corpus = root / "fuzz" / "corpus"
corpus.mkdir(parents=True, exist_ok=True)
(corpus / "golden_hello.bin").write_bytes(hello)
(corpus / "golden_telemetry.bin").write_bytes(telemetry)
# Two frames with garbage between them: the decoder's resync.
(corpus / "two_frames_with_garbage.bin").write_bytes(hello + bytes([0x13, 0x37, 0xFF, 0x00]) + telemetry)
for path in sorted(corpus.glob("*.bin")):
    print(f"wrote {path.relative_to(root)} ({path.stat().st_size} bytes)")
