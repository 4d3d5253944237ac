"""Rewrites a generated block of a Markdown file: the lines between a begin and an end marker
(HTML comments). Shared by the scripts that generate tables into docs/ (mapping_cost_table.py,
estimator_table.py, validate_models.py, bench/perf_table.py)."""
import sys


def replace_block(path, begin, end, text, tool):
    """Puts `text` between the first `begin` marker of `path` and the `end` marker after it;
    exits naming `tool` when the file lacks them."""
    with open(path) as f:
        doc = f.read()
    head, sep, rest = doc.partition(begin)
    _, sep2, tail = rest.partition(end)
    if not sep or not sep2:
        sys.exit("%s: %s lacks the %s / %s markers" % (tool, path, begin, end))
    with open(path, "w") as f:
        f.write(head + begin + "\n" + text + "\n" + end + tail)
