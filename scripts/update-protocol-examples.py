#!/usr/bin/env python3
"""Rewrites the hex examples in docs/protocol.md from the current encoder.

Usage: scripts/update-protocol-examples.py
It runs `PROTOCOL_DOC_PRINT=1 cargo test -p proto --test protocol_doc` and replaces each
`<!-- example: NAME -->` block's hex with what the test prints. The prose around the examples
is not touched: read it again after a layout change.
"""
import re
import subprocess
import sys
from pathlib import Path

root = Path(__file__).resolve().parent.parent
out = subprocess.run(
    ["cargo", "test", "-q", "-p", "proto", "--test", "protocol_doc", "--", "--nocapture"],
    cwd=root, env={**__import__("os").environ, "PROTOCOL_DOC_PRINT": "1"},
    capture_output=True, text=True,
).stdout
fresh = dict(re.findall(r"<!-- example: (\w+) -->\n```hex\n(.*?)\n```", out, re.S))
if not fresh:
    sys.exit("the test printed no examples")
doc_path = root / "docs" / "protocol.md"
doc = doc_path.read_text()
def repl(m):
    name = m.group(1)
    return f"<!-- example: {name} -->\n```hex\n{fresh.get(name, m.group(2))}\n```"
doc_path.write_text(re.sub(r"<!-- example: (\w+) -->\n```hex\n(.*?)\n```", repl, doc, flags=re.S))
print(f"updated {len(fresh)} examples")
