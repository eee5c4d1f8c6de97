"""Dependency direction: lru_core never imports web code; algorithm stages do no I/O."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2] / "lru_core"
WEB = ("backend", "fastapi", "viser", "uvicorn", "starlette", "websockets")
IO_MODULES = ("socket", "sqlite3", "smbus2", "asyncio", "dpkt")
ALGORITHM_MODULES = (
    "preprocess", "projection", "landmarks", "association", "icp", "fusion", "assist"
)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            prefix = "." * node.level
            names.add(prefix + (node.module or ""))
    return names


def _py_files() -> list[Path]:
    return sorted(ROOT.rglob("*.py"))


@pytest.mark.parametrize("path", _py_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_lru_core_does_not_import_web_code(path):
    bad = {n for n in _imports(path) if n.split(".")[0] in WEB}
    assert not bad, f"{path} imports {bad}"


def _is_algorithm(path: Path) -> bool:
    rel = path.relative_to(ROOT)
    return rel.parts[0].removesuffix(".py") in ALGORITHM_MODULES


@pytest.mark.parametrize(
    "path", [p for p in _py_files() if _is_algorithm(p)], ids=lambda p: str(p.relative_to(ROOT))
)
def test_algorithm_stages_do_no_io(path):
    names = _imports(path)
    bad = {n for n in names if n.split(".")[0] in IO_MODULES}
    bad |= {n for n in names if "drivers" in n.split(".") or "recording" in n.split(".")}
    assert not bad, f"{path} is an algorithm stage but imports {bad}"


MAX_FUNCTION_LINES = 80
LONG_KERNEL_NOTE = "One long kernel on purpose"
KNOWN_LONG = {
    # Outside the algorithm stages, left for the work that is rewriting them (issue 12):
    "live/app.py:run_live": "replaced by the LiveSession builder (console contract §3)",
    "sim/imu.py:simulate_imu": "simulator; its split must keep every recorded byte",
    "sim/simulator.py:simulate": "simulator; its split must keep every recorded byte",
}


def _long_functions() -> list[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef]]:
    out = []
    for path in _py_files():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                if node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES:
                    out.append((f"{path.relative_to(ROOT)}:{node.name}", node))
    return out


def _is_numba_kernel(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    return any("njit" in ast.unparse(d) or "numba.jit" in ast.unparse(d)
               for d in node.decorator_list)


def test_no_function_is_over_80_lines_except_numba_kernels_that_say_why():
    """A newcomer reads a function in one screen. A compiled kernel may be longer when
    splitting it would cost speed; its docstring then says why ("One long kernel on
    purpose: ...")."""
    bad = []
    for name, node in _long_functions():
        doc = ast.get_docstring(node) or ""
        if name not in KNOWN_LONG and not (_is_numba_kernel(node) and LONG_KERNEL_NOTE in doc):
            bad.append(f"{name} ({node.end_lineno - node.lineno + 1} lines)")
    assert not bad, f"over {MAX_FUNCTION_LINES} lines: {bad}"
