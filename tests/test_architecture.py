"""The package's structure: no import cycle, the layers point one way, no paper-dispatch outside the
reproductions.  Read from the source with the ast module (what the interpreter would import)."""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1] / "src" / "quadswarm"


def _module(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, *, top_level_only: bool) -> set[str]:
    """Modules of the package that ``path`` imports (relative imports resolved)."""
    mod = _module(path)
    pkg = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_level_only else list(ast.walk(tree))
    out = set()
    for node in nodes:
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[:len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("quadswarm"):
                out.add(target)
                for a in node.names:          # ``from . import pipeline`` imports a module
                    out.add(f"{target}.{a.name}")
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("quadswarm"))
    return out


MODULES = {_module(p): p for p in ROOT.rglob("*.py")}


def _graph(top_level_only: bool) -> dict[str, set[str]]:
    return {m: {t for t in _imports(p, top_level_only=top_level_only) if t in MODULES and t != m}
            for m, p in MODULES.items()}


def test_no_import_cycle_at_module_level():
    g = _graph(top_level_only=True)
    # the graph is read correctly (relative imports resolved): known edges are there
    assert "quadswarm.sim.status" in g["quadswarm.sim.runner"]
    assert "quadswarm.components" in g["quadswarm.coordination.components"]
    # a package's __init__ importing its submodules is not a cycle through the submodule
    state: dict[str, int] = {}

    def visit(m, stack):
        state[m] = 1
        for t in g[m]:
            if t == m.rsplit(".", 1)[0] or (m == "quadswarm" or t == "quadswarm"):
                continue
            if state.get(t) == 1:
                raise AssertionError(f"import cycle: {' -> '.join(stack + [m, t])}")
            if t not in state:
                visit(t, stack + [m])
        state[m] = 2

    for m in g:
        if m not in state:
            visit(m, [])


@pytest.mark.parametrize("module", ["quadswarm.pipeline", "quadswarm.sweep", "quadswarm.scenarios.build",
                                    "quadswarm.sim.runner", "quadswarm.analysis.metrics"])
def test_the_pipeline_never_imports_the_reproductions(module):
    """``reproduce/`` depends on the pipeline, never the other way round (lazy imports included)."""
    imported = _imports(MODULES[module], top_level_only=False)
    assert not any(m.startswith("quadswarm.reproduce") for m in imported), imported


def test_cli_run_does_not_import_the_reproductions():
    tree = ast.parse(MODULES["quadswarm.cli"].read_text())
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "_cmd_run")
    mods = {n.module for n in ast.walk(fn) if isinstance(n, ast.ImportFrom)}
    assert not any("reproduce" in (m or "") for m in mods)


def test_no_paper_dispatch_outside_the_reproductions():
    """No ``paper ==`` / ``.paper`` branch: compositions are chosen by their components."""
    for m, p in MODULES.items():
        if m.startswith("quadswarm.reproduce") or m == "quadswarm.scenarios.legacy":
            continue
        for node in ast.walk(ast.parse(p.read_text())):
            if isinstance(node, ast.Compare):
                names = [n for n in ast.walk(node) if isinstance(n, ast.Name | ast.Attribute)]
                for n in names:
                    name = n.id if isinstance(n, ast.Name) else n.attr
                    assert name != "paper", f"{m}:{node.lineno} compares a 'paper' field"


def test_reproduce_holds_no_compiled_code():
    """The numba cache's directory hash leaves out ``reproduce/`` (quadswarm._jit._source_hash): sound only while no
    module there compiles code or imports numba itself."""
    for path in sorted((ROOT / "reproduce").glob("*.py")):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] + [a.name for a in node.names] if isinstance(node, ast.ImportFrom)
                     else [])
            assert not any(n.split(".")[0] == "numba" or n.endswith("_jit") or n in ("njit", "njit_inline")
                           for n in names), f"{path.name} imports {names}"
