"""The README's layout section names every room of the tree, so a newcomer finds things by it."""

import ast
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


def test_modules_and_functions_stay_small():
    """Small modules with one job each: at most 700 lines a module and 120 a function."""
    too_long = []
    for path in sorted([*(ROOT / "warpgrid").rglob("*.py"), *(ROOT / "kernels").rglob("*.py")]):
        source = path.read_text()
        if source.count("\n") > 700:
            too_long.append(f"{path.relative_to(ROOT)}: {source.count(chr(10))} lines")
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.end_lineno - node.lineno >= 120:
                too_long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}: "
                                f"{node.end_lineno - node.lineno + 1} lines")
    assert not too_long, too_long
