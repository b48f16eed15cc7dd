"""The package's surface and layering, checked on the source (Python's own ``ast``) and in a fresh interpreter.

* every module declares ``__all__``, and every name in it exists;
* no private (underscore) name is imported across modules, in the package, the tests, studies or benchmarks;
* the numerical core never imports the design, study, CLI or plotting layers (a result object's ``plot``
  or ``save`` method may import :mod:`trackopt.plots` when it is called);
* ``import trackopt`` loads neither matplotlib nor the upper layers.
"""

from __future__ import annotations

import ast
import importlib
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PKG = ROOT / "trackopt"
MODULES = sorted(p for p in PKG.rglob("*.py"))
CORE = ["aggregates", "comfort", "frequency", "friction", "hunting", "modal", "model", "network", "outputs",
        "profiles", "random_response", "response", "sdof", "simulation", "stability", "state_space", "templates",
        "track", "superstructure", "flexible", "units", "errors", "schema", "_numerics"]
UPPER = ("design", "study", "cli", "plots", "analysis", "analyze", "optimize", "simulate")


def _module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _resolve(path: pathlib.Path, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = _module_name(path).split(".")
    if path.name != "__init__.py":
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_module_declares_all_and_defines_it(path):
    if path.name == "__main__.py" and path.parent == PKG:
        pytest.skip("not a module")
    mod = importlib.import_module(_module_name(path))
    assert hasattr(mod, "__all__"), f"{path} has no __all__"
    missing = [n for n in mod.__all__ if not hasattr(mod, n)]
    assert not missing, f"{path}: __all__ names {missing} that it does not define"


@pytest.mark.slow
def test_no_private_name_is_imported_across_modules():
    offenders = []
    for folder in ("trackopt", "tests", "studies", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom):
                    target = _resolve(path, node) if folder == "trackopt" else (node.module or "")
                    if not target.startswith("trackopt"):
                        continue
                    private_module = any(part.startswith("_") and not part.startswith("__")
                                         for part in target.split(".")[1:])
                    inside = folder == "trackopt" and _module_name(path).startswith("trackopt._numerics")
                    if private_module and folder != "trackopt":
                        offenders.append(f"{path.relative_to(ROOT)}: from {target}")
                    for alias in node.names:
                        if alias.name.startswith("_") and not alias.name.startswith("__") and not inside:
                            offenders.append(f"{path.relative_to(ROOT)}: {alias.name} from {target}")
    assert not offenders, offenders


def test_the_numerical_core_does_not_import_the_upper_layers():
    offenders = []
    for name in CORE:
        paths = sorted((PKG / name).rglob("*.py")) if (PKG / name).is_dir() else [PKG / f"{name}.py"]
        for path in paths:
            tree = ast.parse(path.read_text(encoding="utf-8"))
            allowed_lines = set()
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef) and node.name in ("plot", "save"):
                    allowed_lines |= {n.lineno for n in ast.walk(node) if hasattr(n, "lineno")}
            for node in ast.walk(tree):
                if isinstance(node, ast.ImportFrom):
                    target = _resolve(path, node)
                    names = [target] + [f"{target}.{a.name}" for a in node.names]
                elif isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                else:
                    continue
                for n in names:
                    layer = n.split(".")[1] if n.startswith("trackopt.") else None
                    if layer in UPPER and not (layer == "plots" and node.lineno in allowed_lines):
                        offenders.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {n}")
    assert not offenders, offenders


@pytest.mark.slow
def test_import_trackopt_loads_no_plotting_and_no_upper_layer():
    code = ("import sys, trackopt; bad = [m for m in sys.modules if m == 'matplotlib' or m.split('.')[:2] in "
            "[['trackopt', x] for x in ('design', 'study', 'cli', 'plots', 'analysis')]]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"
