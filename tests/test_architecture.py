"""Import structure of the package, read from the source (every import, module level and inside
functions): no module imports another module's private names, and no import cycle beyond the
one that the model-packages work (issue 20) still has to dissolve (a ratchet: a new cycle, or
a longer one, fails)."""

from __future__ import annotations

import ast
import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ROOTS = {"delaymap": REPO / "src" / "delaymap", "delaymap.kernels": REPO / "kernels"}
# The cycles left (each through a model's module and the core it extends): none; the ratchet
# keeps it so (a model's spec and report modules are reached through registries, not imports).
KNOWN_CYCLES: list[set[str]] = []
# A model is named only inside delaymap.models (its package) and in the registries that reach
# it from the core: a module's name ("landau_lifshitz", "heavy_top") or a word starting "ll_"
# (\b: not __all__, fill_value, unroll_ring). The allow-list: module -> the registries (module
# level assignments) whose lines may name a model; nothing else outside delaymap.models may.
MODEL_WORDS = re.compile(r"landau_lifshitz|heavy_top|\bll_")
REGISTRIES = {"delaymap.registry": {"MODEL_PACKAGES"}}


def _modules() -> dict[str, Path]:
    mods = {}
    for pkg, root in ROOTS.items():
        for f in root.rglob("*.py"):
            parts = [p for p in f.relative_to(root).with_suffix("").parts if p != "__init__"]
            mods[".".join([pkg, *parts])] = f
    return mods


def _imports(mods: dict[str, Path]):
    """(importer, imported module, name) for every relative ``from . import`` in the package."""
    for name, path in mods.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                for alias in node.names:
                    yield name, target, alias.name


def _graph(mods):
    edges = {m: set() for m in mods}
    for src, target, name in _imports(mods):
        dest = f"{target}.{name}" if f"{target}.{name}" in mods else target
        if dest in mods and dest != src:
            edges[src].add(dest)
    return edges


def _cycles(edges) -> list[set[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(comp)

    for v in edges:
        if v not in index:
            visit(v)
    return out


def _registry_lines(path: Path, names: set[str]) -> dict[str, set[int]]:
    """The lines of each module-level assignment to one of ``names`` in ``path``."""
    lines: dict[str, set[int]] = {}
    for node in ast.parse(path.read_text()).body:
        targets = (node.targets if isinstance(node, ast.Assign) else
                   [node.target] if isinstance(node, ast.AnnAssign) else [])
        for t in targets:
            if isinstance(t, ast.Name) and t.id in names:
                lines[t.id] = set(range(node.lineno, node.end_lineno + 1))
    return lines


def _model_mentions(mods: dict[str, Path], registries: dict[str, set[str]]) -> list[str]:
    """Every line outside delaymap.models that names a model, but those of the registries."""
    found = []
    for name, path in mods.items():
        if name == "delaymap.models" or name.startswith("delaymap.models."):
            continue
        allowed = set().union(*_registry_lines(path, registries.get(name, set())).values())
        for i, line in enumerate(path.read_text().splitlines(), 1):
            if MODEL_WORDS.search(line) and i not in allowed:
                found.append(f"{name}:{i}: {line.strip()}")
    return found


def test_the_scan_sees_the_package():
    mods = _modules()
    assert {"delaymap.survey", "delaymap.report", "delaymap.kernels.core",
            "delaymap.models.heavy_top.theory"} <= set(mods)
    assert ("delaymap.report", "delaymap.signals", "raise_on_signals") in set(_imports(mods))


def test_no_module_imports_another_modules_private_names():
    private = [(src, target, name) for src, target, name in _imports(_modules())
               if name.startswith("_") and name != "annotations"]
    assert private == []


def test_no_import_cycle_beyond_the_known_ones():
    cycles = _cycles(_graph(_modules()))
    assert all(c in KNOWN_CYCLES for c in cycles), cycles


def test_the_command_line_starts_without_the_heavy_libraries():
    """``delaymap --help`` builds every subcommand's parser without importing numpy, pandas,
    scipy, matplotlib or Taichi (they load when a command runs): the package's names are lazy
    (PEP 562) and the option vocabularies live in delaymap.choices."""
    import subprocess
    import sys

    code = ("import sys; from delaymap.cli import build_parser; build_parser(); "
            "print(' '.join(m for m in ('numpy', 'pandas', 'scipy', 'matplotlib', 'taichi', "
            "'pyarrow') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert res.stdout.strip() == ""


# The most lines a module may have (small modules with one job each).
MAX_MODULE_LINES = 400


def test_no_module_is_over_the_line_limit():
    long = {name: n for name, path in _modules().items()
            if (n := len(path.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, long


def test_no_model_is_named_outside_its_package_but_in_the_registries():
    mods = _modules()
    assert _model_mentions(mods, REGISTRIES) == []
    for module, names in REGISTRIES.items():  # an allow-list entry that is gone fails too
        assert set(_registry_lines(mods[module], names)) == names, module


def test_the_model_mention_check_can_fail(tmp_path):
    core = tmp_path / "core.py"
    core.write_text('REG = {"heavy_top": "x"}\n\n\ndef f():\n    return "landau_lifshitz"\n'
                    "__all__ = ['f']  # fill_value, unroll_ring: no model\nll_x = 1\n")
    assert _model_mentions({"delaymap.core": core}, {"delaymap.core": {"REG"}}) == [
        'delaymap.core:5: return "landau_lifshitz"', "delaymap.core:7: ll_x = 1"]
    assert len(_model_mentions({"delaymap.core": core}, {})) == 3
