"""The reliability page's counts of invalid-input classes are the suite's: the list between
the markers of ``docs/reliability.md`` equals what the fuzzing tables hold."""

import os
import re
import sys

sys.path.insert(0, os.path.dirname(__file__))
from _invalid_inputs import invalid_class_counts  # noqa: E402

PAGE = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs", "reliability.md")


def _page_counts():
    text = open(PAGE, encoding="utf-8").read()
    block = text.split("<!-- invalid-class-counts: begin -->")[1].split("<!-- invalid-class-counts: end -->")[0]
    rows = re.findall(r"^\| ([^|]+?) \| (\d+) \|$", block, flags=re.M)
    total = int(re.search(r"Total: (\d+)\.", text).group(1))
    return {family: int(n) for family, n in rows}, total


def test_page_counts_match_the_tables():
    page, total = _page_counts()
    suite = invalid_class_counts()
    assert page == suite
    assert total == sum(suite.values())
    assert min(suite.values()) >= 30
