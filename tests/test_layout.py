"""The README's layout section names every room of the tree, so a newcomer finds things by it."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def layout_block() -> str:
    text = (ROOT / "README.md").read_text()
    return re.search(r"## Layout\s+```(.*?)```", text, re.S).group(1)


def test_the_layout_names_every_package_and_kernel_module():
    block = layout_block()
    packages = sorted(p.name for p in (ROOT / "warpgrid").iterdir() if (p / "__init__.py").is_file())
    modules = sorted(p.stem for p in (ROOT / "warpgrid").glob("*.py") if p.stem != "__init__")
    kernels = sorted(p.stem for p in (ROOT / "kernels").glob("*.py") if p.stem != "__init__")
    missing = [name for name in packages + modules + kernels if not re.search(rf"\b{name}\b", block)]
    assert not missing, f"README layout does not mention: {missing}"
    for top in ("kernels/", "warpgrid/", "scenes/", "tests/", "benchmarks/"):
        assert top in block
