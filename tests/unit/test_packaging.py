"""The installed (non-editable) package ships every subpackage: pyproject lists them by hand."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_every_subpackage_is_in_the_wheel():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "flyfish_mj").rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)
