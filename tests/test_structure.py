"""The package's own imports form no circle (every import, also inside functions)."""

import ast
from pathlib import Path

import casteljau

PACKAGE = Path(casteljau.__file__).parent


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """The casteljau modules ``path`` imports, at any depth of its code."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    tree = ast.parse(path.read_text())
    typing_only = {  # imports under ``if TYPE_CHECKING:`` never run
        id(inner)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING"
        for inner in ast.walk(node)
    }
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level and id(node) not in typing_only:
            base = package.split(".")
            base = base[: len(base) - node.level + 1]
            target = ".".join([*base, node.module] if node.module else base)
            found.add(target)
            for alias in node.names:  # "from . import x" may import a module x
                candidate = f"{target}.{alias.name}"
                if (PACKAGE.parent / Path(*candidate.split("."))).with_suffix(".py").exists():
                    found.add(candidate)
    return found


def test_no_import_circle():
    graph = {module_name(p): imports_of(p) for p in PACKAGE.rglob("*.py")}
    graph = {k: {t for t in v if t in graph and t != k} for k, v in graph.items()}
    state: dict[str, int] = {}

    def visit(node, path):
        state[node] = 1
        for target in sorted(graph[node]):
            if target.startswith(node + "."):
                continue  # a package importing its own submodules
            if state.get(target) == 1:
                raise AssertionError(" -> ".join([*path, node, target]))
            if target not in state:
                visit(target, [*path, node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])


def test_fit_is_not_imported_by_what_it_uses():
    graph = {module_name(p): imports_of(p) for p in PACKAGE.rglob("*.py")}
    for helper in ("lam_search", "starts", "result", "baselines", "blended", "influence"):
        assert "casteljau.fit" not in graph[f"casteljau.{helper}"], helper


def test_importing_casteljau_and_its_command_imports_no_heavy_library():
    # scipy is half of `import casteljau` and numba's start-up a second: the package and its
    # command import them where they are used (a fit imports scipy, a compiled kernel numba,
    # reading a table pandas), so `import casteljau` and `casteljau --help` do without them
    import subprocess
    import sys

    heavy = ["dask", "distributed", "matplotlib", "numba", "pandas", "pyarrow", "scipy"]
    code = (
        "import sys, casteljau, casteljau.cli; "
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & set({heavy!r})))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"
