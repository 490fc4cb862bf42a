"""The architecture holds: folders are layers, imports only go down, no cycles, modules stay small.

The layer order is written once, here and in the README's "How it works"; a test
compares the two. Every import counts, the lazy ones inside functions and the
``TYPE_CHECKING`` ones included.
"""

import ast
import re
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "frpqp"
README = PACKAGE.parent / "README.md"

#: Bottom first. A module may import modules of its own layer (no cycles) and of the layers below.
LAYERS = [
    "version",
    "arrays",
    "errors",
    "numbers",
    "poly",
    "basis",
    "obstacles",
    "problem",
    "trajectory",
    "solution",
    "executors",
    "units",
    "options",
    "qp",
    "plan",
    "api",
    "instances",
    "swarm",
    "hybrid",
    "io",
    "viz",
    "paper",
    "cli",
    "__init__",
]
MAX_LINES = 500


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """frpqp modules that ``name`` imports anywhere in its file."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # "from .viz import figures" imports the module frpqp.viz.figures.
            targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names]
        else:
            continue
        out |= {t for t in targets if t == "frpqp" or t.startswith("frpqp.")}
    out.discard(name)
    return out


def _layer(module: str) -> int:
    parts = module.split(".")
    key = parts[1] if len(parts) > 1 else "__init__"
    if key not in LAYERS:
        raise AssertionError(f"{module}: not in any layer of LAYERS; add it where it belongs")
    return LAYERS.index(key)


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def test_every_import_goes_down_or_stays_in_its_layer():
    back = [f"{a} -> {b}" for a, deps in _graph().items() for b in sorted(deps) if _layer(b) > _layer(a)]
    assert not back, "upward imports:\n" + "\n".join(back)


def test_every_import_names_a_module_that_exists():
    modules = _modules()
    missing = [f"{a} -> {b}" for a, deps in _graph().items() for b in sorted(deps) if b not in modules]
    assert not missing, "imports of modules that do not exist:\n" + "\n".join(missing)


def test_no_import_cycles():
    graph = _graph()
    state: dict[str, int] = {}
    cycles = []

    def visit(node, stack):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join(stack[stack.index(nxt) :] + [nxt]))
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_the_walk_sees_lazy_imports(tmp_path):
    """The test would catch a back edge hidden in a function body."""
    modules = _modules()
    fake = tmp_path / "frpqp" / "poly.py"
    fake.parent.mkdir()
    fake.write_text("def f():\n    from .hybrid import library\n    return library\n")
    assert "frpqp.hybrid.library" in _imports("frpqp.poly", fake, modules)


@pytest.mark.parametrize("name", sorted(_modules()))
def test_modules_are_small_or_say_why(name):
    path = _modules()[name]
    lines = len(path.read_text(encoding="utf-8").splitlines())
    if lines <= MAX_LINES:
        return
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    assert re.search(r"^Longer than \d+ lines: .+", doc, re.M), (
        f"{name} has {lines} lines; split it, or say in one docstring line 'Longer than {MAX_LINES} lines: why'"
    )


def test_readme_draws_the_layers_as_the_tree_has_them():
    text = README.read_text(encoding="utf-8")
    block = re.search(r"Layers, bottom first.*?```\n(.*?)```", text, re.S)
    assert block, "README: the layer diagram ('Layers, bottom first') is missing"
    # Each line: the layer names, then (after two spaces) what they hold.
    drawn = [name.strip("/") for line in block.group(1).splitlines() for name in re.split(r"\s{2,}", line)[0].split()]
    assert drawn == LAYERS


#: Document formats ("format": "frpqp.library"), not modules.
FORMATS = {"frpqp.problem", "frpqp.formations", "frpqp.solution", "frpqp.library"}
_DOTTED = re.compile(r"(?<![\w\"'.])frpqp(?:\.[A-Za-z_]\w*)+")


def _resolves(name: str) -> bool:
    import importlib

    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for attr in parts[k:]:
            if not hasattr(obj, attr):
                return False
            obj = getattr(obj, attr)
        return True
    return False


def test_every_frpqp_name_in_docstrings_and_docs_exists():
    """A module or function named in a docstring, the README or docs/ is where the name says (nothing stale)."""
    files = sorted(PACKAGE.rglob("*.py")) + [README] + sorted((PACKAGE.parent / "docs").glob("*.md"))
    stale = []
    for path in files:
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for match in _DOTTED.finditer(line):
                name = match.group(0)
                if name in FORMATS or name.endswith((".py", ".json", ".md")) or _resolves(name):
                    continue
                stale.append(f"{path.relative_to(PACKAGE.parent)}:{number}: {name}")
    assert not stale, "names of modules or functions that do not exist:\n" + "\n".join(stale)


def test_array_is_defined_once():
    """``Array``, the numpy alias of the type hints, lives in frpqp/arrays.py; every module imports it from there."""
    again = [
        str(path.relative_to(PACKAGE.parent))
        for path in sorted(PACKAGE.rglob("*.py"))
        if path.name != "arrays.py" and re.search(r"^Array\s*[:=]", path.read_text(encoding="utf-8"), re.M)
    ]
    assert not again, f"Array defined again in {again}; import it from frpqp.arrays"


TESTS = PACKAGE.parent / "tests"
_TESTED = re.compile(r"(frpqp/(?:\w+/)*)?(\w+\.py)")


def _tested_modules() -> dict[str, str]:
    """Module paths (frpqp/plan/x.py) named in the docstrings of tests/test_*.py, and the file that names each.

    A bare file name counts in the folder of the last path before it ("frpqp/qp/osqp_.py, daqp_.py").
    """
    out: dict[str, str] = {}
    for path in sorted(TESTS.glob("test_*.py")):
        doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
        folder = ""
        for match in _TESTED.finditer(doc):
            folder = match.group(1) or folder
            if folder:
                out.setdefault(folder + match.group(2), path.name)
    return out


def _needs_tests(path: Path) -> bool:
    """Every module of plan/ and qp/, but a package's __init__.py that defines nothing."""
    if path.name != "__init__.py":
        return True
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return any(isinstance(n, (ast.FunctionDef, ast.ClassDef)) for n in tree.body)


@pytest.mark.parametrize(
    "module",
    sorted(
        str(p.relative_to(PACKAGE.parent))
        for layer in ("plan", "qp")
        for p in (PACKAGE / layer).rglob("*.py")
        if _needs_tests(p)
    ),
)
def test_every_module_of_plan_and_qp_has_its_test_file(module):
    """A reader of frpqp/plan/x.py finds its tests by the path: the docstring of a tests/test_*.py names it."""
    assert module in _tested_modules(), (
        f"{module}: no test file; write tests/test_<name>.py whose docstring starts with '{module}: ...'"
    )


def test_the_test_files_name_modules_that_exist():
    missing = [f"{name} ({where})" for name, where in _tested_modules().items() if not (PACKAGE.parent / name).exists()]
    assert not missing, "test docstrings name modules that do not exist: " + ", ".join(missing)
