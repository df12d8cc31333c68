"""The driver's folders are layers (tools/check_layers.py): the repository holds them, and the
check finds an include that goes up, a folder the order does not list, and a root file that
includes a folder."""

import os
import subprocess
import sys
import tempfile
import unittest

import tool_script

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "tools", "check_layers.py")
check_layers = tool_script.load("check_layers")


def tree(files):
    d = tempfile.mkdtemp()
    for rel, text in files.items():
        path = os.path.join(d, rel)
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(path, "w") as f:
            f.write(text)
    return d


class Layers(unittest.TestCase):
    def test_the_repository_holds_its_layers(self):
        res = subprocess.run([sys.executable, SCRIPT], capture_output=True, text=True)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)

    def test_an_include_that_goes_up_is_found(self):
        src = tree({"low/a.hpp": '#include "high/b.hpp"\n', "high/b.hpp": '#include "low/a.hpp"\n#include "errors.hpp"\n',
                    "errors.hpp": "", "odd/c.hpp": "", "e.hpp": '#include "low/a.hpp"\n',
                    "low/sub/d.hpp": '#include "impsph/cell_list.hpp"\n#include "low/a.hpp"\n'})
        bad = check_layers.violations(src, ["low", "high"])
        self.assertIn(("low/a.hpp", "high/b.hpp", "low is below high/"), bad)
        self.assertIn(("odd/c.hpp", "", "folder odd/ is not in the layer order"), bad)
        self.assertIn(("e.hpp", "low/a.hpp", "driver/src is below low/"), bad)
        self.assertEqual(len(bad), 3, bad)  # high -> low, errors.hpp, impsph/ and low/sub -> low are fine

    def test_a_header_kept_apart_is_found(self):
        src = tree({"low/n.hpp": "", "low/p.hpp": "", "high/m.hpp": '#include "low/n.hpp"\n#include "low/p.hpp"\n'})
        bad = check_layers.violations(src, ["low", "high"], [("high", "low/n.hpp")])
        self.assertEqual(bad, [("high/m.hpp", "low/n.hpp", "high/ is kept apart from low/n.hpp")])
        self.assertEqual(check_layers.violations(src, ["low", "high"]), [])

    def test_the_model_is_kept_apart_from_the_neighbour_search(self):
        with open(os.path.join(ROOT, "docs", "architecture.md")) as f:
            self.assertIn(("model", "particles/neighbourhood.hpp"), check_layers.apart_pairs(f.read()))

    def test_the_order_is_the_architecture_docs(self):
        with open(os.path.join(ROOT, "docs", "architecture.md")) as f:
            order = check_layers.layer_order(f.read())
        self.assertEqual(order[0], "options")
        self.assertEqual(order[-1], "app")
        listed = set(order)
        folders = {e for e in os.listdir(os.path.join(ROOT, "driver", "src"))
                   if os.path.isdir(os.path.join(ROOT, "driver", "src", e))}
        self.assertEqual(folders, listed)  # every folder has its place


if __name__ == "__main__":
    unittest.main()
