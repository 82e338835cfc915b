"""nbval: compare only stdout in checked cells; stderr (progress bars, warnings) never.

With pytest-xdist (scripts/test.sh runs `-n auto --dist loadgroup`): every cell of a notebook
runs in one worker, one kernel, in order (an xdist group per notebook), as do the tests of the
website, which build it first (tests/conftest.py) and share one browser; every other test is
scheduled on its own.  The longest work is handed out first, so that neither core idles at the
end: the website, the notebooks, longest first (by the execution times their committed cells
record), then the rest in file order."""
import datetime
import json
from functools import lru_cache

import pytest

SITE = ("tests/test_site.py", "tests/test_api_reference.py")    # read the one built site: one group
FIRST = (SITE, ".ipynb")


@lru_cache(maxsize=None)
def _seconds(path: str) -> float:
    """How long the committed notebook's cells took to execute, summed from their execution metadata."""
    parse = lambda s: datetime.datetime.fromisoformat(s.replace("Z", "+00:00"))      # noqa: E731
    try:
        cells = json.loads(open(path, encoding="utf-8").read())["cells"]
    except (OSError, ValueError, KeyError):
        return 0.0
    total = 0.0
    for c in cells:
        t = c.get("metadata", {}).get("execution", {})
        if "iopub.execute_input" in t and "shell.execute_reply" in t:
            total += (parse(t["shell.execute_reply"]) - parse(t["iopub.execute_input"])).total_seconds()
    return total


def pytest_collectstart(collector):
    if collector.fspath and collector.fspath.ext == ".ipynb":
        collector.skip_compare += ("text/html", "application/javascript", "stderr",
                                   "application/vnd.jupyter.widget-view+json")


def _rank(item) -> tuple:
    path = item.nodeid.split("::")[0]
    for i, key in enumerate(FIRST):
        if path.endswith(key):
            return i, -_seconds(str(item.path)) if key == ".ipynb" else 0.0
    return len(FIRST), 0.0


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = item.nodeid.split("::")[0]
        if path.endswith(".ipynb"):
            item.add_marker(pytest.mark.xdist_group(name=path))
        elif path.endswith(SITE):
            item.add_marker(pytest.mark.xdist_group(name="site"))
    items.sort(key=_rank)                       # stable: the order within each rank is kept
