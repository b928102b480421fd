"""Test scheduling for the README's test command (`pytest -n auto --dist loadgroup`, scripts/test.sh).

The notebooks of the data chain (01 builds the smoke dataset, 02 and 03 render it, 04 trains the video encoders
on those renders) run in order on one worker, each followed there by its solutions; every other notebook runs
with its own solutions. Everything else is spread over the workers. Without xdist the groups are ignored and
the order is the collection order (notebooks before their solutions).
"""
from pathlib import Path

import pytest

DATA_CHAIN = ("01", "02", "03", "04")


def notebook_group(path: Path) -> str:
    number = path.name[:2]
    return "notebooks-data" if number in DATA_CHAIN else f"notebook-{number}"


def pytest_collection_modifyitems(config, items):
    for item in items:
        path = Path(str(item.fspath))
        if path.suffix == ".ipynb":
            item.add_marker(pytest.mark.xdist_group(notebook_group(path)))
