#!/usr/bin/python3
"""The driver's folders are layers: a folder of driver/src/ includes only folders below it.

  tools/check_layers.py [--root DIR]

The order, bottom first, is the one docs/architecture.md writes in its `<!-- layers: ... -->`
line; files at the root of driver/src/ (errors.hpp) are below every folder, a sub-folder
(model/eos/) belongs to its folder. Each `<!-- apart: FOLDER HEADER -->` line there keeps a header
out of a folder that is above it (the model does not include the neighbour search). Prints every
include that goes up, into a folder the order does not list or into a header kept apart, and exits
1 if there is one.
"""
import argparse
import os
import re
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def layer_order(architecture_md):
    m = re.search(r"<!-- layers: ([^>]*?) -->", architecture_md)
    if not m:
        raise SystemExit("docs/architecture.md has no <!-- layers: ... --> line")
    return m.group(1).split()


def apart_pairs(architecture_md):
    """(folder, header) of every <!-- apart: FOLDER HEADER --> line."""
    return [tuple(m.groups()) for m in re.finditer(r"<!-- apart: (\S+) (\S+) -->", architecture_md)]


def violations(src, order, apart=()):
    """(file, include, why) of every include of a folder that is not below the file's own, and of
    a header kept apart from the file's folder."""
    rank = {name: k for k, name in enumerate(order)}
    found = []
    for base, _, files in os.walk(src):
        for name in sorted(files):
            if not name.endswith((".hpp", ".cpp")):
                continue
            path = os.path.join(base, name)
            rel = os.path.relpath(path, src)
            own = rel.split(os.sep)[0] if os.sep in rel else None
            if own is not None and own not in rank:
                found.append((rel, "", f"folder {own}/ is not in the layer order"))
                continue
            with open(path) as f:
                text = f.read()
            for inc in INCLUDE.findall(text):
                if "/" not in inc:
                    continue  # driver/src/errors.hpp, the bottom
                target = inc.split("/")[0]
                if (own, inc) in apart:
                    found.append((rel, inc, f"{own}/ is kept apart from {inc}"))
                    continue
                if target == "impsph" or target == own:
                    continue  # the kernels library; the folder itself
                if target not in rank:
                    if os.path.exists(os.path.join(src, target)):
                        found.append((rel, inc, f"folder {target}/ is not in the layer order"))
                    continue
                if own is None or rank[target] > rank[own]:
                    found.append((rel, inc, f"{own or 'driver/src'} is below {target}/"))
    return found


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--root", default=ROOT, help="the repository")
    a = p.parse_args()
    with open(os.path.join(a.root, "docs", "architecture.md")) as f:
        doc = f.read()
    order = layer_order(doc)
    bad = violations(os.path.join(a.root, "driver", "src"), order, apart_pairs(doc))
    for rel, inc, why in bad:
        print(f"{rel}: #include \"{inc}\": {why}" if inc else f"{rel}: {why}")
    if bad:
        print(f"{len(bad)} include(s) against the layers ({' < '.join(order)})", file=sys.stderr)
        return 1
    print(f"layers hold: {' < '.join(order)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
