"""No function of the package takes more than ``MAX_ARGS`` parameters (issue 12).

A longer parameter list is replaced by a documented structure (a frozen dataclass such as
``RunParts``, ``ReplayView``, ``UniformDemand``, ``ImportWindow``/``TaxiImportOptions``,
``ConversionOptions``/``WorkFiles``, or the kernel bundle of ``dispatch/rtv/arrays.py``).
The count is ruff's ``PLR0913`` (``[tool.ruff.lint.pylint] max-args`` in pyproject.toml):
positional-only, ordinary and keyword-only parameters; the first parameter of a method
(``self``/``cls``; not of a ``staticmethod``) and ``*args``/``**kwargs`` are not counted.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "sumo_ridepool"
MAX_ARGS = 10


def _is_static(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    return any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in fn.decorator_list)


def n_params(fn: ast.FunctionDef | ast.AsyncFunctionDef, *, method: bool) -> int:
    """Parameters of ``fn`` as PLR0913 counts them (a method's ``self``/``cls`` left out)."""
    a = fn.args
    n = len(a.posonlyargs) + len(a.args) + len(a.kwonlyargs)
    if method and not _is_static(fn) and (a.posonlyargs or a.args):
        n -= 1
    return n


def functions(tree: ast.AST):
    """``(function node, is a method)`` for every function, nested ones included."""
    todo: list[tuple[ast.AST, bool]] = [(tree, False)]
    while todo:
        node, in_class = todo.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                yield child, in_class
                todo.append((child, False))
            elif isinstance(child, ast.ClassDef):
                todo.append((child, True))
            else:
                todo.append((child, in_class))


def long_signatures(root: Path, limit: int) -> list[str]:
    """``path:line name (n)`` of every function under ``root`` with more than ``limit``."""
    out = []
    for path in sorted(root.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        hits = []
        for fn, method in functions(tree):
            n = n_params(fn, method=method)
            if n > limit:
                where = f"{path.relative_to(root.parent)}:{fn.lineno}"
                hits.append((fn.lineno, f"{where} {fn.name} ({n})"))
        out += [text for _, text in sorted(hits)]
    return out


def test_no_function_has_more_than_max_args_parameters():
    offenders = long_signatures(PACKAGE, MAX_ARGS)
    assert not offenders, (
        f"functions with more than {MAX_ARGS} parameters (replace the list by a documented "
        "structure):\n" + "\n".join(offenders)
    )


def test_ruff_config_sets_the_same_limit():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    lint = cfg["tool"]["ruff"]["lint"]
    assert lint["pylint"]["max-args"] == MAX_ARGS
    selected = lint.get("select", []) + lint.get("extend-select", [])
    assert any(code in selected for code in ("PL", "PLR", "PLR0913"))


SAMPLE = '''
def ok(a, b, c, d, e, f, g, h, i, j): ...
def too_long(a, b, c, d, e, f, g, h, i, j, *, k): ...
def star(*args, a, b, c, d, e, f, g, h, i, j, **kwargs): ...
class C:
    def method(self, a, b, c, d, e, f, g, h, i, j): ...
    @classmethod
    def build(cls, a, b, c, d, e, f, g, h, i, j, k): ...
    def outer(self):
        def inner(self, a, b, c, d, e, f, g, h, i, j): ...
    @staticmethod
    def static(a, b, c, d, e, f, g, h, i, j, k): ...
'''


@pytest.mark.parametrize("limit", [MAX_ARGS])
def test_the_walk_counts_like_plr0913(tmp_path, limit):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "sub" / "m.py").write_text(SAMPLE)
    found = long_signatures(pkg, limit)
    # the four ruff 0.17's PLR0913 (max-args = 10) reports for this file: too_long 11; build
    # 11 without cls; inner is a nested function, not a method (its "self" counts); static 11
    assert [f.split()[1] for f in found] == ["too_long", "build", "inner", "static"]
    assert found[0].startswith("pkg/sub/m.py:3 ")
