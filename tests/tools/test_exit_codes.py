"""docs/running.md's exit-code table and its list of statuses match the code: every exit code of
driver/src/app/exit_codes.hpp has a row, every row a code, and the statuses the driver writes
(driver/src/app/simulation.cpp) are the table's plus "running"."""

import os
import re
import unittest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def read(*path):
    with open(os.path.join(ROOT, *path)) as f:
        return f.read()


def readme_table():
    text = read("docs", "running.md")
    block = re.search(r"<!-- exit-codes:begin -->(.*?)<!-- exit-codes:end -->", text, re.S)
    assert block, "docs/running.md has no exit-codes block"
    rows = {}
    for line in block.group(1).splitlines():
        m = re.match(r"\|\s*(\d+)\s*\|\s*`([a-z]+)`\s*\|", line)
        if m:
            rows[int(m.group(1))] = m.group(2)
    return rows


class ExitCodes(unittest.TestCase):
    def test_every_code_has_a_row(self):
        codes = {int(v) for v in re.findall(r"inline constexpr int \w+ = (\d+);", read("driver", "src", "app",
                                                                                      "exit_codes.hpp"))}
        self.assertGreaterEqual(len(codes), 6)
        self.assertEqual(set(readme_table()), codes)

    def test_statuses_match_the_driver(self):
        # The command's run and the stepping core it runs on.
        source = read("driver", "src", "app", "simulation.cpp") + read("driver", "src", "app", "run_core.hpp")
        written = set(re.findall(r'status_ = "([a-z]+)"', source))
        initial = re.search(r'std::string status_ = "([a-z]+)"', source).group(1)
        self.assertEqual(initial, "running")
        self.assertEqual(written | {initial}, set(readme_table().values()) | {"running"})
        # The summary's own list names "running" and points at the table.
        self.assertIn("`status` (`running`, or one of the exit table's below)", read("docs", "running.md"))


if __name__ == "__main__":
    unittest.main()
