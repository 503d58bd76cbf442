"""Compare the printed rows of two bench_success.py runs: outcome and reason per (case, preset) both have.

    python scripts/compare_success.py base.txt after.txt

Used to check that a refactoring changed no outcome (the outputs may be partial runs).
"""

import re
import sys

ROW = re.compile(r"^(\S+-\d{3})\s+(\S+)\s+(success|safe stop|refused|unsafe|error)\s+plan\s+[\d.]+ s wall\s+"
                 r"([\d.]+) s\s+(.*)$")


def load(path):
    rows = {}
    for line in open(path):
        m = ROW.match(line.rstrip("\n"))
        if m:
            rows[(m.group(1), m.group(2))] = (m.group(3), m.group(5)[:90])
    return rows


def main(base_path, after_path):
    base, after = load(base_path), load(after_path)
    common = sorted(set(base) & set(after))
    for key in common:
        if base[key] != after[key]:
            print(" ", key, "base:", base[key], "| after:", after[key])
    same = sum(base[k] == after[k] for k in common)
    print(f"{len(common)} common runs; the same outcome and reason in {same}")
    for preset in sorted({p for _, p in common}):
        keys = [k for k in common if k[1] == preset]
        print(f"  {preset}: base {sum(base[k][0] == 'success' for k in keys)}/{len(keys)}, "
              f"after {sum(after[k][0] == 'success' for k in keys)}/{len(keys)}")


if __name__ == "__main__":
    main(*sys.argv[1:3])
