#!/usr/bin/env python3
"""Edges a fuzz corpus covers, per penumbra module and per crate.

libFuzzer prints one line per instrumented function when it runs a corpus
with `-runs=0 -print_coverage=1`:

    COVERED_FUNC: hits: 12 edges: 5/9 <name> /path/to/file.rs:42
    UNCOVERED_FUNC: hits: 0 edges: 0/3 <name> /path/to/file.rs:7

This sums the covered and total edges by where the function lives: a
module of penumbra's `src/` (`penumbra/global`, `penumbra/script`, ...), a
crate from the registry (`crate:rhai`), or the standard library. Given two
such outputs (an older corpus, then a newer one) it prints both and the
gain, and lists the penumbra functions that gained edges: where a
campaign's new coverage went.

Usage (from fuzz/, after `cargo +nightly fuzz build <target>`):

    B=target/x86_64-unknown-linux-gnu/release/script
    $B -runs=0 -print_coverage=1 corpus/script > new.txt 2>&1
    python3 tools/coverage_by_module.py new.txt            # one corpus
    python3 tools/coverage_by_module.py old.txt new.txt    # a comparison

Session 12 found with it that no `script` input had reached the solver
(0 edges in `global`, `local`, `trace`, `formfactor`), which the
`seed_pipeline_*` seeds and `script.dict` fixed.
"""
import collections
import os
import re
import sys

# penumbra's own sources: ../../src from this file.
SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))), "src") + os.sep

LINE = re.compile(r"(UN)?COVERED_FUNC: hits: (\d+) edges: (\d+)/(\d+) (.*) (\S+):(\d+)$")


def load(path):
    """{(function, file, line): (covered edges, total edges)}"""
    out = {}
    with open(path, errors="replace") as f:
        for line in f:
            m = LINE.match(line.strip())
            if m:
                out[(m.group(5), m.group(6), m.group(7))] = (int(m.group(3)), int(m.group(4)))
    return out


def group(path):
    """The module or crate a source file belongs to."""
    if path.startswith(SRC):
        return "penumbra/" + path[len(SRC):].split("/")[0]
    m = re.search(r"index\.crates\.io-[^/]+/([^/]+?)-\d", path)
    if m:
        return "crate:" + m.group(1)
    if "/rustc/" in path:
        return "std"
    return "other"


def main(argv):
    if len(argv) not in (2, 3):
        sys.exit(__doc__)
    new = load(argv[-1])
    old = load(argv[1]) if len(argv) == 3 else {}
    if not new:
        sys.exit(f"no COVERED_FUNC lines in {argv[-1]}: run with -runs=0 -print_coverage=1")
    # Module totals are summed from each output on its own: between two
    # builds the functions' lines move, so matching them would drop the
    # moved ones from "before" (session 13: `local` read 779 instead of
    # 1,295).
    rows = collections.defaultdict(lambda: [0, 0, 0])
    for key, (covered, _) in old.items():
        rows[group(key[1])][0] += covered
    for key, (covered, total) in new.items():
        g = rows[group(key[1])]
        g[1] += covered
        g[2] += total
    print(f"{'where':32s} {'before':>7s} {'after':>7s} {'of':>7s} {'gain':>6s}")
    for name, (before, after, total) in sorted(rows.items(), key=lambda r: (-r[1][1], r[0])):
        if total:
            print(f"{name:32s} {before:7d} {after:7d} {total:7d} {after - before:+6d}")
    if old:
        print("\npenumbra functions that gained edges (matched by name and line):")
        gains = []
        for key, (covered, _) in new.items():
            if group(key[1]).startswith("penumbra/"):
                gain = covered - old.get(key, (0, 0))[0]
                if gain > 0:
                    gains.append((gain, key))
        for gain, (name, path, line) in sorted(gains, reverse=True)[:60]:
            print(f"{gain:+5d} {name[:100]} src/{path[len(SRC):]}:{line}")


if __name__ == "__main__":
    main(sys.argv)
