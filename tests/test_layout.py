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


#: the layers, lowest first: a module imports only from its own layer or below (studies and
#: seeing use each other's functions at run time, the one exception); every module is in one
LAYERS = [
    (
        "legsim._version",
        "legsim.kernel_cache",
        "legsim.compiled",
        "legsim.errors",
        "legsim.extras",
        "legsim.processes",
        "legsim.extensions",
        "legsim.inputs",
    ),
    ("legsim.gait_presets", "legsim.soils"),
    ("legsim.config",),
    ("legsim.result", "legsim.rundir"),
    ("legsim.robots",),
    ("legsim.gaits",),
    ("legsim.analysis.metrics", "legsim.analysis.summary"),
    ("legsim.physics",),
    ("legsim.analysis",),
    ("legsim.studies", "legsim.seeing"),
    ("legsim.gym",),
    ("legsim.cli",),
    ("legsim",),
]
EXCEPTION = {"legsim.studies", "legsim.seeing"}


def layer(module: str) -> tuple[int, str] | None:
    """(layer index, the prefix that placed it): the longest prefix of ``module`` in :data:`LAYERS`."""
    best = None
    for i, group in enumerate(LAYERS):
        for prefix in group:
            if (module == prefix or module.startswith(prefix + ".")) and (best is None or len(prefix) > len(best[1])):
                best = (i, prefix)
    return best


def allowed(here: tuple[int, str], there: tuple[int, str]) -> bool:
    return there[0] <= here[0] or {here[1], there[1]} <= EXCEPTION


def test_no_module_imports_the_package_itself():
    """``import legsim`` inside the package reaches the top layer (everything): modules import what they use."""
    wrong = []
    for path in ROOT.rglob("*.py"):
        if path.name == "__init__.py" and path.parent == ROOT:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import) and any(a.name == "legsim" for a in node.names):
                wrong.append(str(path.relative_to(ROOT)))
            elif isinstance(node, ast.ImportFrom) and node.module == "legsim" and node.level == 0:
                if any(f"legsim.{a.name}" not in imports() for a in node.names):
                    wrong.append(str(path.relative_to(ROOT)))
    assert not wrong, wrong


def test_every_module_is_in_a_layer():
    assert [m for m in imports() if layer(m) is None] == []


def test_imports_run_one_way_through_the_layers():
    """Leaf modules, data, config, the records, robots, gaits, the pure metrics and summary, physics,
    the analysis tools, studies and seeing, the Gymnasium environment, the CLI, the package."""
    wrong = []
    for module, deps in imports().items():
        for dep in deps:
            if not allowed(layer(module), layer(dep)):
                wrong.append(f"{module} imports {dep}")
    assert not wrong, wrong


def test_no_module_reaches_a_higher_layer_indirectly():
    """Through any chain of imports (function-level ones included), a module reaches nothing above it."""
    graph = imports()
    wrong = []
    for module in graph:
        here = layer(module)
        seen, todo = set(), list(graph[module])
        while todo:
            dep = todo.pop()
            if dep in seen:
                continue
            seen.add(dep)
            if not allowed(here, layer(dep)) and here[1] not in EXCEPTION:
                wrong.append(f"{module} reaches {dep}")
            todo.extend(graph[dep])
    assert not wrong, sorted(wrong)[:20]


def test_a_changed_kernel_module_invalidates_the_cached_kernels(tmp_path):
    """numba checks only a cached function's own module: legsim drops every cached kernel when
    any kernel module (or numba, or Python) changes, and keeps them otherwise."""
    from legsim.kernel_cache import KERNEL_MODULES, STAMP, refresh

    for rel in KERNEL_MODULES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(f"# {rel}\n")
    cached = [
        tmp_path / "physics" / "__pycache__" / "engine.loop-1.py311.nbi",
        tmp_path / "robots" / "__pycache__" / "terrain.height-2.py311.nbc",
    ]

    def cache():
        for c in cached:
            c.parent.mkdir(parents=True, exist_ok=True)
            c.write_bytes(b"compiled")

    cache()
    assert refresh(tmp_path) and not any(c.exists() for c in cached)  # no stamp yet: unknown sources
    assert (tmp_path / "physics" / "__pycache__" / STAMP).exists()
    cache()
    assert not refresh(tmp_path) and all(c.exists() for c in cached)  # unchanged: kept
    (tmp_path / "physics" / "soil.py").write_text("# soil, edited\n")  # a callee changes
    assert refresh(tmp_path) and not any(c.exists() for c in cached)
    (tmp_path / "physics" / "__pycache__" / "unrelated.pyc").write_bytes(b"x")
    cache()
    assert not refresh(tmp_path) and (tmp_path / "physics" / "__pycache__" / "unrelated.pyc").exists()


def test_every_module_with_compiled_kernels_is_fingerprinted():
    """A module that compiles kernels (numba's njit, legsim.compiled's decorators or an intrinsic) is
    one whose change must drop the cached kernels (legsim.kernel_cache.KERNEL_MODULES)."""
    from legsim.kernel_cache import KERNEL_MODULES

    marks = ("@njit", "@intrinsic", "@step_kernel", "@allocating_kernel", "_nrt=")
    compiled = {str(p.relative_to(ROOT)) for p in ROOT.rglob("*.py") if any(m in p.read_text() for m in marks)}
    assert compiled == set(KERNEL_MODULES)


def test_make_bench_runs_every_benchmark():
    """The Makefile's BENCHMARKS list is the benchmarks/ folder: a figure's script cannot be left out."""
    import re

    root = Path(__file__).parent.parent
    text = (root / "Makefile").read_text()
    listed = re.search(r"^BENCHMARKS := (.*?)(?:\n\n)", text, re.S | re.M).group(1).replace("\\", " ").split()
    assert sorted(listed) == sorted(p.stem for p in (root / "benchmarks").glob("*.py"))


def test_the_slow_tier_names_tests_that_exist():
    """Every entry of tests/slow_tests.txt is a test function in its file (no stale entries)."""
    root = Path(__file__).parent.parent
    for line in (root / "tests" / "slow_tests.txt").read_text().splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        path, name = line.strip().split("::")
        assert f"def {name}(" in (root / path).read_text(), line
