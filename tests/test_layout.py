"""The package's layout is its architecture: imports run one way, with no cycles."""

import ast
from pathlib import Path

import legsim

ROOT = Path(legsim.__file__).parent


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports() -> dict[str, set[str]]:
    """module -> the legsim modules it imports anywhere in its text (function-level imports included)."""
    modules = {module_name(p): p for p in ROOT.rglob("*.py")}
    graph = {}
    for name, path in modules.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("legsim"):
                deps.add(node.module)
                deps.update(f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in modules)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.startswith("legsim"))
        graph[name] = {d for d in deps if d in modules and d != name and d != "legsim"}
    return graph


def test_no_import_cycles():
    graph = imports()
    state: dict[str, int] = {}

    def visit(node, path):
        state[node] = 1
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                raise AssertionError("import cycle: " + " -> ".join([*path, node, dep]))
            if dep not in state:
                visit(dep, [*path, node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])


LAYERS = ["legsim.errors", "legsim.config", "legsim.robots", "legsim.gaits", "legsim.physics", "legsim.analysis",
          "legsim.studies", "legsim.seeing", "legsim.cli"]


def layer(module: str) -> int | None:
    for i, prefix in enumerate(LAYERS):
        if module == prefix or module.startswith(prefix + "."):
            return i
    return None  # legsim.result, legsim._version: shared records, outside the layers


def test_imports_run_one_way_through_the_layers():
    """config, then robots, then gaits, then physics, then analysis, then studies and seeing, then the CLI."""
    wrong = []
    for module, deps in imports().items():
        here = layer(module)
        for dep in deps:
            there = layer(dep)
            if here is not None and there is not None and there > here and not (
                    {LAYERS[here], LAYERS[there]} == {"legsim.studies", "legsim.seeing"}):
                wrong.append(f"{module} imports {dep}")
    assert not wrong, wrong
