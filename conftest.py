"""nbval: compare only stdout in checked cells; stderr (progress bars, warnings) never.

With pytest-xdist (scripts/test.sh runs `-n auto --dist loadgroup`): every cell of a notebook
runs in one worker, one kernel, in order (an xdist group per notebook), as do the browser tests
of the website, which share one browser; every other test is scheduled on its own.  The longest
work is handed out first, so that neither core idles at the end: the notebooks run from the
built wheel (test_wheel_course.py), the nbval notebooks, then the rest in file order."""
import pytest

FIRST = ("tests/test_wheel_course.py", ".ipynb", "tests/test_site.py")


def pytest_collectstart(collector):
    if collector.fspath and collector.fspath.ext == ".ipynb":
        collector.skip_compare += ("text/html", "application/javascript", "stderr",
                                   "application/vnd.jupyter.widget-view+json")


def _rank(item) -> int:
    path = item.nodeid.split("::")[0]
    for i, key in enumerate(FIRST):
        if path.endswith(key):
            return i
    return len(FIRST)


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = item.nodeid.split("::")[0]
        if path.endswith(".ipynb") or path.endswith("tests/test_site.py"):
            item.add_marker(pytest.mark.xdist_group(name=path))
    items.sort(key=_rank)                       # stable: the order within each rank is kept
