"""Compare two bench_safety results.csv files case by case (the episodes both have), times and provenance aside.

    python scripts/compare_safety.py runs/base/results.csv runs/after/results.csv

Prints every (controller, seed) whose fields differ, then per controller the episodes, goals reached
and contacts of the second file. Used to check that a refactoring changed no outcome.
"""

import csv
import sys

#: Columns that may differ between equal runs.
IGNORED = {"wall_time", "plan_time", "control_time", "physics_time", "control_step_us", "git_revision", "episode"}


def load(path):
    return {(r["controller"], int(r["seed"])): r for r in csv.DictReader(open(path))}


def main(base_path, after_path):
    base, after = load(base_path), load(after_path)
    common = sorted(set(base) & set(after))
    if not common:
        sys.exit("no episode in both files")
    fields = [k for k in base[common[0]] if k not in IGNORED and not k.startswith("version_") and k in after[common[0]]]
    differ = 0
    for key in common:
        changed = {f: (base[key][f][:80], after[key][f][:80]) for f in fields if base[key][f] != after[key][f]}
        if changed:
            differ += 1
            print(key, changed)
    print(f"{len(common)} common episodes, {differ} differ in any of {len(fields)} fields")
    for controller in sorted({c for c, _ in common}):
        rows = [after[k] for k in common if k[0] == controller]
        reached = sum(r["success"] == "True" for r in rows)
        contacts = sum(int(r["contacts"] or 0) for r in rows)
        self_contacts = sum(int(r["self_contacts"] or 0) for r in rows)
        print(f"  {controller}: {len(rows)} episodes, {reached} reached, {contacts} contacts, "
              f"{self_contacts} self-contacts")


if __name__ == "__main__":
    main(*sys.argv[1:3])
