#!/usr/bin/python3
"""docs/python.md's overhead table is the one tools/python_overhead.py renders from
docs/python_overhead.csv, and its sentences quote that file."""
import os
import re
import unittest

import tool_script

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
tool = tool_script.load("python_overhead")


class PythonOverheadNumbers(unittest.TestCase):
    def setUp(self):
        self.rows = tool.read()
        with open(os.path.join(ROOT, "docs", "python.md")) as f:
            self.text = f.read()

    def test_readme_table_is_rendered_from_the_data(self):
        a, b = self.text.index(tool.BEGIN) + len(tool.BEGIN), self.text.index(tool.END)
        self.assertEqual(self.text[a:b].strip(), tool.readme_table(self.rows).strip())

    def test_the_sizes_the_issue_asks_for(self):
        self.assertEqual({int(r["n"]) for r in self.rows} >= {100, 99856}, True)

    def test_section_quotes_the_data(self):
        # Every "N %" and "N us" in the Python section outside the table is a value of the CSV.
        section = self.text.replace(self.text[self.text.index(tool.BEGIN):self.text.index(tool.END)], "")
        values = {v for r in self.rows for v in (r["overhead_pct"], r["cpp_us"], r["python_us"])}
        values |= {f"{float(r['python_us']) - float(r['cpp_us']):.1f}" for r in self.rows}
        quoted = re.findall(r"(-?\d+\.\d+) (?:%|us)\b", section)
        self.assertTrue(quoted)
        for v in quoted:
            self.assertIn(v, values, v)


if __name__ == "__main__":
    unittest.main()
